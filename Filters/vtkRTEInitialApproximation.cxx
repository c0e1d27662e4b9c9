#include "vtkRTEInitialApproximation.h"

#include "vtkRTEAdapter.h"
#include "vtkRTEParallel.h"

#include "vtkAbstractArray.h"
#include "vtkDataArray.h"
#include "vtkDataObject.h"
#include "vtkDataSetAttributes.h"
#include "vtkFieldData.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkObjectFactory.h"
#include "vtkNew.h"
#include "vtkOutputWindow.h"
#include "vtkIntArray.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include "rte/Accuracy.h"
#include "rte/Effects.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <sstream>

vtkStandardNewMacro(vtkRTEInitialApproximation);

vtkRTEInitialApproximation::vtkRTEInitialApproximation()
{
  // default array selections: the active scalars of the points
  this->SetInputArrayToProcess(
    0, 0, 0, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
}

vtkRTEInitialApproximation::~vtkRTEInitialApproximation() = default;

void vtkRTEInitialApproximation::AddAdditionalLight(double x, double y, double z, double power)
{
  this->AdditionalLights.insert(this->AdditionalLights.end(), { x, y, z, power });
  this->Modified();
}

void vtkRTEInitialApproximation::RemoveAllAdditionalLights()
{
  if (!this->AdditionalLights.empty())
  {
    this->AdditionalLights.clear();
    this->Modified();
  }
}

void vtkRTEInitialApproximation::SetAdditionalLightsValueCount(int count)
{
  if (count != this->AdditionalLightsValueCount)
  {
    this->AdditionalLightsValueCount = count;
    this->Modified();
  }
}

int vtkRTEInitialApproximation::GetNumberOfAdditionalLights() const
{
  return static_cast<int>(this->AdditionalLights.size() / 4);
}

namespace
{
rtevtk::Association SelectedAssociation(vtkAlgorithm* algorithm)
{
  vtkInformation* info = algorithm->GetInputArrayInformation(0);
  return info && info->Has(vtkDataObject::FIELD_ASSOCIATION()) &&
      info->Get(vtkDataObject::FIELD_ASSOCIATION()) == vtkDataObject::FIELD_ASSOCIATION_CELLS
    ? rtevtk::Association::Cells
    : rtevtk::Association::Points;
}
// True when input array `idx` is selected by a (non-empty) name.
// Whether input array `idx` names an array. Not when the name is empty, nor when it is the
// proxy's placeholder: a selection property made before its input was updated (a pvbatch
// script that creates the filter on a source it has not run) keeps the XML's default_values,
// the index itself ("0", "1", "2"), as its name.
bool SelectsByName(vtkAlgorithm* algorithm, int idx)
{
  vtkInformation* info = algorithm->GetInputArrayInformation(idx);
  const char* name = info && info->Has(vtkDataObject::FIELD_NAME())
    ? info->Get(vtkDataObject::FIELD_NAME())
    : nullptr;
  return name && *name && std::to_string(idx) != name;
}
} // namespace

double vtkRTEInitialApproximation::EffectiveRefinement() const
{
  if (this->Accuracy >= 1 && this->Accuracy <= 3)
    return rte::GetAccuracyPreset(static_cast<rte::Accuracy>(this->Accuracy)).gridRefinement;
  return this->GridRefinement;
}

namespace
{
// The refined output grid of an input whole extent (point lattice), or false when the
// refinement is 1 or invalid (RequestData reports invalid values).
bool RefinedGeometry(vtkInformation* inInfo, double factor, int extent[6], double spacing[3],
                     double origin[3])
{
  if (factor == 1.0 || !(factor > 0.0) || !std::isfinite(factor))
    return false;
  int whole[6];
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
  double sp[3] = { 1, 1, 1 }, org[3] = { 0, 0, 0 };
  if (inInfo->Has(vtkDataObject::SPACING()))
    inInfo->Get(vtkDataObject::SPACING(), sp);
  if (inInfo->Has(vtkDataObject::ORIGIN()))
    inInfo->Get(vtkDataObject::ORIGIN(), org);
  const std::array<int, 3> dims{ { whole[1] - whole[0] + 1, whole[3] - whole[2] + 1,
    whole[5] - whole[4] + 1 } };
  const std::array<int, 3> refined = rte::RefinedDims(dims, factor);
  // the voxel convention of rte::ResampleScene: the refined cells cover the same box
  for (int c = 0; c < 3; ++c)
  {
    extent[2 * c] = 0;
    extent[2 * c + 1] = refined[c] - 1;
    const double first = org[c] + whole[2 * c] * sp[c];
    spacing[c] = refined[c] > 1 && dims[c] > 1 ? sp[c] * dims[c] / refined[c] : sp[c];
    origin[c] = refined[c] > 1 && dims[c] > 1 ? first - 0.5 * sp[c] + 0.5 * spacing[c] : first;
  }
  return true;
}
} // namespace

int vtkRTEInitialApproximation::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  outInfo->Set(rtevtk::LatticeAssociationKey(), static_cast<int>(SelectedAssociation(this)));
  int extent[6];
  double spacing[3], origin[3];
  if (SelectedAssociation(this) == rtevtk::Association::Points &&
    RefinedGeometry(inputVector[0]->GetInformationObject(0), this->EffectiveRefinement(), extent,
      spacing, origin))
  {
    outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
    outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
    outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
  }
  return 1;
}

