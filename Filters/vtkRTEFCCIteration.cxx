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
#include <initializer_list>
#include <memory>
#include <string>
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
  int period = 1, quadrature = 0, acceleration = 2, stoppingTest = 1;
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

// One RequestData, as named steps over the state they share (the same order as the paper's
// stage: read the solution and its limits, pick the start, iterate, write the outputs).
struct vtkRTEFCCIteration::Run
{
  vtkRTEFCCIteration* F;
  vtkImageData* Input;
  vtkImageData* Output;
  vtkTable* Table;
  vtkInformationVector** InputVector;
  vtkInformationVector* OutputVector;

  std::string Message;
  // the iteration limits: the filter's properties, or the input's Accuracy preset's
  int MaxIterations = 0;
  double Tolerance = 0.0;
  std::string LimitsFrom = "properties";
  // this rank's slab of the solution as a problem, its arrays, the backend
  rtevtk::SlabContext Slab;
  rtevtk::Association Assoc = rtevtk::Association::Points;
  rte::Scene Scene;
  rte::Problem Problem;
  std::unique_ptr<rte::Backend> Backend;
  std::string BackendNote;
  double Scale = 1.0;
  std::size_t N = 0;
  vtkDataSetAttributes* Attr = nullptr;
  rte::RadianceField Source, Radiance;
  std::vector<float> Direct;
  // the effects InitialApproximation decided: iterate at all, and the crop box
  bool Iterate = true;
  bool Crop = false;
  int CropBox[6] = { 0, -1, 0, -1, 0, -1 };
  // where the iteration starts (StartFrom): 0 from the input, 1 continue the previous run, 2
  // from the previous solution, 3 the previous run already answers this request
  int Start = 0;
  vtkMTimeType InputTime = 0;
  rte::IterationOptions Options;
  rte::IterationReport Report;
  int IterationsThisRun = 0;
  std::vector<rte::ConvergenceRecord> History; // world units
  std::vector<float> Media;
  std::unique_ptr<rtevtk::ControllerCommunicator> Comm;

  // The iteration limits and the options' values; false with Message set on a bad one.
  bool ReadLimits()
  {
    this->MaxIterations = F->NumberOfIterations;
    this->Tolerance = F->Tolerance;
    vtkFieldData* fdIn = this->Input->GetFieldData();
    vtkStringArray* names =
      vtkStringArray::SafeDownCast(fdIn ? fdIn->GetAbstractArray("AccuracyPreset") : nullptr);
    vtkDataArray* presetTol = fdIn ? fdIn->GetArray("AccuracyTolerance") : nullptr;
    vtkDataArray* presetIts = fdIn ? fdIn->GetArray("AccuracyMaxIterations") : nullptr;
    if (F->UseAccuracyPreset && names && names->GetNumberOfValues() > 0 &&
      names->GetValue(0) != "Custom" && presetTol && presetIts)
    {
      this->MaxIterations = static_cast<int>(presetIts->GetTuple1(0));
      this->Tolerance = presetTol->GetTuple1(0);
      this->LimitsFrom = "Accuracy preset " + names->GetValue(0);
    }
    std::string& m = this->Message;
    if (this->MaxIterations < 0 || this->MaxIterations > kMaxIterations)
      m = "NumberOfIterations is " + std::to_string(this->MaxIterations) + ": it must be in [0, " +
        std::to_string(kMaxIterations) + "]";
    else if (!(this->Tolerance >= 0.0) || !std::isfinite(this->Tolerance))
      m = "Tolerance is " + rtevtk::Num(this->Tolerance) + ": it must be finite and >= 0";
    else if (F->HaloExchangePeriod < 1)
      m = "HaloExchangePeriod is " + std::to_string(F->HaloExchangePeriod) + ": it must be >= 1";
    else if (F->StartFrom < 0 || F->StartFrom > 1)
      m = "StartFrom is " + std::to_string(F->StartFrom) +
        ": it must be 0 (Auto) or 1 (InitialApproximation)";
    else if (F->InScatterQuadrature < 0 || F->InScatterQuadrature > 2)
      m = "InScatterQuadrature is " + std::to_string(F->InScatterQuadrature) +
        ": it must be 0 (Midpoint), 1 (Upstream) or 2 (Thick step)";
    else if (F->StoppingTest < 0 || F->StoppingTest > 1)
      m = "StoppingTest is " + std::to_string(F->StoppingTest) +
        ": it must be 0 (Global) or 1 (Decades)";
    else if (F->Acceleration < 0 || F->Acceleration > 2)
      m = "Acceleration is " + std::to_string(F->Acceleration) +
        ": it must be 0 (Off), 1 (Diffusion synthetic) or 2 (Auto)";
    return m.empty();
  }

