#include "vtkRTEAdapter.h"

#include "vtkAOSDataArrayTemplate.h"
#include "vtkAlgorithm.h"
#include "vtkArrayDispatch.h"
#include "vtkCellData.h"
#include "vtkDataArray.h"
#include "vtkDataArrayRange.h"
#include "vtkDoubleArray.h"
#include "vtkFieldData.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkStringArray.h"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cfloat>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

namespace rtevtk
{

const char* const kMediumExtinction = "MediumExtinction";
const char* const kMediumAlbedo = "MediumAlbedo";
const char* const kMediumAnisotropy = "MediumAnisotropy";
const char* const kTransportExtinction = "TransportExtinction";
const char* const kTransportAlbedo = "TransportAlbedo";
const char* const kDirectFluence = "DirectFluence";
const char* const kOpticalDepth = "OpticalDepth";
const char* const kSource = "Source";
const char* const kMediaRadiance = "MediaRadiance";
const char* const kMediaFluence = "MediaFluence";
const char* const kDiffusionFluence = "DiffusionFluence";
const char* const kNearLightFluence = "NearLightFluence";
const char* const kTotalFluence = "TotalFluence";
const char* const kLightPositions = "LightPositions";
const char* const kLightPowers = "LightPowers";

namespace
{
bool IsIdentity(vtkMatrix3x3* m)
{
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      if (m->GetElement(r, c) != (r == c ? 1.0 : 0.0))
      {
        return false;
      }
    }
  }
  return true;
}

// Lattice index range [lo, hi] along each axis for an extent and association.
void LatticeRange(const int extent[6], Association association, int lo[3], int hi[3])
{
  for (int a = 0; a < 3; ++a)
  {
    lo[a] = extent[2 * a];
    hi[a] = extent[2 * a + 1];
    if (association == Association::Cells && hi[a] > lo[a])
    {
      hi[a] -= 1; // cells between points; a flat axis keeps its single cell layer
    }
  }
}
} // namespace

bool LatticeGeometry(vtkImageData* image, const int wholeExtent[6], Association association,
                     rte::GridGeometry& grid, std::string& message)
{
  if (!IsIdentity(image->GetDirectionMatrix()))
  {
    message = "the input image has a non-identity direction matrix: oriented images are not "
              "supported";
    return false;
  }
  double origin[3], spacing[3];
  image->GetOrigin(origin);
  image->GetSpacing(spacing);
  int lo[3], hi[3];
  LatticeRange(wholeExtent, association, lo, hi);
  for (int a = 0; a < 3; ++a)
  {
    grid.dims[a] = hi[a] - lo[a] + 1;
    grid.spacing[a] = spacing[a];
    const bool flatCells = association == Association::Cells &&
      wholeExtent[2 * a + 1] == wholeExtent[2 * a];
    grid.origin[a] = origin[a] + lo[a] * spacing[a] +
      ((association == Association::Cells && !flatCells) ? 0.5 * spacing[a] : 0.0);
  }
  return true;
}

rte::Slab LocalSlab(vtkImageData* image, const int wholeExtent[6], Association association)
{
  int wlo[3], whi[3], llo[3], lhi[3];
  LatticeRange(wholeExtent, association, wlo, whi);
  LatticeRange(image->GetExtent(), association, llo, lhi);
  rte::Slab slab;
  slab.zBegin = llo[2] - wlo[2];
  slab.zEnd = lhi[2] - wlo[2] + 1;
  return slab;
}

vtkDataSetAttributes* Attributes(vtkImageData* image, Association association)
{
  return association == Association::Points
    ? static_cast<vtkDataSetAttributes*>(image->GetPointData())
    : static_cast<vtkDataSetAttributes*>(image->GetCellData());
}

std::size_t LocalPointCount(vtkImageData* image, Association association)
{
  return association == Association::Points
    ? static_cast<std::size_t>(image->GetNumberOfPoints())
    : static_cast<std::size_t>(image->GetNumberOfCells());
}