int vtkRTEInitialApproximation::RequestUpdateExtent(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  const double f = this->EffectiveRefinement();
  if (f != 1.0)
  {
    // a refined grid is made from the whole input (single rank; RequestData refuses more)
    int whole[6];
    inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
    rtevtk::RequestSlab(inInfo, whole, 1);
    return 1;
  }
  rtevtk::RequestLatticeSlab(request, inInfo, outputVector->GetInformationObject(0),
    SelectedAssociation(this));
  return 1;
}

void vtkRTEInitialApproximation::AddLights(rte::Scene& scene)
{
  if (this->MainLight)
  {
    rte::PointLight main;
    main.position = { { this->LightPosition[0], this->LightPosition[1], this->LightPosition[2] } };
    main.power = this->LightPower;
    scene.lights.push_back(main);
  }
  for (std::size_t i = 0; i + 3 < this->AdditionalLights.size(); i += 4)
  {
    rte::PointLight l;
    l.position = { { this->AdditionalLights[i], this->AdditionalLights[i + 1],
      this->AdditionalLights[i + 2] } };
    l.power = this->AdditionalLights[i + 3];
    scene.lights.push_back(l);
  }
}

bool vtkRTEInitialApproximation::CheckSceneProperties(std::string& message) const
{
  if (this->AdditionalLightsValueCount >= 0 && this->AdditionalLightsValueCount % 4 != 0)
  {
    const int n = this->AdditionalLightsValueCount;
    message = "AdditionalLights has " + std::to_string(n) +
      " values: each light needs 4 (x, y, z, power), so that is " + std::to_string(n / 4) +
      " light(s) and " + std::to_string(n % 4) + " value(s) left over";
    return false;
  }
  if (this->Backend < 0 || this->Backend > 3)
  {
    message = "Backend is " + std::to_string(this->Backend) +
      ": it must be 0 (Auto), 1 (CPU), 2 (OpenCL) or 3 (CUDA)";
    return false;
  }
  if (!std::isfinite(this->DensityScale) || this->DensityScale < 0.0)
  {
    message = "DensityScale is " + rtevtk::Num(this->DensityScale) + ": it must be finite and >= 0";
    return false;
  }
  if (!this->UseAlbedoArray && !(this->Albedo >= 0.0 && this->Albedo <= 1.0))
  {
    message = "Albedo is " + rtevtk::Num(this->Albedo) + ": it must be in [0, 1]";
    return false;
  }
  if (!this->UseAnisotropyArray && !(std::fabs(this->Anisotropy) < 1.0))
  {
    message = "Anisotropy is " + rtevtk::Num(this->Anisotropy) + ": it must satisfy |g| < 1";
    return false;
  }
  return true;
}

vtkDataArray* vtkRTEInitialApproximation::FindExtinctionArray(
  vtkImageData* input, int& association, std::string& message)
{
  vtkDataArray* extinction = this->GetInputArrayToProcess(0, input, association);
  if (!extinction && !SelectsByName(this, 0))
  {
    // nothing selected (a script that made the filter before its input was updated): the
    // conventional names
    extinction = rtevtk::FindArrayByName(input, { "Extinction", "SigmaT", "sigma_t" }, association);
  }
  if (extinction)
  {
    if (association != vtkDataObject::FIELD_ASSOCIATION_POINTS &&
      association != vtkDataObject::FIELD_ASSOCIATION_CELLS)
    {
      message = std::string("ExtinctionArray '") + (extinction->GetName() ? extinction->GetName() : "") +
        "' must be a point or cell array";
      return nullptr;
    }
    return extinction;
  }
  int a = -1;
  vtkAbstractArray* other = this->GetInputAbstractArrayToProcess(0, input, a);
  if (other)
  {
    message = std::string("ExtinctionArray '") + (other->GetName() ? other->GetName() : "") +
      "' is a " + other->GetClassName() + ": it must be a numeric array";
  }
  else if (SelectsByName(this, 0))
  {
    // a name the input does not have; in pvbatch often ParaView 5.11's doing: a filter made
    // with Input=... takes its array defaults from the active source (ParaView's own Contour
    // does the same)
    message = std::string("ExtinctionArray selects '") +
      this->GetInputArrayInformation(0)->Get(vtkDataObject::FIELD_NAME()) +
      "', which the input does not have. The input has " + rtevtk::DescribeArrays(input) +
      ". (In pvbatch, ParaView 5.11 takes a new filter's array defaults from the active source "
      "when the input is given as Input=...: pass it positionally, "
      "RTEInitialApproximation(scene), or set ExtinctionArray.)";
  }
  else
  {
    message = "No extinction array: select one with ExtinctionArray (a point or cell array of "
              "sigma_t in 1/world unit). The input has " + rtevtk::DescribeArrays(input);
  }
  return nullptr;
}