  // This rank's slab as a problem, the backend, and the input's Source, MediaRadiance and
  // DirectFluence; false with Message set.
  bool ReadSolution()
  {
    vtkInformation* inInfo = this->InputVector[0]->GetInformationObject(0);
    vtkInformation* outInfo = this->OutputVector->GetInformationObject(0);
    if (!rtevtk::PrepareSolution(inInfo, outInfo, this->Output, F->Backend, this->Slab,
          this->Assoc, this->Scene, this->Problem, this->Backend, this->BackendNote, this->Message,
          /*transportMedium=*/true))
      return false;
    this->Scale = this->Problem.FluenceScale();
    this->N = this->Problem.StoredPoints();
    this->Attr = rtevtk::Attributes(this->Output, this->Assoc);
    if (this->N == 0)
    {
      this->Source.Resize(0);
      this->Radiance.Resize(0);
      return true;
    }
    if (!rtevtk::ReadRadianceArray(this->Attr, rtevtk::kSource, this->Scale, this->Source, this->Message) ||
      !rtevtk::ReadRadianceArray(this->Attr, rtevtk::kMediaRadiance, this->Scale, this->Radiance, this->Message) ||
      !rtevtk::ToFloat(this->Attr->GetArray(rtevtk::kDirectFluence), rtevtk::kDirectFluence, this->N,
        this->Direct, this->Message))
      return false;
    if (this->Source.points != this->N || this->Radiance.points != this->N)
    {
      this->Message = "Source and MediaRadiance must have one tuple per lattice point (" +
        std::to_string(this->N) + ")";
      return false;
    }
    return true;
  }

  // The options of rte::RunFCCIteration, and the effects InitialApproximation decided.
  void ReadOptionsAndEffects()
  {
    this->Options.maxIterations = this->MaxIterations;
    this->Options.tolerance = this->Tolerance;
    this->Options.haloExchangePeriod = F->HaloExchangePeriod;
    this->Options.timeLimit = F->TimeLimit;
    this->Options.quadrature = static_cast<rte::InScatterQuadrature>(F->InScatterQuadrature);
    this->Options.acceleration = static_cast<rte::IterationAcceleration>(F->Acceleration);
    this->Options.stoppingTest = static_cast<rte::StoppingTest>(F->StoppingTest);
    this->Comm.reset(new rtevtk::ControllerCommunicator(this->Slab.parallel, this->Slab.layout));
    vtkFieldData* inFd = this->Input->GetFieldData();
    vtkDataArray* iterateFlag = inFd ? inFd->GetArray("EffectsIterate") : nullptr;
    this->Iterate = !iterateFlag || iterateFlag->GetTuple1(0) != 0.0;
    vtkDataArray* cropArray = inFd ? inFd->GetArray("EffectsCropBox") : nullptr;
    this->Crop = this->Iterate && !this->Slab.parallel.distributed && cropArray &&
      cropArray->GetNumberOfTuples() * cropArray->GetNumberOfComponents() == 6;
    if (this->Crop)
    {
      for (int c = 0; c < 6; ++c)
        this->CropBox[c] = static_cast<int>(cropArray->GetComponent(c, 0));
    }
  }

