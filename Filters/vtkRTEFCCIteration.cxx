#include "vtkRTEFCCIteration.h"

#include "vtkRTEAdapter.h"
#include "vtkRTEParallel.h"

#include "vtkDataSetAttributes.h"
#include "vtkDoubleArray.h"
#include "vtkFieldData.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkStringArray.h"
#include "vtkTable.h"

#include "rte/Effects.h"
#include "rte/Stages.h"

#include <array>
#include <cmath>
#include <vector>

vtkStandardNewMacro(vtkRTEFCCIteration);

namespace
{
// Iterations beyond this are refused as a likely typo (a 512^3 grid needs a few thousand).
constexpr int kMaxIterations = 10000000;
}

// The previous run's result, kept so that raising NumberOfIterations continues it and a changed
// input starts from it (StartFrom).
struct vtkRTEFCCIteration::Cache
{
  bool valid = false;
  vtkMTimeType inputTime = 0;
  int storedExtent[6] = { 0, -1, 0, -1, 0, -1 };
  std::array<int, 3> dims{ { 0, 0, 0 } };
  std::array<double, 3> spacing{ { 0, 0, 0 } }, origin{ { 0, 0, 0 } };
  std::size_t lights = 0;
  int ranks = 1;
  std::vector<float> radiance; // world units, direction-major
  int iterations = 0;
  rte::StopReason reason = rte::StopReason::IterationLimit;
  double tolerance = 0.0;
  int period = 1, quadrature = 0, acceleration = 2;
  std::vector<rte::ConvergenceRecord> history; // world units
  double seconds = 0.0;
};

vtkRTEFCCIteration::vtkRTEFCCIteration()
  : Previous(new Cache)
{
  this->SetNumberOfOutputPorts(2);
}

vtkRTEFCCIteration::~vtkRTEFCCIteration()
{
  delete this->Previous;
}

int vtkRTEFCCIteration::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

int vtkRTEFCCIteration::FillOutputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkDataObject::DATA_TYPE_NAME(), port == 0 ? "vtkImageData" : "vtkTable");
  return 1;
}

int vtkRTEFCCIteration::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  // the image's extent passes through; the table needs none
  rtevtk::PassLatticeAssociation(
    inputVector[0]->GetInformationObject(0), outputVector->GetInformationObject(0));
  return 1;
}

int vtkRTEFCCIteration::RequestUpdateExtent(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  rtevtk::RequestLatticeSlab(request, 
    inInfo, outputVector->GetInformationObject(0), rtevtk::InputLatticeAssociation(inInfo));
  return 1;
}