namespace
{
// Array conversion without a virtual call per value: vtkArrayDispatch resolves the concrete
// array type once, and the value range reads its memory directly.
struct ToFloatWorker
{
  template <typename ArrayT>
  void operator()(ArrayT* array, float* out) const
  {
    const auto values = vtk::DataArrayValueRange<1>(array);
    float* o = out;
    for (const auto v : values)
    {
      const double d = static_cast<double>(v); // beyond the float range: +-inf, not undefined
      *o++ = d > FLT_MAX ? INFINITY : (d < -FLT_MAX ? -INFINITY : static_cast<float>(d));
    }
  }
};

// A 12-component radiance array (tuple-major, world units) into the solver's direction-major
// field, divided by `scale`; the first non-finite or negative value is reported.
struct ReadRadianceWorker
{
  template <typename ArrayT>
  void operator()(ArrayT* array, double scale, rte::RadianceField* field, vtkIdType* badValue) const
  {
    const auto values = vtk::DataArrayValueRange<RTE_NUM_DIRS>(array);
    const std::size_t n = field->points;
    float* data = field->data.data();
    const double inverse = 1.0 / scale;
    vtkIdType index = 0;
    for (const auto raw : values)
    {
      const double v = static_cast<double>(raw) * inverse;
      if (!std::isfinite(v) || v < 0.0 || v > FLT_MAX)
      {
        *badValue = index;
        return;
      }
      const std::size_t p = static_cast<std::size_t>(index / RTE_NUM_DIRS);
      const int d = static_cast<int>(index % RTE_NUM_DIRS);
      data[d * n + p] = static_cast<float>(v);
      ++index;
    }
  }
};
// Any shape: every value, divided.
struct CopyWorker
{
  template <typename ArrayT>
  void operator()(ArrayT* array, float* out, double divide) const
  {
    const auto values = vtk::DataArrayValueRange(array);
    const double inverse = 1.0 / divide;
    float* o = out;
    for (const auto v : values)
    {
      const double d = static_cast<double>(v) * inverse;
      *o++ = d > FLT_MAX ? INFINITY : (d < -FLT_MAX ? -INFINITY : static_cast<float>(d));
    }
  }
};
} // namespace

void CopyValues(vtkDataArray* array, float* out, double divide)
{
  CopyWorker worker;
  if (!vtkArrayDispatch::Dispatch::Execute(array, worker, out, divide))
    worker(array, out, divide);
}

std::vector<float> OptionalScalars(vtkDataSetAttributes* attr, const char* name, std::size_t n,
                                   double divide)
{
  std::vector<float> out;
  vtkDataArray* d = attr ? attr->GetArray(name) : nullptr;
  if (d && d->GetNumberOfComponents() == 1 && static_cast<std::size_t>(d->GetNumberOfTuples()) == n)
  {
    out.resize(n);
    CopyValues(d, out.data(), divide);
  }
  return out;
}

bool ToFloat(vtkDataArray* array, const char* what, std::size_t expected, std::vector<float>& out,
             std::string& message)
{
  if (!array)
  {
    message = std::string(what) + ": the array is missing";
    return false;
  }
  const char* name = array->GetName() ? array->GetName() : "(unnamed)";
  if (array->GetNumberOfComponents() != 1)
  {
    message = std::string(what) + " array '" + name + "' has " +
      std::to_string(array->GetNumberOfComponents()) + " components: it must have 1";
    return false;
  }
  if (static_cast<std::size_t>(array->GetNumberOfTuples()) != expected)
  {
    message = std::string(what) + " array '" + name + "' has " +
      std::to_string(array->GetNumberOfTuples()) + " values for " + std::to_string(expected) +
      " lattice points";
    return false;
  }
  out.resize(expected);
  // keep out-of-range values visible to the validation (no silent clamping): huge values
  // become +-inf, which the core rejects with the point and value named
  ToFloatWorker worker;
  if (!vtkArrayDispatch::Dispatch::Execute(array, worker, out.data()))
    worker(array, out.data()); // an array type outside the dispatch list: through vtkDataArray
  return true;
}

