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

vtkRTEVolumeRender::vtkRTEVolumeRender() = default;
vtkRTEVolumeRender::~vtkRTEVolumeRender() = default;

int vtkRTEVolumeRender::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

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

int vtkRTEVolumeRender::RequestUpdateExtent(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  // each rank renders its slab (and the ghost layers its samples interpolate from); one rank
  // renders the whole volume
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  rtevtk::RequestLatticeSlab(request, 
    inInfo, outputVector->GetInformationObject(0), rtevtk::InputLatticeAssociation(inInfo));
  return 1;
}

int vtkRTEVolumeRender::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  const rtevtk::InterruptScope interrupt; // Ctrl-C stops this stage (vtkRTEAdapter.h)
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* output = vtkImageData::GetData(outputVector);
  if (!input || !output)
  {
    vtkErrorMacro("VolumeRender needs image data (vtkImageData) as input.");
    return 0;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::string message;
  bool ok = true;
  if (this->CameraMode != 0 && this->CameraMode != 1)
  {
    ok = false;
    message = "CameraMode is " + std::to_string(this->CameraMode) + ": it must be 0 (Auto) or 1 (Custom)";
  }
  else if (!(this->Gamma > 0.0) || !std::isfinite(this->Gamma) || !(this->Exposure >= 0.0) ||
    !std::isfinite(this->Exposure))
  {
    ok = false;
    message = "Gamma is " + rtevtk::Num(this->Gamma) + " and Exposure " +
      rtevtk::Num(this->Exposure) + ": Gamma must be > 0 and Exposure >= 0 (0: automatic)";
  }

  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  // the media term only where the effects simulated one (InitialApproximation's Effects)
  vtkDataArray* mediaFlag =
    input->GetFieldData() ? input->GetFieldData()->GetArray("EffectsMediaTerm") : nullptr;
  const bool effectsHaveMedia = !mediaFlag || mediaFlag->GetTuple1(0) != 0.0;
  const bool includeMedia = this->IncludeMediaTerm && effectsHaveMedia;
  vtkNew<vtkImageData> slabImage;
  slabImage->ShallowCopy(input);
  rtevtk::SlabContext slab;
  rtevtk::Association assoc = rtevtk::Association::Points;
  rte::Scene scene;
  rte::Problem problem;
  std::unique_ptr<rte::Backend> backend;
  std::string note;
  ok = ok && rtevtk::PrepareSolution(inInfo, outInfo, slabImage, this->Backend, slab, assoc,
               scene, problem, backend, note, message);
  const double scale = ok ? problem.FluenceScale() : 1.0;
  const std::size_t n = ok ? problem.StoredPoints() : 0;
  const int numLights = static_cast<int>(problem.lights.size());
  vtkDataSetAttributes* attr = rtevtk::Attributes(slabImage, assoc);
  std::vector<float> depth(n * numLights);
  rte::RadianceField radiance;
  if (ok && n > 0)
  {
    vtkDataArray* tau = attr->GetArray(rtevtk::kOpticalDepth);
    if (!tau || tau->GetNumberOfComponents() != numLights ||
      static_cast<std::size_t>(tau->GetNumberOfTuples()) != n)
    {
      ok = false;
      message = "The input's 'OpticalDepth' array is missing or does not have one component per "
                "light (" + std::to_string(numLights) +
        "): connect the output of InitialApproximation or FCCIteration";
    }
    else
    {
      rtevtk::CopyValues(tau, depth.data());
    }
    if (ok && includeMedia)
    {
      vtkDataArray* omitted =
        input->GetFieldData() ? input->GetFieldData()->GetArray("RadianceOmitted") : nullptr;
      if (!attr->GetArray(rtevtk::kMediaRadiance) && omitted && omitted->GetTuple1(0) != 0.0)
      {
        ok = false;
        message = "The input has no 'MediaRadiance': the FCC Iteration's OutputRadiance is off "
                  "(fluence only). Turn OutputRadiance on to render the media term, or "
                  "IncludeMediaTerm off for the direct term alone";
      }
      else
        ok = rtevtk::ReadRadianceArray(attr, rtevtk::kMediaRadiance, scale, radiance, message);
    }
  }
  else if (ok)
  {
    radiance.Resize(0);
  }

  rte::CameraSpec camera;
  if (this->CameraMode == 0)
  {
    const double* v = this->ViewDirection;
    const double norm2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if (ok && !(norm2 > 0.0 && std::isfinite(norm2)))
    {
      ok = false;
      message = "ViewDirection is (" + rtevtk::Num(v[0]) + ", " + rtevtk::Num(v[1]) + ", " +
        rtevtk::Num(v[2]) + "): it must be a finite, non-zero vector (the direction the camera looks in)";
    }
    camera = rte::AutoCamera(scene.grid, this->ViewDirection, this->CameraViewUp,
      this->CameraViewAngle, this->ImageResolution[0], this->ImageResolution[1]);
    camera.parallel = this->CameraParallelProjection;
  }
  else
  {
    for (int c = 0; c < 3; ++c)
    {
      camera.position[c] = this->CameraPosition[c];
      camera.focalPoint[c] = this->CameraFocalPoint[c];
      camera.viewUp[c] = this->CameraViewUp[c];
    }
    camera.viewAngle = this->CameraViewAngle;
    camera.parallel = this->CameraParallelProjection;
    camera.parallelScale = this->CameraParallelScale;
    camera.width = this->ImageResolution[0];
    camera.height = this->ImageResolution[1];
  }
  RteCamera cam{};
  if (ok)
  {
    rte::Status st = rte::MakeCamera(problem, camera, cam);
    ok = st.Ok();
    message = st.message;
  }
  if (!rtevtk::AgreeAll(slab.parallel, ok))
  {
    // a bad input or property: the same unchanged request fails the same way, reported once
    const std::string text = rtevtk::FailureMessage(slab.parallel, ok, message);
    if (rtevtk::FirstReport(this, text))
      vtkErrorMacro(<< text);
    return 0;
  }
  if (this->Backend != 0 && backend->Kind() != static_cast<rte::BackendKind>(this->Backend))
  {
    vtkWarningMacro(<< note);
  }

  // the samples of every eye ray are split among the slabs at the voxel boundaries between
  // their layers, so the slabs' partial images composite to the one-rank image
  const rtevtk::SlabLayout& layout = slab.layout;
  const float sz = problem.lattice.sz;
  std::vector<float> zLo(layout.ranks), zHi(layout.ranks);
  for (int r = 0; r < layout.ranks; ++r)
  {
    zLo[r] = layout.LowerNeighbour(r) < 0 ? -3.0e38f : (layout.zBegin[r] - 0.5f) * sz;
    zHi[r] = layout.UpperNeighbour(r) < 0 ? 3.0e38f : (layout.zEnd[r] - 0.5f) * sz;
    if (layout.Empty(r))
    {
      zLo[r] = zHi[r] = 0.0f;
    }
  }
  rte::RenderInputs inputs;
  inputs.opticalDepth = &depth;
  inputs.mediaRadiance = includeMedia ? &radiance : nullptr;
  inputs.step = static_cast<float>(this->SampleDistance);
  if (slab.parallel.distributed)
  {
    inputs.zOwnedLo = zLo[slab.parallel.rank];
    inputs.zOwnedHi = zHi[slab.parallel.rank];
  }
  rte::RenderImage image;
  rte::Status st;
  if (n > 0)
  {
    st = rte::RunVolumeRender(*backend, problem, inputs, camera, image,
      rtevtk::MakeProgress(this, 0.0, 0.9, "Volume rendering"));
  }
  else
  {
    image.width = camera.width;
    image.height = camera.height;
    image.radiance.assign(static_cast<std::size_t>(camera.width) * camera.height, 0.0f);
    image.opacity = image.radiance;
  }
  ok = st.Ok();
  if (!rtevtk::AgreeAll(slab.parallel, ok))
  {
    vtkErrorMacro(<< rtevtk::FailureMessage(slab.parallel, ok, st.message, st.code == rte::ErrorCode::CommunicationError));
    return 0;
  }
  if (slab.parallel.distributed)
  {
    const std::vector<int> order =
      rtevtk::SlabVisibilityOrder(zLo, zHi, cam.parallel != 0, cam.eye.z, cam.forward.z);
    ok = rtevtk::CompositeImages(
      slab.parallel, order, image.width, image.height, image.radiance, image.opacity, message);
    if (!rtevtk::AgreeAll(slab.parallel, ok))
    {
      vtkErrorMacro(<< rtevtk::FailureMessage(slab.parallel, ok, message));
      return 0;
    }
    if (slab.parallel.rank != 0)
    {
      // the composited image lives on rank 0
      output->SetExtent(0, -1, 0, -1, 0, -1);
      return 1;
    }
  }

  int extent[6] = { 0, image.width - 1, 0, image.height - 1, 0, 0 };
  output->SetExtent(extent);
  output->SetSpacing(1.0, 1.0, 1.0);
  output->SetOrigin(0.0, 0.0, 0.0);
  const std::size_t pixels = static_cast<std::size_t>(image.width) * image.height;
  vtkPointData* pd = output->GetPointData();
  rtevtk::AddArray(pd, "Radiance", image.radiance.data(), pixels, 1, scale);
  rtevtk::AddArray(pd, "Opacity", image.opacity.data(), pixels, 1, 1.0);
  double exposureUsed = 0.0;
  const std::vector<unsigned char> rgb = rte::ToneMap(image,
    this->Exposure > 0.0 ? this->Exposure * scale : 0.0, this->Gamma, &exposureUsed);
  vtkNew<vtkUnsignedCharArray> color;
  color->SetName("Color");
  color->SetNumberOfComponents(3);
  color->SetNumberOfTuples(static_cast<vtkIdType>(pixels));
  std::copy(rgb.begin(), rgb.end(), color->GetPointer(0));
  pd->AddArray(color);
  pd->SetActiveScalars("Color");

  vtkFieldData* fd = output->GetFieldData();
  rtevtk::SetFieldValue(fd, "Exposure", exposureUsed / scale);
  rtevtk::SetFieldString(fd, "VolumeRenderBackend", backend->Description());
  rtevtk::SetFieldString(fd, "RenderedEffects", includeMedia ? "direct + single scattering + media term"
      : "direct + single scattering (no media term)");
  rtevtk::SetFieldValue(fd, "NumberOfRanks", slab.parallel.size);
  if (slab.parallel.distributed)
    rtevtk::SetFieldString(fd, "ImageCompositor", rtevtk::ImageCompositorName());
  rtevtk::SetFieldValue(fd, "VolumeRenderSeconds",
    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  rtevtk::ClearReport(this);
  this->UpdateProgress(1.0);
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