bool vtkRTEInitialApproximation::ReadMediumArray(vtkImageData* input, int index,
  const std::vector<std::string>& names, int association, std::size_t n, std::vector<float>& values,
  std::string& message)
{
  const std::string property = index == 1 ? "AlbedoArray" : "AnisotropyArray";
  const std::string toggle = index == 1 ? "UseAlbedoArray" : "UseAnisotropyArray";
  const char* assocName = association == vtkDataObject::FIELD_ASSOCIATION_POINTS ? "point" : "cell";
  int a = -1;
  vtkDataArray* array = this->GetInputArrayToProcess(index, input, a);
  if (!array && !SelectsByName(this, index))
  {
    array = rtevtk::FindArrayByName(input, names, a);
  }
  if (!array || a != association)
  {
    message = toggle + " is on but " + property + " " + (array ? "is not a " : "names no ") +
      assocName + " array (it must have the association of the extinction array). The input has " +
      rtevtk::DescribeArrays(input);
    return false;
  }
  return rtevtk::ToFloat(array, property.c_str(), n, values, message);
}

bool vtkRTEInitialApproximation::BuildScene(vtkImageData* input, const int wholeExtent[6],
  rte::Scene& scene, int& association, std::string& message)
{
  if (!this->CheckSceneProperties(message))
  {
    return false;
  }
  const int* ext = input->GetExtent();
  if (ext[5] < ext[4])
  {
    // a rank of a distributed run that owns no layer: geometry and lights only
    const rtevtk::Association selected = SelectedAssociation(this);
    association = selected == rtevtk::Association::Cells ? vtkDataObject::FIELD_ASSOCIATION_CELLS
                                                         : vtkDataObject::FIELD_ASSOCIATION_POINTS;
    if (!rtevtk::LatticeGeometry(input, wholeExtent, selected, scene.grid, message))
    {
      return false;
    }
    scene.medium.uniformAlbedo = static_cast<float>(std::min(1.0, std::max(0.0, this->Albedo)));
    scene.medium.firstLayer = 0;
    this->AddLights(scene);
    return true;
  }
  vtkDataArray* extinction = this->FindExtinctionArray(input, association, message);
  if (!extinction)
  {
    return false;
  }
  const rtevtk::Association assoc = association == vtkDataObject::FIELD_ASSOCIATION_POINTS
    ? rtevtk::Association::Points
    : rtevtk::Association::Cells;
  if (!rtevtk::LatticeGeometry(input, wholeExtent, assoc, scene.grid, message))
  {
    return false;
  }
  const std::size_t n = rtevtk::LocalPointCount(input, assoc);
  if (!rtevtk::ToFloat(extinction, "ExtinctionArray", n, scene.medium.extinction, message))
  {
    return false;
  }
  if (this->DensityScale != 1.0)
  {
    for (float& v : scene.medium.extinction)
    {
      v = static_cast<float>(v * this->DensityScale);
    }
  }
  if (this->UseAlbedoArray)
  {
    if (!this->ReadMediumArray(input, 1, { "Albedo" }, association, n, scene.medium.albedo, message))
      return false;
  }
  else
  {
    scene.medium.uniformAlbedo = static_cast<float>(this->Albedo);
  }
  if (this->UseAnisotropyArray)
  {
    if (!this->ReadMediumArray(input, 2, { "Anisotropy", "g" }, association, n,
          scene.medium.anisotropy, message))
      return false;
  }
  else
  {
    scene.medium.uniformAnisotropy = static_cast<float>(this->Anisotropy);
  }
  scene.medium.firstLayer = rtevtk::LocalSlab(input, wholeExtent, assoc).zBegin;
  this->AddLights(scene);
  rte::Status st = rte::ValidateScene(scene);
  if (!st)
  {
    message = st.message;
    return false;
  }
  return true;
}

// One RequestData, as named steps over the state they share: the scene on this rank's slab,
// the Accuracy preset, the effects to simulate, the problem and the backend; the stage; the
// outputs.
struct vtkRTEInitialApproximation::Run
{
  vtkRTEInitialApproximation* F;
  vtkImageData* Input;
  vtkImageData* Output;
  vtkInformationVector** InputVector;
  vtkInformationVector* OutputVector;
  std::chrono::steady_clock::time_point T0 = std::chrono::steady_clock::now();

  std::string Message;
  rtevtk::SlabContext Slab;
  rte::Scene Scene;
  rtevtk::Association Assoc = rtevtk::Association::Points;
  double Refinement = 1.0;
  rte::AccuracyPreset Preset;
  rte::EffectsDecision Effects;
  double MultipleEstimate = -1.0;
  bool Corrected = false; // the transport correction was applied
  rte::Medium RealMedium;  // the medium before it (when Corrected)
  rte::Problem Problem;
  std::unique_ptr<rte::Backend> Backend;
  std::string BackendNote;
  double Thickest = 0.0;
  rte::InitialApproximationOptions Options;
  rte::InitialApproximationResult Result;