namespace
{
// The type of an output array depends on the unit scale alone (never on the values, so it does
// not change between runs of a scene): float unless the scale from solver to world units is so
// large or small that an O(1) solver value leaves the float range's comfortable part.
bool NeedsDouble(double scale)
{
  const double a = std::fabs(scale);
  return a > 1.0e20 || (a != 0.0 && a < 1.0e-20);
}

template <typename ValueT>
vtkSmartPointer<vtkDataArray> NewArray(std::size_t tuples, int components, ValueT** values)
{
  vtkSmartPointer<vtkAOSDataArrayTemplate<ValueT>> a =
    vtkSmartPointer<vtkAOSDataArrayTemplate<ValueT>>::New();
  a->SetNumberOfComponents(components);
  a->SetNumberOfTuples(static_cast<vtkIdType>(tuples));
  *values = a->GetPointer(0);
  return a;
}

template <typename ValueT>
void Scaled(const float* values, std::size_t n, double scale, ValueT* out)
{
  if (scale == 1.0)
  {
    for (std::size_t i = 0; i < n; ++i)
      out[i] = static_cast<ValueT>(values[i]);
    return;
  }
  for (std::size_t i = 0; i < n; ++i)
    out[i] = static_cast<ValueT>(static_cast<double>(values[i]) * scale);
}

// direction-major [d * points + firstPoint + p] to tuple-major [p * 12 + d], scaled
template <typename ValueT>
void Interleaved(const rte::RadianceField& field, std::size_t firstPoint, std::size_t tuples,
                 double scale, ValueT* out)
{
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    const float* from = field.data.data() + d * field.points + firstPoint;
    for (std::size_t p = 0; p < tuples; ++p)
      out[p * RTE_NUM_DIRS + d] = static_cast<ValueT>(static_cast<double>(from[p]) * scale);
  }
}
} // namespace

void AddArray(vtkDataSetAttributes* attributes, const char* name, const float* values,
              std::size_t tuples, int components, double scale)
{
  const std::size_t n = tuples * components;
  vtkSmartPointer<vtkDataArray> array;
  if (NeedsDouble(scale))
  {
    double* out = nullptr;
    array = NewArray<double>(tuples, components, &out);
    Scaled(values, n, scale, out);
  }
  else
  {
    float* out = nullptr;
    array = NewArray<float>(tuples, components, &out);
    Scaled(values, n, scale, out);
  }
  array->SetName(name);
  attributes->RemoveArray(name);
  attributes->AddArray(array);
}

void AddRadianceArray(vtkDataSetAttributes* attributes, const char* name,
                      const rte::RadianceField& field, std::size_t firstPoint, std::size_t tuples,
                      double scale)
{
  vtkSmartPointer<vtkDataArray> a;
  if (NeedsDouble(scale))
  {
    double* out = nullptr;
    a = NewArray<double>(tuples, RTE_NUM_DIRS, &out);
    Interleaved(field, firstPoint, tuples, scale, out);
  }
  else
  {
    float* out = nullptr;
    a = NewArray<float>(tuples, RTE_NUM_DIRS, &out);
    Interleaved(field, firstPoint, tuples, scale, out);
  }
  a->SetName(name);
  attributes->RemoveArray(name);
  attributes->AddArray(a);
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    int ox, oy, oz;
    rteDirectionOffset(d, &ox, &oy, &oz);
    std::ostringstream s;
    s << "(" << ox << "," << oy << "," << oz << ")";
    a->SetComponentName(d, s.str().c_str());
  }
}

