#include "vtkRTEVolumeRender.h"

#include "vtkRTEAdapter.h"
#include "vtkRTECompositing.h"
#include "vtkRTEParallel.h"

#include "vtkDataSetAttributes.h"
#include "vtkFieldData.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnsignedCharArray.h"

#include "rte/Stages.h"

#include <chrono>
#include <cmath>

vtkStandardNewMacro(vtkRTEVolumeRender);

// The solution as Run reads it from the input (Run::S), and what it was read from (Run::Key).
struct vtkRTEVolumeRender::Solution
{
  vtkImageData* input = nullptr;
  vtkMTimeType inputTime = 0;
  int backendOption = -1;
  bool includeMediaOption = true;
  int piece = 0, pieces = 1;
  int extent[6] = { 0, -1, 0, -1, 0, -1 };

  rtevtk::SlabContext slab;
  rtevtk::Association assoc = rtevtk::Association::Points;
  rte::Scene scene;
  rte::Problem problem;
  std::unique_ptr<rte::Backend> backend;
  std::string backendNote;
  double scale = 1.0;
  std::size_t n = 0;
  std::vector<float> depth;
  rte::RadianceField radiance;
};

vtkRTEVolumeRender::vtkRTEVolumeRender() = default;
vtkRTEVolumeRender::~vtkRTEVolumeRender() = default;

int vtkRTEVolumeRender::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  const int w = this->ImageResolution[0] > 0 ? this->ImageResolution[0] : 1;
  const int h = this->ImageResolution[1] > 0 ? this->ImageResolution[1] : 1;
  int extent[6] = { 0, w - 1, 0, h - 1, 0, 0 };
  double spacing[3] = { 1.0, 1.0, 1.0 };
  double origin[3] = { 0.0, 0.0, 0.0 };
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
  outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
  return 1;
}

// One RequestData, as named steps over the state they share: the options, this rank's slab of
// the solution, the camera; the render; the compositing of the ranks; the image.
struct vtkRTEVolumeRender::Run
{
  vtkRTEVolumeRender* F;
  vtkImageData* Input;
  vtkImageData* Output;
  vtkInformationVector** InputVector;
  vtkInformationVector* OutputVector;
  std::chrono::steady_clock::time_point T0 = std::chrono::steady_clock::now();

  std::string Message;
  bool IncludeMedia = true;
  vtkNew<vtkImageData> SlabImage;
  // what is read from the input (kept for the next run with KeepSolution)
  std::unique_ptr<vtkRTEVolumeRender::Solution> S{ new vtkRTEVolumeRender::Solution };
  rte::CameraSpec Camera;
  RteCamera Cam{};
  std::vector<float> ZLo, ZHi; // each rank's share of every eye ray, in solver z
  rte::RenderImage Image;

  // the options' values; the media term only where the effects simulated one
  bool ReadOptions()
  {
    if (F->CameraMode != 0 && F->CameraMode != 1)
    {
      this->Message = "CameraMode is " + std::to_string(F->CameraMode) + ": it must be 0 (Auto) or 1 (Custom)";
      return false;
    }
    if (!(F->Gamma > 0.0) || !std::isfinite(F->Gamma) || !(F->Exposure >= 0.0) ||
      !std::isfinite(F->Exposure))
    {
      this->Message = "Gamma is " + rtevtk::Num(F->Gamma) + " and Exposure " +
        rtevtk::Num(F->Exposure) + ": Gamma must be > 0 and Exposure >= 0 (0: automatic)";
      return false;
    }
    vtkDataArray* mediaFlag =
      this->Input->GetFieldData() ? this->Input->GetFieldData()->GetArray("EffectsMediaTerm") : nullptr;
    const bool effectsHaveMedia = !mediaFlag || mediaFlag->GetTuple1(0) != 0.0;
    this->IncludeMedia = F->IncludeMediaTerm && effectsHaveMedia;
    return true;
  }