  // 1. the part of the lattice this rank holds, and the scene on it
  bool ReadScene()
  {
    vtkInformation* inInfo = this->InputVector[0]->GetInformationObject(0);
    vtkInformation* outInfo = this->OutputVector->GetInformationObject(0);
    int association = vtkDataObject::FIELD_ASSOCIATION_POINTS;
    this->Output->ShallowCopy(this->Input);
    if (!rtevtk::MakeSlabContext(inInfo, outInfo, SelectedAssociation(F), this->Slab, this->Message) ||
      !rtevtk::CropToStored(this->Output, this->Slab, this->Message) ||
      !F->BuildScene(this->Output, this->Slab.wholeExtent, this->Scene,
        association, this->Message))
      return false;
    this->Assoc = association == vtkDataObject::FIELD_ASSOCIATION_CELLS ? rtevtk::Association::Cells
                                                                       : rtevtk::Association::Points;
    if (this->Assoc != SelectedAssociation(F) && this->Slab.parallel.distributed)
    {
      this->Message = "the extinction array found by name is a cell array: select it with "
                      "ExtinctionArray for a distributed run";
      return false;
    }
    this->WarnConstantsNotUsed();
    return true;
  }

  // UseAlbedoArray / UseAnisotropyArray default to on where the input has arrays of those
  // names (Plugin/ServerManager's domains): a constant set beside them is not used, so say so
  void WarnConstantsNotUsed() const
  {
    if (this->Slab.parallel.rank != 0)
      return;
    // the constants' defaults (vtkRTEInitialApproximation.h)
    if (F->UseAlbedoArray && F->Albedo != 0.9)
      vtkWarningWithObjectMacro(F, << "Albedo is " << F->Albedo << " but UseAlbedoArray is on, so "
                                   "AlbedoArray gives the albedo and the constant is not used "
                                   "(set UseAlbedoArray to 0 to use it)");
    if (F->UseAnisotropyArray && F->Anisotropy != 0.0)
      vtkWarningWithObjectMacro(F, << "Anisotropy is " << F->Anisotropy << " but UseAnisotropyArray "
                                   "is on, so AnisotropyArray gives g and the constant is not used "
                                   "(set UseAnisotropyArray to 0 to use it)");
  }

  // 1a. the Accuracy preset and the grid refinement (the output is then the refined grid)
  bool ApplyAccuracy()
  {
    this->Refinement = F->EffectiveRefinement();
    this->Preset = rte::GetAccuracyPreset(
      static_cast<rte::Accuracy>(F->Accuracy >= 0 && F->Accuracy <= 3 ? F->Accuracy : 0));
    const double refinement = this->Refinement;
    if (F->Accuracy < 0 || F->Accuracy > 3)
    {
      this->Message = "Accuracy is " + std::to_string(F->Accuracy) +
        ": it must be 0 (Custom), 1 (Draft), 2 (Balanced) or 3 (Reference)";
      return false;
    }
    if (!(refinement > 0.0) || refinement > 16.0 || !std::isfinite(refinement))
    {
      this->Message = "GridRefinement is " + rtevtk::Num(refinement) + ": it must be in (0, 16]";
      return false;
    }
    if (refinement == 1.0)
      return true;
    if (this->Slab.parallel.distributed)
    {
      this->Message = "GridRefinement " + rtevtk::Num(refinement) + " (Accuracy " +
        this->Preset.name + ") needs a single-rank run, this one has " +
        std::to_string(this->Slab.parallel.size) +
        " ranks: resample upstream (ResampleToImage) or use Accuracy Custom with GridRefinement 1";
      return false;
    }
    if (this->Assoc != rtevtk::Association::Points)
    {
      this->Message = "GridRefinement " + rtevtk::Num(refinement) +
        " resamples point data; the extinction array is a cell array (apply CellDatatoPointData "
        "first, or use GridRefinement 1)";
      return false;
    }
    rte::Scene& scene = this->Scene;
    scene = rte::ResampleScene(scene, rte::RefinedDims(scene.grid.dims, refinement));
    // the output is the refined grid, with the solver's arrays only
    vtkNew<vtkFieldData> keep;
    keep->ShallowCopy(this->Output->GetFieldData());
    this->Output->Initialize();
    this->Output->SetOrigin(scene.grid.origin.data());
    this->Output->SetSpacing(scene.grid.spacing.data());
    this->Output->SetExtent(
      0, scene.grid.dims[0] - 1, 0, scene.grid.dims[1] - 1, 0, scene.grid.dims[2] - 1);
    this->Output->GetFieldData()->ShallowCopy(keep);
    this->Slab.owned = rte::Slab();
    return true;
  }