bool ReadRadianceArray(vtkDataSetAttributes* attributes, const char* name, double scale,
                       rte::RadianceField& field, std::string& message)
{
  vtkDataArray* a = attributes->GetArray(name);
  if (!a)
  {
    message = std::string("the input has no '") + name +
      "' array: connect the output of InitialApproximation (or FCCIteration)";
    return false;
  }
  if (a->GetNumberOfComponents() != RTE_NUM_DIRS)
  {
    message = std::string("array '") + name + "' has " +
      std::to_string(a->GetNumberOfComponents()) + " components: it must have 12";
    return false;
  }
  const std::size_t n = static_cast<std::size_t>(a->GetNumberOfTuples());
  field.Resize(n);
  vtkIdType bad = -1;
  ReadRadianceWorker worker;
  if (!vtkArrayDispatch::Dispatch::Execute(a, worker, scale, &field, &bad))
    worker(a, scale, &field, &bad);
  if (bad >= 0)
  {
    const vtkIdType p = bad / RTE_NUM_DIRS;
    const int d = static_cast<int>(bad % RTE_NUM_DIRS);
    std::ostringstream v;
    v << a->GetComponent(p, d);
    message = std::string("array '") + name + "' has the value " + v.str() + " at tuple " +
      std::to_string(p) + ", component " + std::to_string(d) + ": radiance must be finite and >= 0";
    return false;
  }
  return true;
}

void WriteLights(vtkFieldData* fd, const std::vector<rte::PointLight>& lights)
{
  vtkNew<vtkDoubleArray> pos;
  pos->SetName(kLightPositions);
  pos->SetNumberOfComponents(3);
  vtkNew<vtkDoubleArray> pow;
  pow->SetName(kLightPowers);
  for (const rte::PointLight& l : lights)
  {
    pos->InsertNextTuple(l.position.data());
    pow->InsertNextValue(l.power);
  }
  fd->RemoveArray(kLightPositions);
  fd->RemoveArray(kLightPowers);
  fd->AddArray(pos);
  fd->AddArray(pow);
}

bool ReadLights(vtkFieldData* fd, std::vector<rte::PointLight>& lights, std::string& message)
{
  vtkDataArray* pos = fd ? fd->GetArray(kLightPositions) : nullptr;
  vtkDataArray* pow = fd ? fd->GetArray(kLightPowers) : nullptr;
  if (!pos || !pow || pos->GetNumberOfComponents() != 3 ||
    pos->GetNumberOfTuples() != pow->GetNumberOfTuples())
  {
    message = "the input's field data has no valid 'LightPositions' and 'LightPowers': connect "
              "the output of InitialApproximation";
    return false;
  }
  lights.clear();
  for (vtkIdType i = 0; i < pos->GetNumberOfTuples(); ++i)
  {
    rte::PointLight l;
    for (int c = 0; c < 3; ++c)
    {
      l.position[c] = pos->GetComponent(i, c);
    }
    l.power = pow->GetComponent(i, 0);
    lights.push_back(l);
  }
  return true;
}

bool FindSolutionAssociation(vtkImageData* image, Association& association, std::string& message)
{
  if (image->GetPointData()->GetArray(kMediumExtinction))
  {
    association = Association::Points;
    return true;
  }
  if (image->GetCellData()->GetArray(kMediumExtinction))
  {
    association = Association::Cells;
    return true;
  }
  message = "the input has no 'MediumExtinction' array: connect the output of "
            "InitialApproximation";
  return false;
}

bool SceneFromSolution(vtkImageData* image, const int wholeExtent[6], Association association,
                       rte::Scene& scene, std::string& message, bool transportMedium)
{
  if (!LatticeGeometry(image, wholeExtent, association, scene.grid, message))
  {
    return false;
  }
  vtkDataSetAttributes* attr = Attributes(image, association);
  const std::size_t n = LocalPointCount(image, association);
  if (transportMedium && attr->GetArray(kTransportExtinction))
  {
    // InitialApproximation's transport-corrected medium (g 0)
    if (!ToFloat(attr->GetArray(kTransportExtinction), kTransportExtinction, n,
          scene.medium.extinction, message) ||
      !ToFloat(attr->GetArray(kTransportAlbedo), kTransportAlbedo, n, scene.medium.albedo, message))
    {
      return false;
    }
    scene.medium.anisotropy.assign(n, 0.0f);
    scene.medium.firstLayer = LocalSlab(image, wholeExtent, association).zBegin;
    return ReadLights(image->GetFieldData(), scene.lights, message);
  }
  if (!ToFloat(attr->GetArray(kMediumExtinction), kMediumExtinction, n,
        scene.medium.extinction, message) ||
    !ToFloat(attr->GetArray(kMediumAlbedo), kMediumAlbedo, n, scene.medium.albedo, message) ||
    !ToFloat(attr->GetArray(kMediumAnisotropy), kMediumAnisotropy, n, scene.medium.anisotropy,
      message))
  {
    return false;
  }
  scene.medium.firstLayer = LocalSlab(image, wholeExtent, association).zBegin;
  return ReadLights(image->GetFieldData(), scene.lights, message);
}