  // the key of what ReadSolution reads: the input and the options and piece it depends on
  void Key(vtkRTEVolumeRender::Solution& k) const
  {
    vtkInformation* outInfo = this->OutputVector->GetInformationObject(0);
    k.input = this->Input;
    k.inputTime = this->Input->GetMTime();
    k.backendOption = F->Backend;
    k.includeMediaOption = this->IncludeMedia;
    k.piece = outInfo->Has(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER())
      ? outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_PIECE_NUMBER())
      : 0;
    k.pieces = outInfo->Has(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_PIECES())
      ? outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_NUMBER_OF_PIECES())
      : 1;
    std::copy(this->Input->GetExtent(), this->Input->GetExtent() + 6, k.extent);
  }

  // the solution kept from the last run (KeepSolution) if it was read from the same input
  bool TakeKept()
  {
    std::unique_ptr<vtkRTEVolumeRender::Solution>& kept = F->Kept;
    if (!F->KeepSolution || !kept)
    {
      kept.reset();
      return false;
    }
    vtkRTEVolumeRender::Solution k;
    this->Key(k);
    const bool same = kept->input == k.input && kept->inputTime == k.inputTime &&
      kept->backendOption == k.backendOption && kept->includeMediaOption == k.includeMediaOption &&
      kept->piece == k.piece && kept->pieces == k.pieces &&
      std::equal(k.extent, k.extent + 6, kept->extent);
    if (same)
      this->S = std::move(kept); // given back by Keep() when this run succeeds
    kept.reset();
    return same;
  }

  // after a successful run, with KeepSolution: the solution for the next run
  void Keep()
  {
    if (!F->KeepSolution)
      return;
    this->Key(*this->S);
    F->Kept = std::move(this->S);
  }

  // this rank's slab of the solution: the optical depths and the media radiance
  bool ReadSolution()
  {
    if (this->TakeKept())
      return true;
    vtkInformation* inInfo = this->InputVector[0]->GetInformationObject(0);
    vtkInformation* outInfo = this->OutputVector->GetInformationObject(0);
    this->SlabImage->ShallowCopy(this->Input);
    Solution& sol = *this->S;
    if (!rtevtk::PrepareSolution(inInfo, outInfo, this->SlabImage, F->Backend, sol.slab, sol.assoc,
          sol.scene, sol.problem, sol.backend, sol.backendNote, this->Message))
      return false;
    this->S->scale = this->S->problem.FluenceScale();
    this->S->n = this->S->problem.StoredPoints();
    const std::size_t n = this->S->n;
    const int numLights = static_cast<int>(this->S->problem.lights.size());
    vtkDataSetAttributes* attr = rtevtk::Attributes(this->SlabImage, this->S->assoc);
    this->S->depth.assign(n * numLights, 0.0f);
    if (n == 0)
    {
      this->S->radiance.Resize(0);
      return true;
    }
    vtkDataArray* tau = attr->GetArray(rtevtk::kOpticalDepth);
    if (!tau || tau->GetNumberOfComponents() != numLights ||
      static_cast<std::size_t>(tau->GetNumberOfTuples()) != n)
    {
      this->Message = "The input's 'OpticalDepth' array is missing or does not have one component "
                      "per light (" + std::to_string(numLights) +
        "): connect the output of InitialApproximation or FCCIteration";
      return false;
    }
    rtevtk::CopyValues(tau, this->S->depth.data());
    if (!this->IncludeMedia)
      return true;
    vtkDataArray* omitted =
      this->Input->GetFieldData() ? this->Input->GetFieldData()->GetArray("RadianceOmitted") : nullptr;
    if (!attr->GetArray(rtevtk::kMediaRadiance) && omitted && omitted->GetTuple1(0) != 0.0)
    {
      this->Message = "The input has no 'MediaRadiance': the FCC Iteration's OutputRadiance is off "
                      "(fluence only). Turn OutputRadiance on to render the media term, or "
                      "IncludeMediaTerm off for the direct term alone";
      return false;
    }
    if (!rtevtk::ReadRadianceArray(attr, rtevtk::kMediaRadiance, this->S->scale, this->S->radiance, this->Message))
      return false;
    // near-light scattering: the once-scattered light of the virtual lights, rendered as an
    // isotropic radiance phi / (4 pi) in every direction
    const std::vector<float> phi = rtevtk::OptionalScalars(attr, rtevtk::kNearLightFluence, n, this->S->scale);
    if (!phi.empty() && this->S->radiance.points == n)
    {
      for (int d = 0; d < RTE_NUM_DIRS; ++d)
      {
        float* l = this->S->radiance.Direction(d);
        for (std::size_t p = 0; p < n; ++p)
          l[p] += static_cast<float>(phi[p] / (4.0 * M_PI));
      }
    }
    return true;
  }

  // the camera: Auto looks at the volume's centre from ViewDirection, Custom as given
  bool MakeCamera()
  {
    rte::CameraSpec& camera = this->Camera;
    if (F->CameraMode == 0)
    {
      const double* v = F->ViewDirection;
      const double norm2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
      if (!(norm2 > 0.0 && std::isfinite(norm2)))
      {
        this->Message = "ViewDirection is (" + rtevtk::Num(v[0]) + ", " + rtevtk::Num(v[1]) + ", " +
          rtevtk::Num(v[2]) + "): it must be a finite, non-zero vector (the direction the camera looks in)";
        return false;
      }
      camera = rte::AutoCamera(this->S->scene.grid, F->ViewDirection, F->CameraViewUp,
        F->CameraViewAngle, F->ImageResolution[0], F->ImageResolution[1]);
      camera.parallel = F->CameraParallelProjection;
    }
    else
    {
      for (int c = 0; c < 3; ++c)
      {
        camera.position[c] = F->CameraPosition[c];
        camera.focalPoint[c] = F->CameraFocalPoint[c];
        camera.viewUp[c] = F->CameraViewUp[c];
      }
      camera.viewAngle = F->CameraViewAngle;
      camera.parallel = F->CameraParallelProjection;
      camera.parallelScale = F->CameraParallelScale;
      camera.width = F->ImageResolution[0];
      camera.height = F->ImageResolution[1];
    }
    rte::Status st = rte::MakeCamera(this->S->problem, camera, this->Cam);
    this->Message = st.message;
    return st.Ok();
  }

  // the render of this rank's samples: every eye ray's samples are split among the slabs at
  // the voxel boundaries between their layers, so the partial images composite to the one-rank
  // image
  rte::Status Render()
  {
    const rtevtk::SlabLayout& layout = this->S->slab.layout;
    const float sz = this->S->problem.lattice.sz;
    this->ZLo.assign(layout.ranks, 0.0f);
    this->ZHi.assign(layout.ranks, 0.0f);
    for (int r = 0; r < layout.ranks; ++r)
    {
      this->ZLo[r] = layout.LowerNeighbour(r) < 0 ? -3.0e38f : (layout.zBegin[r] - 0.5f) * sz;
      this->ZHi[r] = layout.UpperNeighbour(r) < 0 ? 3.0e38f : (layout.zEnd[r] - 0.5f) * sz;
      if (layout.Empty(r))
        this->ZLo[r] = this->ZHi[r] = 0.0f;
    }
    rte::RenderInputs inputs;
    inputs.opticalDepth = &this->S->depth;
    inputs.mediaRadiance = this->IncludeMedia ? &this->S->radiance : nullptr;
    inputs.step = static_cast<float>(F->SampleDistance);
    if (this->S->slab.parallel.distributed)
    {
      inputs.zOwnedLo = this->ZLo[this->S->slab.parallel.rank];
      inputs.zOwnedHi = this->ZHi[this->S->slab.parallel.rank];
    }
    if (this->S->n > 0)
      return rte::RunVolumeRender(*this->S->backend, this->S->problem, inputs, this->Camera, this->Image,
        rtevtk::MakeProgress(F, 0.0, 0.9, "Volume rendering"));
    this->Image.width = this->Camera.width;
    this->Image.height = this->Camera.height;
    this->Image.radiance.assign(static_cast<std::size_t>(this->Camera.width) * this->Camera.height, 0.0f);
    this->Image.opacity = this->Image.radiance;
    return rte::Status::Success();
  }

  // the ranks' partial images in visibility order, onto rank 0
  bool Composite()
  {
    const std::vector<int> order = rtevtk::SlabVisibilityOrder(
      this->ZLo, this->ZHi, this->Cam.parallel != 0, this->Cam.eye.z, this->Cam.forward.z);
    return rtevtk::CompositeImages(this->S->slab.parallel, order, this->Image.width,
      this->Image.height, this->Image.radiance, this->Image.opacity, this->Message);
  }

  // Radiance, Opacity and the tone-mapped Color, with the field data
  void WriteImage()
  {
    const rte::RenderImage& image = this->Image;
    vtkImageData* output = this->Output;
    int extent[6] = { 0, image.width - 1, 0, image.height - 1, 0, 0 };
    output->SetExtent(extent);
    output->SetSpacing(1.0, 1.0, 1.0);
    output->SetOrigin(0.0, 0.0, 0.0);
    const std::size_t pixels = static_cast<std::size_t>(image.width) * image.height;
    vtkPointData* pd = output->GetPointData();
    rtevtk::AddArray(pd, "Radiance", image.radiance.data(), pixels, 1, this->S->scale);
    rtevtk::AddArray(pd, "Opacity", image.opacity.data(), pixels, 1, 1.0);
    double exposureUsed = 0.0;
    const std::vector<unsigned char> rgb = rte::ToneMap(image,
      F->Exposure > 0.0 ? F->Exposure * this->S->scale : 0.0, F->Gamma, &exposureUsed);
    vtkNew<vtkUnsignedCharArray> color;
    color->SetName("Color");
    color->SetNumberOfComponents(3);
    color->SetNumberOfTuples(static_cast<vtkIdType>(pixels));
    std::copy(rgb.begin(), rgb.end(), color->GetPointer(0));
    pd->AddArray(color);
    pd->SetActiveScalars("Color");

    vtkFieldData* fd = output->GetFieldData();
    rtevtk::SetFieldValue(fd, "Exposure", exposureUsed / this->S->scale);
    rtevtk::SetFieldString(fd, "VolumeRenderBackend", this->S->backend->Description());
    rtevtk::SetFieldString(fd, "RenderedEffects", this->IncludeMedia
        ? "direct + single scattering + media term"
        : "direct + single scattering (no media term)");
    rtevtk::SetFieldValue(fd, "NumberOfRanks", this->S->slab.parallel.size);
    if (this->S->slab.parallel.distributed)
      rtevtk::SetFieldString(fd, "ImageCompositor", rtevtk::ImageCompositorName());
    rtevtk::SetFieldValue(fd, "VolumeRenderSeconds",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - this->T0).count());
  }
};