  // StartFrom: continue or restart from the previous run where it applies (the same choice on
  // every rank, or all start from the input).
  void ChooseStart()
  {
    Cache& P = *F->Previous;
    this->InputTime = this->Input->GetMTime();
    if (this->Iterate && F->StartFrom == 0 && P.valid && P.ranks == this->Slab.parallel.size &&
      std::equal(P.storedExtent, P.storedExtent + 6, this->Slab.storedExtent) &&
      P.dims == this->Scene.grid.dims && P.spacing == this->Scene.grid.spacing &&
      P.origin == this->Scene.grid.origin && P.lights == this->Scene.lights.size() &&
      P.radiance.size() == this->Radiance.data.size())
    {
      const bool sameOptions = P.tolerance == this->Tolerance &&
        P.period == F->HaloExchangePeriod && P.quadrature == F->InScatterQuadrature &&
        P.acceleration == F->Acceleration && P.stoppingTest == F->StoppingTest;
      if (this->InputTime == P.inputTime && sameOptions && this->MaxIterations >= P.iterations)
      {
        // a run stopped by its iteration or time limit goes on; a converged one is the answer
        this->Start = (P.reason == rte::StopReason::IterationLimit ||
                        P.reason == rte::StopReason::TimeLimit) ? 1 : 3;
        if (this->Start == 1 && this->MaxIterations == P.iterations)
          this->Start = 3;
      }
      else if (this->InputTime != P.inputTime)
      {
        this->Start = 2;
      }
    }
    if (this->Slab.parallel.distributed)
    {
      double votes[4] = { 0, 0, 0, 0 };
      votes[this->Start] = 1.0;
      this->Comm->AllReduceSum(votes, 4);
      if (votes[this->Start] != this->Slab.parallel.size)
        this->Start = 0;
    }
    if (this->Start != 0)
    {
      for (std::size_t i = 0; i < this->Radiance.data.size(); ++i)
        this->Radiance.data[i] = static_cast<float>(P.radiance[i] / this->Scale);
    }
    if (this->Start == 1)
      this->Options.maxIterations = this->MaxIterations - P.iterations;
  }

  // The iteration itself (none when the effects need no media term or the previous run
  // answers), exchanging halos with the neighbouring slabs every HaloExchangePeriod.
  rte::Status Solve()
  {
    if (!this->Iterate || this->Start == 3)
    {
      this->Report.iterations = 0;
      this->Report.reason = rte::StopReason::Converged;
      return rte::Status::Success();
    }
    if (this->Crop)
      return rte::RunFCCIterationCropped(*this->Backend, this->Scene, this->Source, this->Radiance,
        this->Options, this->CropBox, this->Report,
        rtevtk::MakeProgress(F, 0.0, 0.95, "FCC iteration (cropped to the medium)"));
    return rte::RunFCCIteration(*this->Backend, this->Problem, this->Source, this->Radiance,
      this->Options, this->Report, this->Slab.parallel.distributed ? this->Comm.get() : nullptr,
      rtevtk::MakeProgress(F, 0.0, 0.95, "FCC iteration"));
  }

  // The report as the user sees it (a continued run counts from its start), and the cache for
  // the next run.
  void RecordRun()
  {
    Cache& P = *F->Previous;
    this->IterationsThisRun = this->Report.iterations;
    for (rte::ConvergenceRecord r : this->Report.history)
    {
      r.change *= this->Scale;
      r.mediaFluenceSum *= this->Scale;
      this->History.push_back(r);
    }
    if (this->Start == 1 || this->Start == 3)
    {
      std::vector<rte::ConvergenceRecord> all = P.history;
      for (rte::ConvergenceRecord r : this->History)
      {
        r.iteration += P.iterations;
        r.seconds += P.seconds;
        all.push_back(r);
      }
      this->History.swap(all);
      this->Report.iterations += P.iterations;
      this->Report.seconds += P.seconds;
      if (this->Start == 3)
      {
        this->Report.reason = P.reason;
        this->Report.residual = P.history.empty() ? 0.0 : P.history.back().residual;
      }
    }
    P.valid = this->Iterate;
    P.inputTime = this->InputTime;
    std::copy(this->Slab.storedExtent, this->Slab.storedExtent + 6, P.storedExtent);
    P.dims = this->Scene.grid.dims;
    P.spacing = this->Scene.grid.spacing;
    P.origin = this->Scene.grid.origin;
    P.lights = this->Scene.lights.size();
    P.ranks = this->Slab.parallel.size;
    P.radiance.resize(this->Radiance.data.size());
    for (std::size_t i = 0; i < this->Radiance.data.size(); ++i)
      P.radiance[i] = static_cast<float>(this->Radiance.data[i] * this->Scale);
    P.iterations = this->Report.iterations;
    P.reason = this->Report.reason;
    P.tolerance = this->Tolerance;
    P.period = F->HaloExchangePeriod;
    P.quadrature = F->InScatterQuadrature;
    P.acceleration = F->Acceleration;
    P.stoppingTest = F->StoppingTest;
    P.history = this->History;
    P.seconds = this->Report.seconds;
  }