  // 1b. which effects to simulate (rte/Effects.h): analysed on the whole grid; a distributed
  // run, whose ranks hold one slab each, solves what was asked (Auto: multiple scattering)
  bool DecideEffects()
  {
    if (F->Effects < 0 || F->Effects > 3)
    {
      this->Message = "Effects is " + std::to_string(F->Effects) +
        ": it must be 0 (Auto), 1 (DirectOnly), 2 (SingleScattering) or 3 (MultipleScattering)";
      return false;
    }
    const rte::Effects requested = static_cast<rte::Effects>(F->Effects);
    if (this->Slab.parallel.distributed)
    {
      this->Effects = rte::FixedEffects(requested,
        requested == rte::Effects::Auto
          ? "distributed run: Auto solves multiple scattering (the scene analysis needs the "
            "whole grid on one rank)"
          : "");
    }
    else
    {
      const rte::SceneAnalysis analysis = rte::AnalyzeScene(this->Scene);
      this->Effects = rte::DecideEffects(this->Scene, analysis, requested);
      this->MultipleEstimate = analysis.multipleScatteringEstimate;
      this->Scene = rte::WithoutDroppedLights(this->Scene, this->Effects);
    }
    return true;
  }

  // 1c. the TransportCorrection property (checked with the other inputs, before any rank
  // enters a collective step)
  bool CheckTransportCorrection()
  {
    if (F->TransportCorrection < 0 || F->TransportCorrection > 2)
    {
      this->Message = "TransportCorrection is " + std::to_string(F->TransportCorrection) +
        ": it must be 0 (Auto), 1 (Off) or 2 (On)";
      return false;
    }
    if (F->NearLightCells < -1 || F->NearLightCells > rte::kMaxNearLightCells)
    {
      this->Message = "NearLightCells is " + std::to_string(F->NearLightCells) +
        ": it must be -1 (off) to " + std::to_string(rte::kMaxNearLightCells) +
        " (the cells within that many grid steps of a light, plus a half; each is a virtual light)";
      return false;
    }
    return true;
  }

  // 1c'. the transport correction of forward-scattering media (rte/Problem.h), decided alike on
  // every rank (collective: the largest g over all ranks); the real medium is kept for the
  // output's Medium* arrays, which the render uses with the real phase function
  void ApplyTransportCorrection()
  {
    const double gMax = rte::MaxForwardAnisotropy(this->Scene.medium);
    const bool strongHere = gMax >= rte::kTransportCorrectionAnisotropy;
    const bool forwardHere = gMax > 0.0;
    const bool strong = !rtevtk::AgreeAll(this->Slab.parallel, !strongHere);
    const bool forward = !rtevtk::AgreeAll(this->Slab.parallel, !forwardHere);
    this->Corrected = rte::TransportCorrectionApplies(
      static_cast<rte::TransportCorrection>(F->TransportCorrection), forward, strong,
      this->Effects.mediaTerm);
    if (this->Corrected)
    {
      this->RealMedium = this->Scene.medium;
      rte::ApplyTransportCorrection(this->Scene.medium);
      this->Effects.notes.push_back(std::string("transport correction") +
        (F->TransportCorrection == 2 ? " (On)" : "") +
        ": forward scattering (g > 0) iterated as sigma_t (1 - a g), albedo a (1 - g) / (1 - a g), "
        "g 0; the forward part stays on the direct beam (DirectFluence, OpticalDepth), the render "
        "scatters it with the real g");
    }
    else if (forward && F->TransportCorrection == 0)
      this->Effects.notes.push_back(this->Effects.mediaTerm
          ? "no transport correction: g is below " + rtevtk::Num(rte::kTransportCorrectionAnisotropy) +
            " everywhere (TransportCorrection On corrects it anyway; docs/Accuracy.md)"
          : std::string("no transport correction: no media term (the render scatters the direct "
                        "light once with the real g)"));
  }

  // 1d. the normalised problem of this rank's slab, and the backend
  bool MakeProblemAndBackend()
  {
    rte::Status st = rte::MakeProblem(this->Scene, this->Slab.owned, this->Problem);
    if (!st)
    {
      this->Message = st.message;
      return false;
    }
    this->Backend = rtevtk::MakeBackend(F->Backend, this->BackendNote);
    if (!this->Backend)
    {
      this->Message = "No backend could be created: " + this->BackendNote;
      return false;
    }
    return true;
  }

  // a medium the grid does not resolve: say so (energy errors measured in
  // Kernels/tests/test_random_scenes.cpp), and solve anyway
  void WarnIfUnresolved()
  {
    this->Thickest = rte::MaxOpticalThicknessPerStep(this->Problem);
    if (this->Thickest > rte::kResolvedOpticalThickness)
    {
      vtkWarningWithObjectMacro(F, << "the optical thickness of one grid step reaches " << this->Thickest
                      << " (extinction times the smallest spacing); above "
                      << rte::kResolvedOpticalThickness
                      << " the discretisation loses energy balance (errors of tens of percent "
                         "measured): resample the volume finer or check the extinction units");
    }
  }