vtkDataArray* FindArrayByName(vtkImageData* image, const std::vector<std::string>& names,
                              int& association)
{
  for (const std::string& name : names)
  {
    if (vtkDataArray* a = image->GetPointData()->GetArray(name.c_str()))
    {
      association = vtkDataObject::FIELD_ASSOCIATION_POINTS;
      return a;
    }
  }
  for (const std::string& name : names)
  {
    if (vtkDataArray* a = image->GetCellData()->GetArray(name.c_str()))
    {
      association = vtkDataObject::FIELD_ASSOCIATION_CELLS;
      return a;
    }
  }
  return nullptr;
}

std::string DescribeArrays(vtkImageData* image)
{
  std::string s;
  const char* what[2] = { "point arrays: ", "cell arrays: " };
  vtkDataSetAttributes* attr[2] = { image->GetPointData(), image->GetCellData() };
  for (int a = 0; a < 2; ++a)
  {
    s += what[a];
    if (attr[a]->GetNumberOfArrays() == 0)
    {
      s += "(none)";
    }
    for (int i = 0; i < attr[a]->GetNumberOfArrays(); ++i)
    {
      const char* name = attr[a]->GetArrayName(i);
      s += std::string(i ? ", " : "") + (name ? name : "(unnamed)");
    }
    s += a == 0 ? "; " : "";
  }
  return s;
}

std::string Num(double value)
{
  std::ostringstream s;
  s.precision(9);
  s << value;
  return s.str();
}

void SetFieldValue(vtkFieldData* fd, const char* name, double value)
{
  vtkNew<vtkDoubleArray> a;
  a->SetName(name);
  a->InsertNextValue(value);
  fd->RemoveArray(name);
  fd->AddArray(a);
}

void SetFieldString(vtkFieldData* fd, const char* name, const std::string& value)
{
  vtkNew<vtkStringArray> a;
  a->SetName(name);
  a->InsertNextValue(value);
  fd->RemoveArray(name);
  fd->AddArray(a);
}

std::unique_ptr<rte::Backend> MakeBackend(int requested, std::string& note)
{
  rte::BackendKind kind = rte::BackendKind::Auto;
  if (requested >= 0 && requested <= 3)
  {
    kind = static_cast<rte::BackendKind>(requested);
  }
  return rte::CreateBackend(kind, &note);
}

rte::ProgressFunction MakeProgress(vtkAlgorithm* algorithm, double begin, double end,
                                   const char* text)
{
  // Progress events are not free in ParaView (they travel to the client): report at most every
  // 1% and every 0.1 s; abort is checked at every call.
  auto last = std::make_shared<std::pair<double, std::chrono::steady_clock::time_point>>(
    -1.0, std::chrono::steady_clock::now());
  algorithm->SetProgressText(text);
  return [algorithm, begin, end, last](double f) {
    const auto now = std::chrono::steady_clock::now();
    if (f >= 1.0 || f - last->first >= 0.01 ||
      std::chrono::duration<double>(now - last->second).count() >= 0.1)
    {
      algorithm->UpdateProgress(begin + (end - begin) * f);
      *last = std::make_pair(f, now);
    }
    InterruptScope::Progress(); // the application's listener (vtkRTEStageListener.h)
    // a SIGINT or RequestStop (InterruptScope) stops the stage without touching the
    // algorithm's flag; else
    // VTK's protocol: this algorithm's AbortExecute flag or an upstream one's (the executive
    // then marks the output ABORTED and runs the filter again once whoever set it clears it)
    return !InterruptScope::Requested() && !algorithm->CheckAbort();
  };
}