  // MediaRadiance, MediaFluence and TotalFluence on the stored layers; the fluence of the
  // ghost layers comes from their owners.
  void WriteFluence()
  {
    const std::size_t n = this->N;
    vtkDataSetAttributes* attr = this->Attr;
    rtevtk::AddRadianceArray(attr, rtevtk::kMediaRadiance, this->Radiance, 0, n, this->Scale);
    // with no iteration the media term is InitialApproximation's guess: the diffusion solve's
    // own fluence where it has one (rte::OutputMediaFluence)
    const std::vector<float> diffusion =
      rtevtk::OptionalScalars(attr, rtevtk::kDiffusionFluence, n, this->Scale);
    // near-light scattering: InitialApproximation's once-scattered fluence is part of the media term
    const std::vector<float> nearLight =
      rtevtk::OptionalScalars(attr, rtevtk::kNearLightFluence, n, this->Scale);
    this->Media = rte::OutputMediaFluence(this->Problem, this->Radiance, this->Report.iterations,
      &diffusion, &nearLight, this->Options.quadrature);
    std::vector<float>& media = this->Media;
    if (this->Slab.parallel.distributed && n > 0)
    {
      const RteLattice& lat = this->Problem.lattice;
      const std::size_t layer = this->Problem.LayerPoints();
      const bool hasLower = lat.kBegin > 0, hasUpper = lat.kEnd < lat.nz;
      std::vector<float> toLower, toUpper, fromLower, fromUpper;
      if (hasLower)
        toLower.assign(media.begin() + lat.kBegin * layer, media.begin() + (lat.kBegin + 1) * layer);
      if (hasUpper)
        toUpper.assign(media.begin() + (lat.kEnd - 1) * layer, media.begin() + lat.kEnd * layer);
      this->Comm->ExchangeLayers(toLower, toUpper, fromLower, fromUpper, hasLower, hasUpper);
      if (hasLower)
        std::copy(fromLower.begin(), fromLower.end(), media.begin() + (lat.kBegin - 1) * layer);
      if (hasUpper)
        std::copy(fromUpper.begin(), fromUpper.end(), media.begin() + lat.kEnd * layer);
    }
    else if (this->Slab.parallel.distributed)
    {
      std::vector<float> none, fromLower, fromUpper;
      this->Comm->ExchangeLayers(none, none, fromLower, fromUpper, false, false);
    }
    std::vector<float> total(n);
    for (std::size_t p = 0; p < n; ++p)
      total[p] = static_cast<float>(media[p] + this->Direct[p] / this->Scale);
    rtevtk::AddArray(attr, rtevtk::kMediaFluence, media.data(), n, 1, this->Scale);
    rtevtk::AddArray(attr, rtevtk::kTotalFluence, total.data(), n, 1, this->Scale);
    attr->SetActiveScalars(rtevtk::kTotalFluence);
    if (!F->OutputRadiance)
    {
      // fluence only: the 12-direction arrays (48 bytes per point each) leave the output; the
      // filter's own cache keeps the solution for the next run (StartFrom)
      attr->RemoveArray(rtevtk::kMediaRadiance);
      attr->RemoveArray(rtevtk::kSource);
    }
    if (this->Slab.parallel.distributed)
      rtevtk::MarkSlabGhosts(this->Output, this->Slab.wholeExtent, this->Assoc,
        this->Slab.owned.zBegin, this->Slab.owned.zEnd);
  }