  // what the stage noted on its way (rank 0 says it)
  void WarnNotes() const
  {
    if (this->Slab.parallel.rank != 0)
      return;
    if (!this->Result.guessNote.empty())
      vtkWarningWithObjectMacro(F, << "MediaGuess Diffusion: " << this->Result.guessNote);
    if (!this->Result.opticalDepthNote.empty())
      vtkWarningWithObjectMacro(F, << this->Result.opticalDepthNote);
  }

  // 2-3. the field the lights are ray marched through (the whole grid, gathered from all
  // slabs), then the stage itself; a distributed diffusion guess gathers the medium from every
  // rank (rte::ApplyMediaGuess): all ranks enter it, or none
  bool Solve(rtevtk::ControllerCommunicator& comm)
  {
    bool ok = true;
    std::vector<float> march;
    if (this->Slab.parallel.distributed)
    {
      ok = comm.AllGather(rte::BuildMarchFieldLayers(this->Problem), march);
      this->Message = "gathering the medium from all ranks failed";
    }
    else
    {
      march = rte::BuildMarchField(this->Problem);
    }
    this->Options.rayMarchStep = F->Accuracy == 0 ? F->RayMarchStep : this->Preset.rayMarchStep;
    if (F->OpticalDepthMethod < 0 || F->OpticalDepthMethod > 2)
    {
      this->Message = "OpticalDepthMethod is " + std::to_string(F->OpticalDepthMethod) +
        ": it must be 0 (Auto), 1 (Exact) or 2 (Propagated)";
      ok = false;
    }
    this->Options.opticalDepth = static_cast<rte::OpticalDepthMethod>(F->OpticalDepthMethod);
    this->Options.diffusionGuess = F->DiffusionGuess && this->Effects.diffusionGuess;
    this->Options.guess = static_cast<rte::MediaGuess>(F->MediaGuess);
    this->Options.bootstrap = F->Bootstrap && this->Effects.iterate;
    this->Options.nearLightCells = this->Effects.iterate ? F->NearLightCells : -1;
    if (ok)
    {
      rte::Status st = rte::RunInitialApproximation(*this->Backend, this->Problem, march,
        this->Options, this->Result,
        rtevtk::MakeProgress(F, 0.0, 0.95, "Initial approximation: ray marching the lights"));
      ok = st.Ok();
      this->Message = st.message;
    }
    if (this->Slab.parallel.distributed && rtevtk::AgreeAll(this->Slab.parallel, ok))
    {
      rte::Status st = rte::ApplyNearLightScattering(*this->Backend, this->Problem, march,
        this->Options, this->Result, &comm);
      ok = st.Ok();
      this->Message = st.message;
    }
    if (this->Slab.parallel.distributed && rtevtk::AgreeAll(this->Slab.parallel, ok))
    {
      // the solve on this rank's GPU where its backend has one (every rank alike), as on one rank
      rte::Status st = rte::ApplyMediaGuess(this->Problem, this->Options, this->Result, &comm,
        this->Backend->Kind() == rte::BackendKind::CPU ? nullptr : this->Backend.get());
      ok = st.Ok();
      this->Message = st.message;
    }
    return ok;
  }

