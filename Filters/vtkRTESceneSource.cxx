#include "vtkRTESceneSource.h"

#include "vtkDoubleArray.h"
#include "vtkFieldData.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include "vtkRTEAdapter.h"

#include "rte/Backend.h"
#include "rte/Scenes.h"

#include <algorithm>
#include <cmath>
#include <new>
#include <sstream>
#include <string>

vtkStandardNewMacro(vtkRTESceneSource);

vtkRTESceneSource::vtkRTESceneSource()
{
  this->SetNumberOfInputPorts(0);
}

vtkRTESceneSource::~vtkRTESceneSource() = default;

int vtkRTESceneSource::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  int extent[6] = { 0, std::max(0, this->Dimensions[0] - 1), 0,
    std::max(0, this->Dimensions[1] - 1), 0, std::max(0, this->Dimensions[2] - 1) };
  double spacing[3] = { this->Spacing, this->Spacing, this->Spacing };
  double origin[3] = { 0.0, 0.0, 0.0 };
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
  outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
  // the source generates whatever UPDATE_EXTENT asks for (a slab of a distributed run); it does
  // not set CAN_PRODUCE_SUB_EXTENT, which would make the executive split the request again
  return 1;
}

std::string vtkRTESceneSource::CheckProperties() const
{
  std::ostringstream e;
  if (this->Scene < 0 || this->Scene > 3)
  {
    e << "Scene is " << this->Scene
      << ": it must be 0 (Cloud), 1 (SmokePlume), 2 (TissuePhantom) or 3 (HomogeneousCube).";
    return e.str();
  }
  for (int c = 0; c < 3; ++c)
  {
    if (this->Dimensions[c] < 1 || this->Dimensions[c] > 4096)
    {
      e << "Dimensions[" << c << "] is " << this->Dimensions[c] << ": it must be in [1, 4096].";
      return e.str();
    }
  }
  if (!(this->Spacing > 0.0) || !std::isfinite(this->Spacing))
  {
    e << "Spacing is " << this->Spacing << ": it must be > 0.";
    return e.str();
  }
  return std::string();
}

namespace
{
// The scene's layers [zBegin, zEnd) (the requested slab), refused before allocating when this
// rank's memory cannot hold them; an empty string or why not
std::string MakeLayers(int kind, const rte::SceneOptions& o, int zBegin, int zEnd, double spacing,
                       rte::Scene& scene)
{
  std::ostringstream e;
  // the scene's three float arrays are built in the core and copied into the output (6 floats
  // per point at the peak)
  const double points = static_cast<double>(o.dims[0]) * o.dims[1] * std::max(0, zEnd - zBegin);
  const double needed = 24.0 * points;
  const double available = static_cast<double>(rte::HostMemoryForInputs());
  if (needed > available)
  {
    e << "Dimensions (" << o.dims[0] << ", " << o.dims[1] << ", " << o.dims[2] << ") need "
      << needed / 1e9 << " GB for the scene's arrays on this rank but " << available / 1e9
      << " GB of memory is available.";
    return e.str();
  }
  try
  {
    scene = rte::MakeSceneLayers(static_cast<rte::SceneKind>(kind), o, zBegin, zEnd);
  }
  catch (const std::bad_alloc&)
  {
    e << "Dimensions (" << o.dims[0] << ", " << o.dims[1] << ", " << o.dims[2]
      << "): the scene's arrays could not be allocated (" << needed / 1e9 << " GB).";
    return e.str();
  }
  for (float v : scene.medium.extinction)
  {
    if (!std::isfinite(v))
    {
      e << "Spacing is " << spacing << ": the scene's extinction (its optical "
        << "thickness per voxel divided by Spacing) is " << v
        << ", beyond the float range; use a larger Spacing (other units).";
      return e.str();
    }
  }
  return std::string();
}

// The slab as the output image: Extinction, Albedo and Anisotropy point arrays, and the
// scene's light as field data (SuggestedLightPosition, SuggestedLightPower)
void WriteScene(const rte::Scene& scene, const rte::SceneOptions& o, int zBegin, int zEnd,
                vtkImageData* output)
{
  output->SetExtent(0, o.dims[0] - 1, 0, o.dims[1] - 1, zBegin, zEnd - 1);
  output->SetSpacing(o.spacing, o.spacing, o.spacing);
  output->SetOrigin(0.0, 0.0, 0.0);
  const vtkIdType n = static_cast<vtkIdType>(scene.medium.extinction.size());
  auto add = [&](const char* name, const std::vector<float>& v) {
    vtkNew<vtkFloatArray> a;
    a->SetName(name);
    a->SetNumberOfTuples(n);
    std::copy(v.begin(), v.end(), a->GetPointer(0));
    output->GetPointData()->AddArray(a);
  };
  add("Extinction", scene.medium.extinction);
  add("Albedo", scene.medium.albedo);
  add("Anisotropy", scene.medium.anisotropy);
  output->GetPointData()->SetActiveScalars("Extinction");

  vtkNew<vtkDoubleArray> pos;
  pos->SetName("SuggestedLightPosition");
  pos->SetNumberOfComponents(3);
  pos->InsertNextTuple(scene.lights[0].position.data());
  vtkNew<vtkDoubleArray> pow;
  pow->SetName("SuggestedLightPower");
  pow->InsertNextValue(scene.lights[0].power);
  output->GetFieldData()->AddArray(pos);
  output->GetFieldData()->AddArray(pow);
}
} // namespace

int vtkRTESceneSource::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkImageData* output = vtkImageData::GetData(outputVector);
  // a bad property: the same unchanged request fails the same way, reported once
  auto fail = [this](const std::string& text) {
    if (rtevtk::FirstReport(this, text))
      vtkErrorMacro(<< text);
    return 0;
  };
  std::string message = this->CheckProperties();
  if (!message.empty())
  {
    return fail(message);
  }
  rte::SceneOptions o;
  o.dims = { { this->Dimensions[0], this->Dimensions[1], this->Dimensions[2] } };
  o.spacing = this->Spacing;
  o.extinction = this->HomogeneousExtinction;
  o.albedo = this->HomogeneousAlbedo;
  o.anisotropy = this->HomogeneousAnisotropy;
  // the requested extent only (a slab of a distributed run), whole rows and layers
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  int update[6] = { 0, o.dims[0] - 1, 0, o.dims[1] - 1, 0, o.dims[2] - 1 };
  if (outInfo->Has(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT()))
  {
    outInfo->Get(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), update);
  }
  const int zBegin = std::max(0, update[4]);
  const int zEnd = std::min(o.dims[2], update[5] + 1);
  rte::Scene scene;
  message = MakeLayers(this->Scene, o, zBegin, zEnd, this->Spacing, scene);
  if (!message.empty())
  {
    return fail(message);
  }
  WriteScene(scene, o, zBegin, zEnd, output);
  rtevtk::ClearReport(this);
  return 1;
}

void vtkRTESceneSource::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Scene: " << this->Scene << "\n";
  os << indent << "Dimensions: " << this->Dimensions[0] << " " << this->Dimensions[1] << " "
     << this->Dimensions[2] << "\n";
  os << indent << "Spacing: " << this->Spacing << "\n";
}