  // How the run went, in the field data.
  void WriteRunFieldData()
  {
    const char* startNames[4] = { "InitialApproximation", "ContinuedPreviousRun",
      "PreviousSolution", "PreviousResult" };
    const rte::IterationReport& report = this->Report;
    vtkFieldData* fd = this->Output->GetFieldData();
    rtevtk::SetFieldValue(fd, "IterationsRun", report.iterations);
    rtevtk::SetFieldValue(fd, "FinalResidual", report.residual);
    rtevtk::SetFieldString(fd, "StopReason",
      this->Iterate ? rte::StopReasonName(report.reason) : "NotNeeded");
    rtevtk::SetFieldString(fd, "StartedFrom", this->Iterate ? startNames[this->Start] : "NotIterated");
    rtevtk::SetFieldValue(fd, "IterationsThisRun", this->IterationsThisRun);
    rtevtk::SetFieldValue(fd, "IterationLimit", this->MaxIterations);
    rtevtk::SetFieldValue(fd, "ToleranceUsed", this->Tolerance);
    rtevtk::SetFieldString(fd, "IterationLimitsFrom", this->LimitsFrom);
    rtevtk::SetFieldString(fd, "FCCIterationBackend", this->Backend->Description());
    rtevtk::SetFieldValue(fd, "FCCIterationSeconds", report.seconds);
    rtevtk::SetFieldValue(fd, "CommunicationSeconds", report.communicationSeconds);
    // inside FCCIterationSeconds: the backend's session (buffers, uploads), the per-decade checks,
    // the download of the result
    rtevtk::SetFieldValue(fd, "SessionSeconds", report.sessionSeconds);
    rtevtk::SetFieldValue(fd, "DecadeCheckSeconds", report.decadeSeconds);
    rtevtk::SetFieldValue(fd, "DownloadSeconds", report.downloadSeconds);
    rtevtk::SetFieldValue(fd, "SecondsPerIteration",
      report.iterations > 0 ? report.seconds / report.iterations : 0.0);
    rtevtk::SetFieldValue(fd, "NumberOfRanks", this->Slab.parallel.size);
    rtevtk::SetFieldValue(fd, "HaloExchangePeriod", F->HaloExchangePeriod);
    rtevtk::SetFieldString(fd, "StoppingTest", rte::StoppingTestName(report.stoppingTest));
    rtevtk::SetFieldValue(fd, "DecadeResidual", report.decadeResidual);
    rtevtk::SetFieldString(fd, "Acceleration", rte::IterationAccelerationName(report.acceleration));
    rtevtk::SetFieldString(fd, "AccelerationNote", report.accelerationNote);
    rtevtk::SetFieldValue(fd, "AccelerationSolves", report.accelerationSolves);
    rtevtk::SetFieldValue(fd, "AccelerationTurnedOffAt", report.accelerationTurnedOffAt);
    rtevtk::SetFieldValue(fd, "AccelerationSeconds", report.accelerationSeconds);
    rtevtk::SetFieldValue(fd, "RadianceOmitted", F->OutputRadiance ? 0 : 1);
  }

  // The energy bookkeeping, summed over the ranks, in the field data.
  void WriteEnergyBalance()
  {
    const std::size_t n = this->N;
    const int numLights = static_cast<int>(this->Problem.lights.size());
    std::vector<float> depth(n * numLights, 0.0f);
    vtkDataArray* tau = this->Attr->GetArray(rtevtk::kOpticalDepth);
    if (n > 0 && tau && tau->GetNumberOfComponents() == numLights &&
      static_cast<std::size_t>(tau->GetNumberOfTuples()) == n)
    {
      rtevtk::CopyValues(tau, depth.data());
    }
    rte::EnergyBalance eb;
    if (n > 0 && this->Crop)
    {
      // the bookkeeping of the cropped iteration on its own box (what leaves the box escapes:
      // there is no medium outside it)
      const int* box = this->CropBox;
      const rte::Scene cropped = rte::CropScene(this->Scene, box);
      rte::Problem boxProblem;
      if (rte::MakeProblem(cropped, rte::Slab(), boxProblem))
      {
        const rte::RadianceField q = rte::CropField(this->Source, this->Scene.grid.dims, box);
        const rte::RadianceField l = rte::CropField(this->Radiance, this->Scene.grid.dims, box);
        std::vector<float> boxDepth;
        const std::array<int, 3>& dims = this->Scene.grid.dims;
        for (int k = box[4]; k <= box[5]; ++k)
          for (int j = box[2]; j <= box[3]; ++j)
            for (int i = box[0]; i <= box[1]; ++i)
              for (int c = 0; c < numLights; ++c)
                boxDepth.push_back(depth[((static_cast<std::size_t>(k) * dims[1] + j) * dims[0] + i) *
                    numLights + c]);
        eb = rte::ComputeEnergyBalance(boxProblem, boxDepth, q, l, this->Options.quadrature);
        // the direct term's share is the whole grid's (no medium outside the box: the same)
      }
    }
    else if (n > 0)
    {
      eb = rte::ComputeEnergyBalance(this->Problem, depth, this->Source, this->Radiance,
        this->Options.quadrature);
    }
    // MediaAbsorbedPower: sigma_a * MediaFluence * V, the physical absorption (never negative);
    // MediaEscapedPower: the discrete outflow through the boundary
    double sums[4] = { eb.directAbsorbed, eb.directScattered,
      n > 0 ? rte::MediaAbsorbedPower(this->Problem, this->Media) : 0.0, eb.mediaEscaped };
    this->Comm->AllReduceSum(sums, 4);
    double emitted = 0.0;
    for (const rte::PointLight& l : this->Scene.lights)
      emitted += l.power;
    vtkFieldData* fd = this->Output->GetFieldData();
    rtevtk::SetFieldValue(fd, "EmittedPower", emitted);
    rtevtk::SetFieldValue(fd, "DirectAbsorbedPower", sums[0]);
    rtevtk::SetFieldValue(fd, "DirectScatteredPower", sums[1]);
    rtevtk::SetFieldValue(fd, "MediaAbsorbedPower", sums[2]);
    rtevtk::SetFieldValue(fd, "MediaEscapedPower", sums[3]);
  }