  // 4. outputs on the stored layers (owned and ghosts)
  void WriteArrays()
  {
    rte::InitialApproximationResult& result = this->Result;
    const rte::Problem& problem = this->Problem;
    if (!this->Effects.iterate)
    {
      // no media term for these effects: no source, no guess
      result.source.Resize(problem.StoredPoints());
      result.mediaRadiance.Resize(problem.StoredPoints());
    }
    vtkDataSetAttributes* attr = rtevtk::Attributes(this->Output, this->Assoc);
    const std::size_t n = problem.StoredPoints();
    const double scale = problem.FluenceScale();
    const int numLights = static_cast<int>(problem.lights.size());
    std::vector<float> g(n, problem.anisotropy.empty() ? 0.0f : problem.anisotropy[0]);
    if (!problem.uniformAnisotropy)
      g = problem.anisotropy;
    if (this->Corrected)
    {
      // the medium as given (the render's), and the corrected one the iteration runs on
      const rte::Medium& real = this->RealMedium;
      std::vector<float> albedo = real.albedo, anisotropy = real.anisotropy;
      albedo.resize(n, real.uniformAlbedo);
      anisotropy.resize(n, real.uniformAnisotropy);
      rtevtk::AddArray(attr, rtevtk::kMediumExtinction, real.extinction.data(), n, 1, 1.0);
      rtevtk::AddArray(attr, rtevtk::kMediumAlbedo, albedo.data(), n, 1, 1.0);
      rtevtk::AddArray(attr, rtevtk::kMediumAnisotropy, anisotropy.data(), n, 1, 1.0);
      rtevtk::AddArray(attr, rtevtk::kTransportExtinction, this->Scene.medium.extinction.data(), n, 1, 1.0);
      rtevtk::AddArray(attr, rtevtk::kTransportAlbedo, problem.albedo.data(), n, 1, 1.0);
    }
    else
    {
      rtevtk::AddArray(attr, rtevtk::kMediumExtinction, this->Scene.medium.extinction.data(), n, 1, 1.0);
      rtevtk::AddArray(attr, rtevtk::kMediumAlbedo, problem.albedo.data(), n, 1, 1.0);
      rtevtk::AddArray(attr, rtevtk::kMediumAnisotropy, g.data(), n, 1, 1.0);
      attr->RemoveArray(rtevtk::kTransportExtinction);
      attr->RemoveArray(rtevtk::kTransportAlbedo);
    }
    rtevtk::AddArray(attr, rtevtk::kDirectFluence, result.directFluence.data(), n, 1, scale);
    rtevtk::AddArray(attr, rtevtk::kOpticalDepth, result.opticalDepth.data(), n, numLights, 1.0);
    for (int l = 0; l < numLights; ++l)
    {
      attr->GetArray(rtevtk::kOpticalDepth)
        ->SetComponentName(l, ("Light " + std::to_string(l)).c_str());
    }
    rtevtk::AddRadianceArray(attr, rtevtk::kSource, result.source, 0, n, scale);
    rtevtk::AddRadianceArray(attr, rtevtk::kMediaRadiance, result.mediaRadiance, 0, n, scale);
    std::vector<float> media = rte::OutputMediaFluence(problem, result.mediaRadiance, 0,
      &result.diffusionFluence, &result.nearLightFluence);
    attr->RemoveArray(rtevtk::kNearLightFluence);
    if (result.nearLightFluence.size() == n && result.nearLightVirtualLights > 0)
      rtevtk::AddArray(attr, rtevtk::kNearLightFluence, result.nearLightFluence.data(), n, 1, scale);
    std::vector<float> total(n);
    for (std::size_t p = 0; p < n; ++p)
      total[p] = media[p] + result.directFluence[p];
    rtevtk::AddArray(attr, rtevtk::kMediaFluence, media.data(), n, 1, scale);
    attr->RemoveArray(rtevtk::kDiffusionFluence);
    if (result.guessUsed == rte::MediaGuess::Diffusion && result.diffusionFluence.size() == n)
      rtevtk::AddArray(attr, rtevtk::kDiffusionFluence, result.diffusionFluence.data(), n, 1, scale);
    rtevtk::AddArray(attr, rtevtk::kTotalFluence, total.data(), n, 1, scale);
    attr->SetActiveScalars(rtevtk::kTotalFluence);
    if (this->Slab.parallel.distributed)
      rtevtk::MarkSlabGhosts(this->Output, this->Slab.wholeExtent, this->Assoc,
        this->Slab.owned.zBegin, this->Slab.owned.zEnd);
  }