namespace
{
volatile std::sig_atomic_t gInterrupted = 0;
bool gStopRequested = false; // RequestStop (vtkRTEStageListener.h), for the open scope only
int gScopes = 0; // open scopes (filters run on one thread; nested updates share the handler)
void (*gPrevious)(int) = SIG_DFL;
StageListener* gListener = nullptr;
int gQuiet = 0; // open QuietStageScopes
bool gToldStarted = false; // the listener was told of the open outermost scope

extern "C" void OnInterrupt(int)
{
  gInterrupted = 1;
}
} // namespace

InterruptScope::InterruptScope()
{
  if (gScopes++ == 0)
  {
    gInterrupted = 0;
    gStopRequested = false;
    void (*previous)(int) = std::signal(SIGINT, OnInterrupt);
    this->Installed = previous != SIG_ERR;
    gPrevious = this->Installed ? previous : SIG_DFL;
    gToldStarted = gListener && gQuiet == 0;
    if (gToldStarted)
    {
      gListener->StageStarted();
    }
  }
}

InterruptScope::~InterruptScope()
{
  if (gScopes == 1)
  {
    gStopRequested = false;
    if (gToldStarted && gListener)
    {
      gListener->StageEnded();
    }
    gToldStarted = false;
  }
  if (--gScopes == 0 && this->Installed)
  {
    std::signal(SIGINT, gPrevious);
    if (gInterrupted)
    {
      gInterrupted = 0;
      if (gPrevious != SIG_IGN)
      {
        std::raise(SIGINT);
      }
    }
  }
}

bool InterruptScope::Requested()
{
  return gInterrupted != 0 || gStopRequested;
}

void InterruptScope::Progress()
{
  if (gScopes > 0 && gToldStarted && gListener)
  {
    gListener->StageProgress();
  }
}

QuietStageScope::QuietStageScope()
{
  ++gQuiet;
}

QuietStageScope::~QuietStageScope()
{
  --gQuiet;
}

void SetStageListener(StageListener* listener)
{
  gListener = listener;
}

void RequestStop()
{
  if (gScopes > 0)
  {
    gStopRequested = true;
  }
}


namespace
{
struct ReportedError
{
  vtkMTimeType pipelineTime = 0;
  std::string text;
};
// keyed by the filter: a filter made later at the same address has a later modification time
std::mutex reportedMutex;
std::map<const vtkAlgorithm*, ReportedError> reported;

// the latest modification of the filter or of anything upstream of it (the data objects' own
// times change on every request, as the pipeline writes its information into them)
vtkMTimeType PipelineTime(vtkAlgorithm* algorithm, int depth = 0)
{
  vtkMTimeType t = algorithm->GetMTime();
  if (depth > 256)
    return t;
  for (int port = 0; port < algorithm->GetNumberOfInputPorts(); ++port)
    for (int c = 0; c < algorithm->GetNumberOfInputConnections(port); ++c)
      if (vtkAlgorithm* up = algorithm->GetInputAlgorithm(port, c))
        t = std::max(t, PipelineTime(up, depth + 1));
  return t;
}
} // namespace

bool FirstReport(vtkAlgorithm* algorithm, const std::string& text)
{
  ReportedError now;
  now.text = text;
  now.pipelineTime = PipelineTime(algorithm);
  std::lock_guard<std::mutex> lock(reportedMutex);
  auto it = reported.find(algorithm);
  const bool repeat = it != reported.end() && it->second.text == now.text &&
    it->second.pipelineTime == now.pipelineTime;
  reported[algorithm] = now;
  return !repeat;
}

void ClearReport(vtkAlgorithm* algorithm)
{
  std::lock_guard<std::mutex> lock(reportedMutex);
  reported.erase(algorithm);
}

} // namespace rtevtk