int vtkRTEVolumeRender::ExecuteStage(vtkImageData* input, vtkImageData* output,
  vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  Run run{ this, input, output, inputVector, outputVector };
  bool ok = run.ReadOptions() && run.ReadSolution() && run.MakeCamera();
  if (!this->InputsAgree(run.S->slab.parallel, ok, run.Message))
    return 0;
  rtevtk::WarnIfBackendDiffers(this, this->Backend, *run.S->backend, run.S->backendNote);
  const rte::Status st = run.Render();
  if (!this->ResultsAgree(run.S->slab.parallel, st.Ok(), st.message,
        st.code == rte::ErrorCode::CommunicationError))
    return 0;
  if (run.S->slab.parallel.distributed)
  {
    ok = run.Composite();
    if (!this->ResultsAgree(run.S->slab.parallel, ok, run.Message))
      return 0;
    if (run.S->slab.parallel.rank != 0)
    {
      // the composited image lives on rank 0
      run.Output->SetExtent(0, -1, 0, -1, 0, -1);
      run.Keep();
      return 1;
    }
  }
  run.WriteImage();
  run.Keep();
  return 1;
}

void vtkRTEVolumeRender::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "CameraMode: " << this->CameraMode << "\n";
  os << indent << "ImageResolution: " << this->ImageResolution[0] << " x "
     << this->ImageResolution[1] << "\n";
  os << indent << "SampleDistance: " << this->SampleDistance << "\n";
  os << indent << "IncludeMediaTerm: " << this->IncludeMediaTerm << "\n";
  os << indent << "Exposure: " << this->Exposure << " Gamma: " << this->Gamma << "\n";
  os << indent << "Backend: " << this->Backend << "\n";
}