  // the lights, the choices made and the timings in the field data
  void WriteFieldData()
  {
    const rte::InitialApproximationResult& result = this->Result;
    const rte::EffectsDecision& effects = this->Effects;
    vtkFieldData* fd = this->Output->GetFieldData();
    rtevtk::WriteLights(fd, this->Scene.lights);
    rtevtk::SetFieldString(fd, "InitialApproximationBackend", this->Backend->Description());
    rtevtk::SetFieldValue(fd, "InitialApproximationSeconds",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - this->T0).count());
    rtevtk::SetFieldValue(fd, "MaxOpticalThicknessPerStep", this->Thickest);
    rtevtk::SetFieldString(fd, "AccuracyPreset", this->Preset.name);
    rtevtk::SetFieldValue(fd, "AccuracyTolerance", this->Preset.tolerance);
    rtevtk::SetFieldValue(fd, "AccuracyMaxIterations", this->Preset.maxIterations);
    rtevtk::SetFieldValue(fd, "GridRefinement", this->Refinement);
    rtevtk::SetFieldValue(fd, "RayMarchStep", this->Options.rayMarchStep);
    rtevtk::SetFieldString(fd, "OpticalDepthMethod", rte::OpticalDepthMethodName(result.opticalDepthUsed));
    rtevtk::SetFieldValue(fd, "TransportCorrection", this->Corrected ? 1 : 0);
    rtevtk::SetFieldString(fd, "MediaGuess", effects.iterate && this->Options.diffusionGuess
                             ? rte::MediaGuessName(result.guessUsed) : "None");
    rtevtk::SetFieldValue(fd, "Bootstrapped", result.bootstrapped ? 1 : 0);
    rtevtk::SetFieldValue(fd, "NearLightVirtualLights", result.nearLightVirtualLights);
    rtevtk::SetFieldValue(fd, "NearLightScatteredFraction", result.nearLightScatteredFraction);
    rtevtk::SetFieldValue(fd, "DiffusionIterations", result.diffusionIterations);
    rtevtk::SetFieldValue(fd, "DiffusionSeconds", result.diffusionSeconds);
    // where the diffusion solve's conjugate gradients ran ("host" or the GPU backend), and why
    // not on the backend's device when it has none
    rtevtk::SetFieldString(fd, "DiffusionSolvedOn", result.diffusionSolvedOn);
    rtevtk::SetFieldString(fd, "DiffusionDeviceNote", result.diffusionDeviceNote);
    rtevtk::SetFieldString(fd, "CollidedDeviceNote", result.collidedDeviceNote);
    rtevtk::SetFieldString(fd, "Effects", rte::EffectsName(effects.chosen));
    rtevtk::SetFieldString(fd, "EffectsRequested", rte::EffectsName(effects.requested));
    rtevtk::SetFieldString(fd, "EffectsReport", effects.Report());
    rtevtk::SetFieldValue(fd, "EffectsIterate", effects.iterate ? 1 : 0);
    rtevtk::SetFieldValue(fd, "EffectsMediaTerm", effects.mediaTerm ? 1 : 0);
    rtevtk::SetFieldValue(fd, "EffectsEstimatedError", effects.estimatedError);
    rtevtk::SetFieldValue(fd, "MultipleScatteringEstimate", this->MultipleEstimate);
    rtevtk::SetFieldValue(fd, "DroppedLights", static_cast<double>(effects.droppedLights.size()));
    fd->RemoveArray("EffectsCropBox");
    if (effects.crop)
    {
      vtkNew<vtkIntArray> box;
      box->SetName("EffectsCropBox");
      for (int c = 0; c < 6; ++c)
        box->InsertNextValue(effects.cropBox[c]);
      fd->AddArray(box);
    }
  }

  // the Effects report and the guess on the log, once (rank 0)
  void PrintReport() const
  {
    if (this->Slab.parallel.rank != 0)
      return;
    const rte::InitialApproximationResult& result = this->Result;
    std::string guess;
    if (result.guessUsed == rte::MediaGuess::Diffusion)
    {
      char seconds[32];
      std::snprintf(seconds, sizeof(seconds), "%.2f", result.diffusionSeconds);
      guess = "\n  media guess: the diffusion solve (" + std::to_string(result.diffusionIterations) +
        " conjugate-gradient iterations, " + seconds + " s)" +
        (result.bootstrapped ? "; the iteration is bootstrapped from it" : "");
    }
    if (result.nearLightVirtualLights > 0)
    {
      char share[32];
      std::snprintf(share, sizeof(share), "%.1f", 100.0 * result.nearLightScatteredFraction);
      guess += "\n  near-light scattering: " + std::to_string(result.nearLightVirtualLights) +
        " virtual light(s) scatter the first collisions next to the lights (" + share +
        " % of the scattered power; NearLightFluence)";
    }
    vtkOutputWindow::GetInstance()->DisplayText(
      ("RTEInitialApproximation: " + this->Effects.Report() + guess + "\n").c_str());
  }
};

int vtkRTEInitialApproximation::ExecuteStage(vtkImageData* input, vtkImageData* output,
  vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  Run run{ this, input, output, inputVector, outputVector };
  bool ok = run.ReadScene() && run.ApplyAccuracy() && run.DecideEffects() &&
    run.CheckTransportCorrection();
  if (!this->InputsAgree(run.Slab.parallel, ok, run.Message))
  {
    run.Output->Initialize();
    return 0;
  }
  run.ApplyTransportCorrection();
  ok = run.MakeProblemAndBackend();
  if (!this->InputsAgree(run.Slab.parallel, ok, run.Message))
  {
    run.Output->Initialize();
    return 0;
  }
  rtevtk::WarnIfBackendDiffers(this, this->Backend, *run.Backend, run.BackendNote);
  run.WarnIfUnresolved();
  rtevtk::ControllerCommunicator comm(run.Slab.parallel, run.Slab.layout);
  ok = run.Solve(comm);
  if (!this->ResultsAgree(run.Slab.parallel, ok, run.Message))
  {
    run.Output->Initialize();
    return 0;
  }
  run.WarnNotes();
  run.WriteArrays();
  run.WriteFieldData();
  run.PrintReport();
  return 1;
}

void vtkRTEInitialApproximation::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "DensityScale: " << this->DensityScale << "\n";
  os << indent << "UseAlbedoArray: " << this->UseAlbedoArray << " Albedo: " << this->Albedo << "\n";
  os << indent << "UseAnisotropyArray: " << this->UseAnisotropyArray
     << " Anisotropy: " << this->Anisotropy << "\n";
  os << indent << "LightPosition: " << this->LightPosition[0] << " " << this->LightPosition[1]
     << " " << this->LightPosition[2] << " LightPower: " << this->LightPower << "\n";
  os << indent << "AdditionalLights: " << this->GetNumberOfAdditionalLights() << "\n";
  os << indent << "RayMarchStep: " << this->RayMarchStep << " OpticalDepthMethod: "
     << this->OpticalDepthMethod << " TransportCorrection: " << this->TransportCorrection
     << " NearLightCells: " << this->NearLightCells << "\n";
  os << indent << "DiffusionGuess: " << this->DiffusionGuess << "\n";
  os << indent << "MediaGuess: " << this->MediaGuess << " Bootstrap: " << this->Bootstrap << "\n";
  os << indent << "Backend: " << this->Backend << "\n";
}