  // Output port 1: the convergence table (the residual is global: the same on every rank).
  void WriteConvergenceTable()
  {
    vtkNew<vtkIntArray> it;
    it->SetName("Iteration");
    vtkNew<vtkDoubleArray> res, change, secs, power, iterError, decade;
    decade->SetName("DecadeResidual");
    vtkNew<vtkIntArray> accelerated;
    accelerated->SetName("Accelerated");
    iterError->SetName("IterationErrorEstimate");
    res->SetName("Residual");
    change->SetName("Change");
    secs->SetName("ElapsedSeconds");
    power->SetName("MediaFluenceSum");
    for (const rte::ConvergenceRecord& r : this->History)
    {
      it->InsertNextValue(r.iteration);
      res->InsertNextValue(r.residual);
      change->InsertNextValue(r.change);
      secs->InsertNextValue(r.seconds);
      power->InsertNextValue(r.mediaFluenceSum);
      iterError->InsertNextValue(r.iterationError);
      accelerated->InsertNextValue(r.accelerated ? 1 : 0);
      decade->InsertNextValue(r.decadeResidual);
    }
    for (vtkAbstractArray* a : std::initializer_list<vtkAbstractArray*>{ it, res, change, secs,
           power, iterError, accelerated, decade })
      this->Table->AddColumn(a);
  }
};

int vtkRTEFCCIteration::ExecuteStage(vtkImageData* input, vtkImageData* output,
  vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  Run run{ this, input, output, vtkTable::GetData(outputVector, 1), inputVector, outputVector };
  if (!run.Table)
  {
    vtkErrorMacro("FCCIteration's second output must be a vtkTable.");
    return 0;
  }
  run.Output->ShallowCopy(run.Input);
  bool ok = run.ReadLimits() && run.ReadSolution();
  if (!this->InputsAgree(run.Slab.parallel, ok, run.Message))
  {
    run.Output->Initialize();
    return 0;
  }
  rtevtk::WarnIfBackendDiffers(this, this->Backend, *run.Backend, run.BackendNote);
  run.ReadOptionsAndEffects();
  run.ChooseStart();
  const rte::Status st = run.Solve();
  if (!this->ResultsAgree(run.Slab.parallel, st.Ok(), st.message,
        st.code == rte::ErrorCode::CommunicationError))
  {
    run.Output->Initialize();
    this->Previous->valid = false;
    return 0;
  }
  run.RecordRun();
  run.WriteFluence();
  run.WriteRunFieldData();
  run.WriteEnergyBalance();
  run.WriteConvergenceTable();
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
  os << indent << "StoppingTest: " << this->StoppingTest << "\n";
  os << indent << "Acceleration: " << this->Acceleration << "\n";
  os << indent << "Backend: " << this->Backend << "\n";
  os << indent << "StartFrom: " << this->StartFrom << "\n";
}