int vtkRTEFCCIteration::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  const rtevtk::InterruptScope interrupt; // Ctrl-C stops this stage (vtkRTEAdapter.h)
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* output = vtkImageData::GetData(outputVector, 0);
  vtkTable* table = vtkTable::GetData(outputVector, 1);
  if (!input || !output || !table)
  {
    vtkErrorMacro("FCCIteration needs image data (vtkImageData) as input.");
    return 0;
  }
  output->ShallowCopy(input);
  std::string message;
  bool ok = true;
  // the iteration limit and tolerance: this filter's, or the input's Accuracy preset's
  int maxIterations = this->NumberOfIterations;
  double tolerance = this->Tolerance;
  std::string limitsFrom = "properties";
  {
    vtkFieldData* fdIn = input->GetFieldData();
    vtkAbstractArray* presetName = fdIn ? fdIn->GetAbstractArray("AccuracyPreset") : nullptr;
    vtkStringArray* names = vtkStringArray::SafeDownCast(presetName);
    vtkDataArray* presetTol = fdIn ? fdIn->GetArray("AccuracyTolerance") : nullptr;
    vtkDataArray* presetIts = fdIn ? fdIn->GetArray("AccuracyMaxIterations") : nullptr;
    if (this->UseAccuracyPreset && names && names->GetNumberOfValues() > 0 &&
      names->GetValue(0) != "Custom" && presetTol && presetIts)
    {
      maxIterations = static_cast<int>(presetIts->GetTuple1(0));
      tolerance = presetTol->GetTuple1(0);
      limitsFrom = "Accuracy preset " + names->GetValue(0);
    }
  }
  if (maxIterations < 0 || maxIterations > kMaxIterations)
  {
    ok = false;
    message = "NumberOfIterations is " + std::to_string(maxIterations) +
      ": it must be in [0, " + std::to_string(kMaxIterations) + "]";
  }
  else if (!(tolerance >= 0.0) || !std::isfinite(tolerance))
  {
    ok = false;
    message = "Tolerance is " + rtevtk::Num(tolerance) + ": it must be finite and >= 0";
  }
  else if (this->HaloExchangePeriod < 1)
  {
    ok = false;
    message = "HaloExchangePeriod is " + std::to_string(this->HaloExchangePeriod) +
      ": it must be >= 1";
  }
  else if (this->StartFrom < 0 || this->StartFrom > 1)
  {
    ok = false;
    message = "StartFrom is " + std::to_string(this->StartFrom) +
      ": it must be 0 (Auto) or 1 (InitialApproximation)";
  }
  else if (this->InScatterQuadrature < 0 || this->InScatterQuadrature > 1)
  {
    ok = false;
    message = "InScatterQuadrature is " + std::to_string(this->InScatterQuadrature) +
      ": it must be 0 (Midpoint) or 1 (Upstream)";
  }
  else if (this->Acceleration < 0 || this->Acceleration > 2)
  {
    ok = false;
    message = "Acceleration is " + std::to_string(this->Acceleration) +
      ": it must be 0 (Off), 1 (Diffusion synthetic) or 2 (Auto)";
  }

  // this rank's slab of the solution, as a problem, and the backend
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  rtevtk::SlabContext slab;
  rtevtk::Association assoc = rtevtk::Association::Points;
  rte::Scene scene;
  rte::Problem problem;
  std::unique_ptr<rte::Backend> backend;
  std::string note;
  ok = ok && rtevtk::PrepareSolution(inInfo, outInfo, output, this->Backend, slab, assoc, scene,
               problem, backend, note, message);
  const double scale = ok ? problem.FluenceScale() : 1.0;
  const std::size_t n = ok ? problem.StoredPoints() : 0;
  vtkDataSetAttributes* attr = rtevtk::Attributes(output, assoc);
  rte::RadianceField source, radiance;
  std::vector<float> direct;
  if (ok && n > 0)
  {
    ok = rtevtk::ReadRadianceArray(attr, rtevtk::kSource, scale, source, message) &&
      rtevtk::ReadRadianceArray(attr, rtevtk::kMediaRadiance, scale, radiance, message) &&
      rtevtk::ToFloat(attr->GetArray(rtevtk::kDirectFluence), rtevtk::kDirectFluence, n, direct,
        message);
    if (ok && (source.points != n || radiance.points != n))
    {
      ok = false;
      message = "Source and MediaRadiance must have one tuple per lattice point (" +
        std::to_string(n) + ")";
    }
  }
  else if (ok)
  {
    source.Resize(0);
    radiance.Resize(0);
  }
  if (!rtevtk::AgreeAll(slab.parallel, ok))
  {
    // a bad input or property: the same unchanged request fails the same way, reported once
    const std::string text = rtevtk::FailureMessage(slab.parallel, ok, message);
    if (rtevtk::FirstReport(this, text))
      vtkErrorMacro(<< text);
    output->Initialize();
    return 0;
  }
  if (this->Backend != 0 && backend->Kind() != static_cast<rte::BackendKind>(this->Backend))
  {
    vtkWarningMacro(<< note);
  }

  // the iteration, exchanging halos with the neighbouring slabs every HaloExchangePeriod
  rte::IterationOptions options;
  options.maxIterations = maxIterations;
  options.tolerance = tolerance;
  options.haloExchangePeriod = this->HaloExchangePeriod;
  options.timeLimit = this->TimeLimit;
  options.quadrature = this->InScatterQuadrature == 1 ? rte::InScatterQuadrature::Upstream
                                                      : rte::InScatterQuadrature::Midpoint;
  options.acceleration = static_cast<rte::IterationAcceleration>(this->Acceleration);
  rtevtk::ControllerCommunicator comm(slab.parallel, slab.layout);

  // effects (decided by InitialApproximation): no media term, or the iteration cropped
  vtkFieldData* inFd = input->GetFieldData();
  vtkDataArray* iterateFlag = inFd ? inFd->GetArray("EffectsIterate") : nullptr;
  const bool iterate = !iterateFlag || iterateFlag->GetTuple1(0) != 0.0;
  vtkDataArray* cropArray = inFd ? inFd->GetArray("EffectsCropBox") : nullptr;
  int cropBox[6] = { 0, -1, 0, -1, 0, -1 };
  const bool crop = iterate && !slab.parallel.distributed && cropArray &&
    cropArray->GetNumberOfTuples() * cropArray->GetNumberOfComponents() == 6;
  if (crop)
  {
    for (int c = 0; c < 6; ++c)
      cropBox[c] = static_cast<int>(cropArray->GetComponent(c, 0));
  }

  // where to start (StartFrom): 0 start from the input, 1 continue the previous run, 2 start
  // from the previous solution, 3 the previous run already answers this request
  Cache& P = *this->Previous;
  const vtkMTimeType inputTime = input->GetMTime();
  int start = 0;
  if (iterate && this->StartFrom == 0 && P.valid && P.ranks == slab.parallel.size &&
    std::equal(P.storedExtent, P.storedExtent + 6, slab.storedExtent) &&
    P.dims == scene.grid.dims && P.spacing == scene.grid.spacing &&
    P.origin == scene.grid.origin && P.lights == scene.lights.size() &&
    P.radiance.size() == radiance.data.size())
  {
    const bool sameOptions = P.tolerance == tolerance &&
      P.period == this->HaloExchangePeriod && P.quadrature == this->InScatterQuadrature &&
      P.acceleration == this->Acceleration;
    if (inputTime == P.inputTime && sameOptions && maxIterations >= P.iterations)
    {
      // a run stopped by its iteration or time limit goes on; a converged one is the answer
      start = (P.reason == rte::StopReason::IterationLimit || P.reason == rte::StopReason::TimeLimit) ? 1 : 3;
      if (start == 1 && maxIterations == P.iterations)
        start = 3;
    }
    else if (inputTime != P.inputTime)
    {
      start = 2;
    }
  }
  if (slab.parallel.distributed)
  {
    // every rank must make the same choice, or all start from the input
    double votes[4] = { 0, 0, 0, 0 };
    votes[start] = 1.0;
    comm.AllReduceSum(votes, 4);
    if (votes[start] != slab.parallel.size)
      start = 0;
  }
  const char* startNames[4] = { "InitialApproximation", "ContinuedPreviousRun",
    "PreviousSolution", "PreviousResult" };
  if (start != 0)
  {
    for (std::size_t i = 0; i < radiance.data.size(); ++i)
      radiance.data[i] = static_cast<float>(P.radiance[i] / scale);
  }
  if (start == 1)
  {
    options.maxIterations = maxIterations - P.iterations;
  }

  rte::IterationReport report;
  rte::Status st;
  if (!iterate || start == 3)
  {
    report.iterations = 0;
    report.reason = rte::StopReason::Converged;
  }
  else if (crop)
  {
    st = rte::RunFCCIterationCropped(*backend, scene, source, radiance, options, cropBox, report,
      rtevtk::MakeProgress(this, 0.0, 0.95, "FCC iteration (cropped to the medium)"));
  }
  else
  {
    st = rte::RunFCCIteration(*backend, problem, source, radiance, options, report,
      slab.parallel.distributed ? &comm : nullptr,
      rtevtk::MakeProgress(this, 0.0, 0.95, "FCC iteration"));
  }
  ok = st.Ok();
  if (!rtevtk::AgreeAll(slab.parallel, ok))
  {
    vtkErrorMacro(<< rtevtk::FailureMessage(slab.parallel, ok, st.message, st.code == rte::ErrorCode::CommunicationError));
    output->Initialize();
    P.valid = false;
    return 0;
  }
  // the report as the user sees it: a continued run counts from its start
  const int iterationsThisRun = report.iterations;
  std::vector<rte::ConvergenceRecord> history;
  for (rte::ConvergenceRecord r : report.history)
  {
    r.change *= scale;
    r.mediaFluenceSum *= scale;
    history.push_back(r);
  }
  if (start == 1 || start == 3)
  {
    std::vector<rte::ConvergenceRecord> all = P.history;
    for (rte::ConvergenceRecord r : history)
    {
      r.iteration += P.iterations;
      r.seconds += P.seconds;
      all.push_back(r);
    }
    history.swap(all);
    report.iterations += P.iterations;
    report.seconds += P.seconds;
    if (start == 3)
    {
      report.reason = P.reason;
      report.residual = P.history.empty() ? 0.0 : P.history.back().residual;
    }
  }
  // remember this run
  P.valid = iterate;
  P.inputTime = inputTime;
  std::copy(slab.storedExtent, slab.storedExtent + 6, P.storedExtent);
  P.dims = scene.grid.dims;
  P.spacing = scene.grid.spacing;
  P.origin = scene.grid.origin;
  P.lights = scene.lights.size();
  P.ranks = slab.parallel.size;
  P.radiance.resize(radiance.data.size());
  for (std::size_t i = 0; i < radiance.data.size(); ++i)
    P.radiance[i] = static_cast<float>(radiance.data[i] * scale);
  P.iterations = report.iterations;
  P.reason = report.reason;
  P.tolerance = tolerance;
  P.period = this->HaloExchangePeriod;
  P.quadrature = this->InScatterQuadrature;
  P.acceleration = this->Acceleration;
  P.history = history;
  P.seconds = report.seconds;

  // outputs on the stored layers; the fluence of the ghost layers comes from their owners
  rtevtk::AddRadianceArray(attr, rtevtk::kMediaRadiance, radiance, 0, n, scale);
  // with no iteration the media term is InitialApproximation's guess: the diffusion solve's own
  // fluence where it has one (rte::OutputMediaFluence)
  std::vector<float> diffusion;
  if (vtkDataArray* d = attr->GetArray(rtevtk::kDiffusionFluence))
  {
    if (static_cast<std::size_t>(d->GetNumberOfTuples()) == n && d->GetNumberOfComponents() == 1)
    {
      diffusion.resize(n);
      rtevtk::CopyValues(d, diffusion.data(), scale);
    }
  }
  std::vector<float> media = rte::OutputMediaFluence(problem, radiance, report.iterations, &diffusion);
  if (slab.parallel.distributed && n > 0)
  {
    const RteLattice& lat = problem.lattice;
    const std::size_t layer = problem.LayerPoints();
    const bool hasLower = lat.kBegin > 0, hasUpper = lat.kEnd < lat.nz;
    std::vector<float> toLower, toUpper, fromLower, fromUpper;
    if (hasLower)
      toLower.assign(media.begin() + lat.kBegin * layer, media.begin() + (lat.kBegin + 1) * layer);
    if (hasUpper)
      toUpper.assign(media.begin() + (lat.kEnd - 1) * layer, media.begin() + lat.kEnd * layer);
    comm.ExchangeLayers(toLower, toUpper, fromLower, fromUpper, hasLower, hasUpper);
    if (hasLower)
      std::copy(fromLower.begin(), fromLower.end(), media.begin() + (lat.kBegin - 1) * layer);
    if (hasUpper)
      std::copy(fromUpper.begin(), fromUpper.end(), media.begin() + lat.kEnd * layer);
  }
  else if (slab.parallel.distributed)
  {
    std::vector<float> none, fromLower, fromUpper;
    comm.ExchangeLayers(none, none, fromLower, fromUpper, false, false);
  }
  std::vector<float> total(n);
  for (std::size_t p = 0; p < n; ++p)
  {
    total[p] = static_cast<float>(media[p] + direct[p] / scale);
  }
  rtevtk::AddArray(attr, rtevtk::kMediaFluence, media.data(), n, 1, scale);
  rtevtk::AddArray(attr, rtevtk::kTotalFluence, total.data(), n, 1, scale);
  attr->SetActiveScalars(rtevtk::kTotalFluence);
  if (!this->OutputRadiance)
  {
    // fluence only: the 12-direction arrays (48 bytes per point each) leave the output; the
    // filter's own cache keeps the solution for the next run (StartFrom)
    attr->RemoveArray(rtevtk::kMediaRadiance);
    attr->RemoveArray(rtevtk::kSource);
  }
  if (slab.parallel.distributed)
  {
    rtevtk::MarkSlabGhosts(output, slab.wholeExtent, assoc, slab.owned.zBegin, slab.owned.zEnd);
  }

  vtkFieldData* fd = output->GetFieldData();
  rtevtk::SetFieldValue(fd, "IterationsRun", report.iterations);
  rtevtk::SetFieldValue(fd, "FinalResidual", report.residual);
  rtevtk::SetFieldString(fd, "StopReason",
    iterate ? rte::StopReasonName(report.reason) : "NotNeeded");
  rtevtk::SetFieldString(fd, "StartedFrom", iterate ? startNames[start] : "NotIterated");
  rtevtk::SetFieldValue(fd, "IterationsThisRun", iterationsThisRun);
  rtevtk::SetFieldValue(fd, "IterationLimit", maxIterations);
  rtevtk::SetFieldValue(fd, "ToleranceUsed", tolerance);
  rtevtk::SetFieldString(fd, "IterationLimitsFrom", limitsFrom);
  rtevtk::SetFieldString(fd, "FCCIterationBackend", backend->Description());
  rtevtk::SetFieldValue(fd, "FCCIterationSeconds", report.seconds);
  rtevtk::SetFieldValue(fd, "CommunicationSeconds", report.communicationSeconds);
  rtevtk::SetFieldValue(fd, "SecondsPerIteration",
    report.iterations > 0 ? report.seconds / report.iterations : 0.0);
  rtevtk::SetFieldValue(fd, "NumberOfRanks", slab.parallel.size);
  rtevtk::SetFieldValue(fd, "HaloExchangePeriod", this->HaloExchangePeriod);
  rtevtk::SetFieldString(fd, "Acceleration", rte::IterationAccelerationName(report.acceleration));
  rtevtk::SetFieldString(fd, "AccelerationNote", report.accelerationNote);
  rtevtk::SetFieldValue(fd, "AccelerationSolves", report.accelerationSolves);
  rtevtk::SetFieldValue(fd, "AccelerationTurnedOffAt", report.accelerationTurnedOffAt);
  rtevtk::SetFieldValue(fd, "AccelerationSeconds", report.accelerationSeconds);
  rtevtk::SetFieldValue(fd, "RadianceOmitted", this->OutputRadiance ? 0 : 1);

  // the energy bookkeeping, summed over the ranks
  const int numLights = static_cast<int>(problem.lights.size());
  std::vector<float> depth(n * numLights, 0.0f);
  vtkDataArray* tau = attr->GetArray(rtevtk::kOpticalDepth);
  if (n > 0 && tau && tau->GetNumberOfComponents() == numLights &&
    static_cast<std::size_t>(tau->GetNumberOfTuples()) == n)
  {
    rtevtk::CopyValues(tau, depth.data());
  }
  rte::EnergyBalance eb;
  if (n > 0 && crop)
  {
    // the bookkeeping of the cropped iteration on its own box (what leaves the box escapes:
    // there is no medium outside it)
    const rte::Scene box = rte::CropScene(scene, cropBox);
    rte::Problem boxProblem;
    if (rte::MakeProblem(box, rte::Slab(), boxProblem))
    {
      const rte::RadianceField q = rte::CropField(source, scene.grid.dims, cropBox);
      const rte::RadianceField l = rte::CropField(radiance, scene.grid.dims, cropBox);
      std::vector<float> boxDepth;
      const std::array<int, 3>& dims = scene.grid.dims;
      for (int k = cropBox[4]; k <= cropBox[5]; ++k)
        for (int j = cropBox[2]; j <= cropBox[3]; ++j)
          for (int i = cropBox[0]; i <= cropBox[1]; ++i)
            for (int c = 0; c < numLights; ++c)
              boxDepth.push_back(depth[((static_cast<std::size_t>(k) * dims[1] + j) * dims[0] + i) *
                  numLights + c]);
      eb = rte::ComputeEnergyBalance(boxProblem, boxDepth, q, l, options.quadrature);
      // the direct term's share is the whole grid's (no medium outside the box: the same)
    }
  }
  else if (n > 0)
  {
    eb = rte::ComputeEnergyBalance(problem, depth, source, radiance, options.quadrature);
  }
  // MediaAbsorbedPower: sigma_a * MediaFluence * V, the physical absorption (never negative);
  // MediaEscapedPower: the discrete outflow through the boundary
  double sums[4] = { eb.directAbsorbed, eb.directScattered,
    n > 0 ? rte::MediaAbsorbedPower(problem, media) : 0.0, eb.mediaEscaped };
  comm.AllReduceSum(sums, 4);
  double emitted = 0.0;
  for (const rte::PointLight& l : scene.lights)
  {
    emitted += l.power;
  }
  rtevtk::SetFieldValue(fd, "EmittedPower", emitted);
  rtevtk::SetFieldValue(fd, "DirectAbsorbedPower", sums[0]);
  rtevtk::SetFieldValue(fd, "DirectScatteredPower", sums[1]);
  rtevtk::SetFieldValue(fd, "MediaAbsorbedPower", sums[2]);
  rtevtk::SetFieldValue(fd, "MediaEscapedPower", sums[3]);

  // convergence table (the residual is global: the same on every rank)
  vtkNew<vtkIntArray> it;
  it->SetName("Iteration");
  vtkNew<vtkDoubleArray> res, change, secs, power, iterError;
  vtkNew<vtkIntArray> accelerated;
  accelerated->SetName("Accelerated");
  iterError->SetName("IterationErrorEstimate");
  res->SetName("Residual");
  change->SetName("Change");
  secs->SetName("ElapsedSeconds");
  power->SetName("MediaFluenceSum");
  for (const rte::ConvergenceRecord& r : history)
  {
    it->InsertNextValue(r.iteration);
    res->InsertNextValue(r.residual);
    change->InsertNextValue(r.change);
    secs->InsertNextValue(r.seconds);
    power->InsertNextValue(r.mediaFluenceSum);
    iterError->InsertNextValue(r.iterationError);
    accelerated->InsertNextValue(r.accelerated ? 1 : 0);
  }
  table->AddColumn(it);
  table->AddColumn(res);
  table->AddColumn(change);
  table->AddColumn(secs);
  table->AddColumn(power);
  table->AddColumn(iterError);
  table->AddColumn(accelerated);
  rtevtk::ClearReport(this);
  this->UpdateProgress(1.0);
  return 1;
}

void vtkRTEFCCIteration::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "NumberOfIterations: " << this->NumberOfIterations << "\n";
  os << indent << "Tolerance: " << this->Tolerance << "\n";
  os << indent << "TimeLimit: " << this->TimeLimit << "\n";
  os << indent << "HaloExchangePeriod: " << this->HaloExchangePeriod << "\n";
  os << indent << "InScatterQuadrature: " << this->InScatterQuadrature << "\n";
  os << indent << "Acceleration: " << this->Acceleration << "\n";
  os << indent << "Backend: " << this->Backend << "\n";
  os << indent << "StartFrom: " << this->StartFrom << "\n";
}
