#include "rte/Stages.h"

#include "rte/Acceleration.h"
#include "rte/Collided.h"
#include "rte/Diffusion.h"
#include "rte/FaultInjection.h"
#include "rte/Physics.h"

#include "BackendCommon.h"
#include "cpu/ThreadPool.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <new>
#include <sstream>

namespace rte
{
namespace
{
constexpr double kMinMarchStep = 1.0e-3; // grid steps
}

namespace
{
using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// f(p) for every stored point p, in chunks on the host's threads (RTE_NUM_THREADS or all): the
// host-side parts of InitialApproximation, each point written by one thread only, so the results
// do not depend on the thread count
template <typename F>
void ForEachStoredPoint(std::size_t n, const F& f)
{
  ThreadPool pool(ThreadPool::DefaultThreads(0));
  pool.ParallelFor(n, 16384, [&](std::size_t b0, std::size_t b1, int) {
    for (std::size_t p = b0; p < b1; ++p)
      f(p);
  });
}

// The backend whose device takes the host-side parts of InitialApproximation it can (the face
// fluxes of the collided source, the diffusion solve's iterations): none for the CPU backend,
// whose device is the host
Backend* DeviceOf(Backend& backend)
{
  return backend.Kind() == BackendKind::CPU ? nullptr : &backend;
}

void MarchFieldLayers(const Problem& problem, int kBegin, int kEnd, std::vector<float>& out)
{
  const std::size_t layer = problem.LayerPoints();
  const std::size_t first = static_cast<std::size_t>(kBegin) * layer;
  out.resize(2 * layer * static_cast<std::size_t>(std::max(kEnd - kBegin, 0)));
  ForEachStoredPoint(out.size() / 2, [&](std::size_t o) {
    const std::size_t p = first + o;
    const float g = problem.uniformAnisotropy ? problem.anisotropy[0] : problem.anisotropy[p];
    out[2 * o] = problem.extinction[p];
    out[2 * o + 1] = rteEffectiveTransport(problem.extinction[p], problem.albedo[p], g);
  });
}

// The cells whose collisions scatter into the media term: those of points with medium. (The
// trilinear medium also reaches into the cells of vacuum points next to it; their collisions are
// not passed on: there the face fluxes' tau/l interpolation in vacuum is not accurate enough,
// it puts spurious collisions of either sign into vacuum cells.)
std::vector<char> ScatteringCells(const Problem& problem)
{
  std::vector<char> cells(problem.StoredPoints(), 0);
  ForEachStoredPoint(cells.size(), [&](std::size_t p) { cells[p] = problem.extinction[p] > 0.0f ? 1 : 0; });
  return cells;
}
} // namespace

std::vector<double> CollidedPowerAllLights(const Problem& problem,
                                           const std::vector<float>& opticalDepth)
{
  std::vector<double> total(problem.StoredPoints(), 0.0);
  for (int l = 0; l < static_cast<int>(problem.lights.size()); ++l)
  {
    const CollidedResult c = CollidedPower(problem, opticalDepth, l);
    ForEachStoredPoint(total.size(), [&](std::size_t p) { total[p] += c.power[p]; });
  }
  return total;
}

namespace
{
// The collided source Q of lights at `lights` whose collisions per stored cell are `collided`
// (one vector per light): each cell's albedo x collided power, shared among the 12 directions by
// the phase function from the light's direction. `scattered` (optional): albedo x the collided
// power per cell, summed over the lights.
void BuildCollidedSource(const Problem& problem, const std::vector<RteLight>& lights,
                         const std::vector<std::vector<double>>& collided, RadianceField& source,
                         std::vector<double>* scattered)
{
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  const int numLights = static_cast<int>(lights.size());
  source.Resize(n);
  const std::vector<char> scatters = ScatteringCells(problem);
  if (scattered)
  {
    scattered->assign(n, 0.0);
    ForEachStoredPoint(n, [&](std::size_t p) {
      for (int l = 0; l < numLights; ++l)
        if (scatters[p])
          (*scattered)[p] += problem.albedo[p] * collided[l][p];
    });
  }
  const float volume = lat.sx * lat.sy * lat.sz;
  float stepLength[3];
  rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
  const std::size_t row = static_cast<std::size_t>(lat.nx);
  const std::size_t layer = row * static_cast<std::size_t>(lat.ny);
  // a uniform phase function's kernel once
  float uniformKappa[5];
  const float uniformGamma = problem.uniformAnisotropy
    ? rtePhaseKernel(problem.phaseTable.data(), problem.anisotropy[0], uniformKappa) : 0.0f;
  ForEachStoredPoint(n, [&](std::size_t p) {
    const int k = static_cast<int>(p / layer);
    const int j = static_cast<int>((p % layer) / row);
    const int i = static_cast<int>(p % row);
    const float sigmaT = problem.extinction[p];
    const float albedo = problem.albedo[p];
    if (!scatters[p] || !(albedo > 0.0f))
      return;
    float kappa[5];
    const float gamma = problem.uniformAnisotropy
      ? uniformGamma
      : rtePhaseKernel(problem.phaseTable.data(), problem.anisotropy[p], kappa);
    // what the update injects per unit Q_e in each direction (half steps at the boundary): one
    // value per plane and step kind, each computed once
    float beam[3][2];
    int have[3] = { 0, 0, 0 };
    float unit[RTE_NUM_DIRS];
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      int ox, oy, oz;
      rteDirectionOffset(d, &ox, &oy, &oz);
      const int a = i - ox, b = j - oy, c = k - oz;
      const int half = (a < 0 || a >= lat.nx || b < 0 || b >= lat.ny || c < 0 || c >= lat.nz) ? 1 : 0;
      const int plane = rteDirectionPlane(d);
      if (!(have[plane] & (1 << half)))
      {
        beam[plane][half] = rteSourceBeamPower(sigmaT, stepLength[plane], volume, half);
        have[plane] |= 1 << half;
      }
      unit[d] = beam[plane][half];
    }
    double q[RTE_NUM_DIRS] = { 0 };
    const RteVec3 x = rteVec3(i * lat.sx, j * lat.sy, (k + lat.kGlobal) * lat.sz);
    for (int l = 0; l < numLights; ++l)
    {
      const double scattered = albedo * collided[l][p];
      if (!(scattered > 0.0))
        continue;
      // the shares of the 12 directions: the phase function from the light's direction
      float weight[RTE_NUM_DIRS];
      const RteLight& light = lights[l];
      const RteVec3 rel = rteSub(x, rteVec3(light.x, light.y, light.z));
      const float r = rteLength(rel);
      if (std::fabs(gamma) < 1e-6f || !(r > 0.0f))
      {
        for (int d = 0; d < RTE_NUM_DIRS; ++d)
          weight[d] = 1.0f / RTE_NUM_DIRS;
      }
      else
      {
        rtePhaseWeightsToward(rteVec3(rel.x / r, rel.y / r, rel.z / r), gamma, lat.sx, lat.sy,
                              lat.sz, weight);
      }
      for (int d = 0; d < RTE_NUM_DIRS; ++d)
        if (unit[d] > 0.0f)
          q[d] += scattered * weight[d] / unit[d];
    }
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
      source.data[d * n + p] = static_cast<float>(q[d]);
  });
}
} // namespace

void ComputeCollidedSource(const Problem& problem, const std::vector<float>& opticalDepth,
                           RadianceField& source, std::vector<double>* scattered, Backend* device,
                           std::string* deviceNote)
{
  const int numLights = static_cast<int>(problem.lights.size());
  std::vector<std::vector<double>> collided(static_cast<std::size_t>(numLights));
  for (int l = 0; l < numLights; ++l)
  {
    CollidedResult c = CollidedPower(problem, opticalDepth, l, device);
    if (deviceNote && deviceNote->empty())
      *deviceNote = c.deviceNote;
    collided[l] = std::move(c.power);
  }
  BuildCollidedSource(problem, problem.lights, collided, source, scattered);
}

const char* MediaGuessName(MediaGuess guess)
{
  switch (guess)
  {
    case MediaGuess::Analytic: return "Analytic";
    case MediaGuess::Diffusion: return "Diffusion";
  }
  return "Unknown";
}

const char* OpticalDepthMethodName(OpticalDepthMethod method)
{
  switch (method)
  {
    case OpticalDepthMethod::Auto: return "Auto";
    case OpticalDepthMethod::Exact: return "Exact";
    case OpticalDepthMethod::Propagated: return "Propagated";
  }
  return "Unknown";
}

const char* StopReasonName(StopReason reason)
{
  switch (reason)
  {
    case StopReason::Converged: return "Converged";
    case StopReason::IterationLimit: return "IterationLimit";
    case StopReason::ZeroSolution: return "ZeroSolution";
    case StopReason::Aborted: return "Aborted";
    case StopReason::Failed: return "Failed";
    case StopReason::TimeLimit: return "TimeLimit";
  }
  return "Unknown";
}

const char* StoppingTestName(StoppingTest test)
{
  switch (test)
  {
    case StoppingTest::Global: return "Global";
    case StoppingTest::Decades: return "Decades";
  }
  return "Unknown";
}

namespace
{
// The points [begin, end) into `sums`, in order.
void AccumulateDecadesSerial(const float* before, const float* after, std::size_t begin,
                             std::size_t end, DecadeSums& sums)
{
  const double* powers = DecadePowers();
  for (std::size_t p = begin; p < end; ++p)
  {
    const double v = after[p];
    if (!(v > 0.0) || !std::isfinite(v))
    {
      continue;
    }
    const int bin = rteDecadeBin(v, powers);
    sums.change[bin] += std::fabs(v - static_cast<double>(before[p]));
    sums.magnitude[bin] += v;
  }
}
} // namespace

const double* DecadePowers()
{
  static const std::array<double, DecadeSums::kBins + 1> powers = [] {
    std::array<double, DecadeSums::kBins + 1> t{};
    for (int b = 0; b <= DecadeSums::kBins; ++b)
      t[b] = std::pow(10.0, b + DecadeSums::kLowestExponent);
    return t;
  }();
  return powers.data();
}

void AccumulateDecades(const float* before, const float* after, std::size_t begin,
                       std::size_t end, DecadeSums& sums)
{
  // fixed chunks of points on the host's threads, each chunk's sums added in chunk order: the
  // same bits for any thread count (a check runs over the whole grid: 16.7M points at 256^3)
  constexpr std::size_t kChunk = 65536;
  const std::size_t n = end > begin ? end - begin : 0;
  const std::size_t chunks = (n + kChunk - 1) / kChunk;
  if (chunks <= 1)
  {
    AccumulateDecadesSerial(before, after, begin, end, sums);
    return;
  }
  std::vector<DecadeSums> part(chunks);
  ThreadPool pool(ThreadPool::DefaultThreads(0));
  pool.ParallelFor(n, kChunk, [&](std::size_t b0, std::size_t b1, int) {
    AccumulateDecadesSerial(before, after, begin + b0, begin + b1, part[b0 / kChunk]);
  });
  for (const DecadeSums& c : part)
    for (int b = 0; b < DecadeSums::kBins; ++b)
    {
      sums.change[b] += c.change[b];
      sums.magnitude[b] += c.magnitude[b];
    }
}

double DecadeResidual(const DecadeSums& sums, int decades, int sweeps)
{
  int top = DecadeSums::kBins - 1;
  while (top >= 0 && !(sums.magnitude[top] > 0.0))
  {
    --top;
  }
  double worst = 0.0;
  for (int b = top; b >= 0 && b > top - decades; --b)
  {
    if (sums.magnitude[b] > 0.0)
    {
      worst = std::max(worst, sums.change[b] / sums.magnitude[b] / std::max(1, sweeps));
    }
  }
  return worst;
}

std::vector<float> BuildMarchField(const Problem& problem)
{
  std::vector<float> out;
  MarchFieldLayers(problem, 0, problem.lattice.nz, out);
  return out;
}

std::vector<float> BuildMarchFieldLayers(const Problem& problem)
{
  std::vector<float> out;
  MarchFieldLayers(problem, problem.lattice.kBegin, problem.lattice.kEnd, out);
  return out;
}

namespace
{
// Near-light scattering (InitialApproximationOptions::nearLightCells): the collided source with
// the first collisions of the cells near each light moved onto virtual point lights (one per
// cell, at its centre, of the cell's scattered power), whose direct light is marched by the
// backend as the real lights' is; the lattice's source keeps the far collisions of the real
// lights and takes the virtual lights' collisions (the second collisions); their uncollided
// light is the near-light fluence (cell averages, collided power / (sigma_t V)). On a slab the
// near cells' power is summed over the ranks through `communicator` (ApplyNearLightScattering).
// Each light's box of near cells (global indices, inclusive) and the boxes' offsets in one
// list of cells (light, then cell)
void NearCellBoxes(const Problem& problem, int cells, std::vector<std::array<int, 6>>& boxes,
                   std::vector<std::size_t>& offset)
{
  const RteLattice& lat = problem.lattice;
  const int numLights = static_cast<int>(problem.lights.size());
  const double reach = cells + 0.5 + 1e-6; // grid steps
  const int dims[3] = { lat.nx, lat.ny, problem.grid.dims[2] };
  boxes.assign(static_cast<std::size_t>(numLights), std::array<int, 6>{});
  offset.assign(static_cast<std::size_t>(numLights) + 1, 0);
  for (int l = 0; l < numLights; ++l)
  {
    const RteLight& light = problem.lights[l];
    const double c[3] = { light.x / lat.sx, light.y / lat.sy, light.z / lat.sz };
    std::array<int, 6>& box = boxes[l];
    std::size_t count = 1;
    for (int a = 0; a < 3; ++a)
    {
      box[2 * a] = std::max(0, static_cast<int>(std::ceil(c[a] - reach)));
      box[2 * a + 1] = std::min(dims[a] - 1, static_cast<int>(std::floor(c[a] + reach)));
      count *= box[2 * a + 1] >= box[2 * a] ? static_cast<std::size_t>(box[2 * a + 1] - box[2 * a] + 1) : 0;
    }
    offset[l + 1] = offset[l] + count;
  }
}

// Per near cell its scattered power (the cells this slab owns), then the total scattered power
// of all cells; the near cells' collisions are taken out of `collided` (ghost copies too)
std::vector<double> TakeNearCellPower(const Problem& problem,
                                      const std::vector<std::array<int, 6>>& boxes,
                                      const std::vector<std::size_t>& offset,
                                      std::vector<std::vector<double>>& collided)
{
  const RteLattice& lat = problem.lattice;
  const int numLights = static_cast<int>(problem.lights.size());
  const std::vector<char> scatters = ScatteringCells(problem);
  std::vector<double> sums(offset[numLights] + 1, 0.0);
  const int ownedBegin = lat.kGlobal + lat.kBegin, ownedEnd = lat.kGlobal + lat.kEnd;
  for (int l = 0; l < numLights; ++l)
  {
    for (int k = lat.kBegin; k < lat.kEnd; ++k)
      for (std::size_t q = 0; q < problem.LayerPoints(); ++q)
      {
        const std::size_t p = static_cast<std::size_t>(k) * problem.LayerPoints() + q;
        if (scatters[p])
          sums.back() += problem.albedo[p] * collided[l][p];
      }
    const std::array<int, 6>& box = boxes[l];
    std::size_t b = offset[l];
    for (int kg = box[4]; kg <= box[5]; ++kg)
      for (int j = box[2]; j <= box[3]; ++j)
        for (int i = box[0]; i <= box[1]; ++i, ++b)
        {
          const int k = kg - lat.kGlobal; // stored layer
          if (k < 0 || k >= lat.nz)
            continue;
          const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
          const double sp = problem.albedo[p] * collided[l][p];
          if (!scatters[p] || !(sp > 0.0))
            continue;
          if (kg >= ownedBegin && kg < ownedEnd)
            sums[b] = sp;
          collided[l][p] = 0.0; // its scattering is the virtual light's
        }
  }
  return sums;
}

// One virtual point light per near cell with scattered power, at the cell's centre; `moved` is
// the power they carry
std::vector<RteLight> MakeVirtualLights(const RteLattice& lat,
                                        const std::vector<std::array<int, 6>>& boxes,
                                        const std::vector<std::size_t>& offset,
                                        const std::vector<double>& sums, double& moved)
{
  std::vector<RteLight> virtuals;
  moved = 0.0;
  for (std::size_t l = 0; l < boxes.size(); ++l)
  {
    const std::array<int, 6>& box = boxes[l];
    std::size_t b = offset[l];
    for (int kg = box[4]; kg <= box[5]; ++kg)
      for (int j = box[2]; j <= box[3]; ++j)
        for (int i = box[0]; i <= box[1]; ++i, ++b)
        {
          if (!(sums[b] > 0.0))
            continue;
          moved += sums[b];
          RteLight vl;
          vl.x = static_cast<float>(i * lat.sx);
          vl.y = static_cast<float>(j * lat.sy);
          vl.z = static_cast<float>(kg * lat.sz);
          vl.intensity = static_cast<float>(sums[b] / (4.0 * M_PI));
          virtuals.push_back(vl);
        }
  }
  return virtuals;
}

// The virtual lights' direct light, marched by the backend a few at a time (the optical depths
// take a value per light and point): their collisions join `lights` and `sources`, their
// uncollided light the near-light fluence
Status MarchVirtualLights(Backend& backend, const Problem& problem,
                          const std::vector<float>& marchField,
                          const InitialApproximationOptions& run,
                          const std::vector<RteLight>& virtuals, InitialApproximationResult& result,
                          std::vector<RteLight>& lights, std::vector<std::vector<double>>& sources)
{
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  result.nearLightFluence.assign(n, 0.0f);
  const std::size_t batch = 4;
  const double volume = static_cast<double>(lat.sx) * lat.sy * lat.sz;
  // one copy of the problem for all batches (its medium is 12 bytes per point); only the lights change
  Problem vp;
  if (!virtuals.empty())
    vp = problem;
  for (std::size_t b0 = 0; b0 < virtuals.size(); b0 += batch)
  {
    vp.lights.assign(virtuals.begin() + static_cast<std::ptrdiff_t>(b0),
                     virtuals.begin() + static_cast<std::ptrdiff_t>(std::min(virtuals.size(), b0 + batch)));
    InitialApproximationOptions vo = run;
    vo.directTermOnly = true;
    InitialApproximationResult vr;
    const Clock::time_point tm = Clock::now();
    Status st = backend.InitialApproximation(vp, marchField, vo, vr, ProgressFunction());
    result.collidedVirtualMarchSeconds += Since(tm);
    if (!st)
      return st;
    for (int v = 0; v < static_cast<int>(vp.lights.size()); ++v)
    {
      const Clock::time_point tf = Clock::now();
      CollidedResult cr = CollidedPower(vp, vr.opticalDepth, v, DeviceOf(backend));
      result.collidedFacesSeconds += Since(tf);
      if (result.collidedDeviceNote.empty())
        result.collidedDeviceNote = cr.deviceNote;
      std::vector<double> c = std::move(cr.power);
      ForEachStoredPoint(n, [&](std::size_t p) {
        const double sigmaT = problem.extinction[p];
        if (sigmaT > 0.0)
          result.nearLightFluence[p] += static_cast<float>(c[p] / (sigmaT * volume));
      });
      lights.push_back(vp.lights[v]);
      sources.push_back(std::move(c));
    }
    // the uncollided light in vacuum cells: the point values
    ForEachStoredPoint(n, [&](std::size_t p) {
      if (!(problem.extinction[p] > 0.0f))
        result.nearLightFluence[p] += vr.directFluence[p];
    });
  }
  return Status::Success();
}

Status NearLightScattering(Backend& backend, const Problem& problem,
                           const std::vector<float>& marchField,
                           const InitialApproximationOptions& run, int cells,
                           Communicator* communicator, InitialApproximationResult& result,
                           std::vector<double>& scattered)
{
  const int numLights = static_cast<int>(problem.lights.size());
  std::vector<std::vector<double>> collided(static_cast<std::size_t>(numLights));
  const Clock::time_point tf = Clock::now();
  for (int l = 0; l < numLights; ++l)
  {
    CollidedResult c = CollidedPower(problem, result.opticalDepth, l, DeviceOf(backend));
    if (result.collidedDeviceNote.empty())
      result.collidedDeviceNote = c.deviceNote;
    collided[l] = std::move(c.power);
  }
  result.collidedFacesSeconds += Since(tf);
  // A slab sums the scattered power of the near cells it owns; the sums over the ranks give
  // every rank the same virtual lights, in the same order (light, then cell).
  std::vector<std::array<int, 6>> boxes;
  std::vector<std::size_t> offset;
  NearCellBoxes(problem, cells, boxes, offset);
  std::vector<double> sums = TakeNearCellPower(problem, boxes, offset, collided);
  if (communicator && communicator->Size() > 1 &&
      !communicator->AllReduceSum(sums.data(), static_cast<int>(sums.size())))
    return Status::Error(ErrorCode::CommunicationError, "near-light scattering: summing the near cells' power failed");
  double moved = 0.0;
  const std::vector<RteLight> virtuals = MakeVirtualLights(problem.lattice, boxes, offset, sums, moved);
  std::vector<RteLight> lights(problem.lights);
  std::vector<std::vector<double>> sources(collided);
  const Status st =
    MarchVirtualLights(backend, problem, marchField, run, virtuals, result, lights, sources);
  if (!st)
    return st;
  const Clock::time_point ts = Clock::now();
  BuildCollidedSource(problem, lights, sources, result.source, &scattered);
  result.collidedSharesSeconds += Since(ts);
  result.nearLightVirtualLights = static_cast<int>(virtuals.size());
  result.nearLightScatteredFraction = sums.back() > 0.0 ? moved / sums.back() : 0.0;
  return Status::Success();
}

Status RunInitialApproximationUnguarded(Backend& backend, const Problem& problem,
                               const std::vector<float>& marchField,
                               const InitialApproximationOptions& options,
                               InitialApproximationResult& result,
                               const ProgressFunction& progress)
{
  // Below a thousandth of a grid step the samples only cost time (a step of 1e-9 made one
  // ray take billions of samples); the bound keeps the per-ray sample count inside int.
  if (!(options.rayMarchStep >= kMinMarchStep) || !std::isfinite(options.rayMarchStep))
  {
    std::ostringstream s;
    s << "RayMarchStep is " << options.rayMarchStep << " grid steps: it must be finite and >= "
      << kMinMarchStep << " (1000 samples per voxel)";
    return Status::Error(ErrorCode::InvalidProperty, s.str());
  }
  // Auto: propagated (O(N) instead of O(N^(4/3)), at the error docs/Accuracy.md measures
  // against the exact march: up to about 1 % in the direct fluence and 4 % in the source) where
  // the accuracy asked for allows it, a ray-march step of at least one grid step (the Draft
  // preset's); otherwise the exact march.
  if (options.nearLightCells > kMaxNearLightCells)
  {
    return Status::Error(ErrorCode::InvalidProperty, "nearLightCells is " +
      std::to_string(options.nearLightCells) + ": at most " + std::to_string(kMaxNearLightCells));
  }
  InitialApproximationOptions run = options;
  result.opticalDepthNote.clear();
  const std::size_t wholePoints = problem.grid.PointCount();
  if (run.opticalDepth == OpticalDepthMethod::Auto)
  {
    run.opticalDepth = run.rayMarchStep >= 1.0 ? OpticalDepthMethod::Propagated
                                               : OpticalDepthMethod::Exact;
  }
  if (run.opticalDepth == OpticalDepthMethod::Propagated &&
      wholePoints > static_cast<std::size_t>(std::numeric_limits<std::uint32_t>::max()))
  {
    run.opticalDepth = OpticalDepthMethod::Exact;
    result.opticalDepthNote = "OpticalDepthMethod Propagated orders at most 2^32 - 1 points: the "
                              "grid's " + std::to_string(wholePoints) + " were marched exactly";
  }
  MemoryEstimate need = EstimateMemory(
    problem.StoredPoints(), wholePoints, static_cast<int>(problem.lights.size()));
  if (run.opticalDepth == OpticalDepthMethod::Propagated)
  {
    // (tau, tauE) per light and the distance order, over the whole grid
    need.initialApproximation +=
      wholePoints * (2 * sizeof(float) * problem.lights.size() + sizeof(std::uint32_t));
  }
  Status st = CheckMemory(backend, "InitialApproximation", need.initialApproximation);
  if (!st)
  {
    return st;
  }
  // the source is always replaced by the collided source below; the guess by the diffusion solve
  // on a whole grid (a slab's solve may not come: ApplyMediaGuess), or it is zero
  run.directTermOnly = StoresWholeGrid(problem) &&
    (!run.diffusionGuess || run.guess == MediaGuess::Diffusion || run.bootstrap);
  result.marchSeconds = result.collidedSeconds = result.guessSeconds = 0.0;
  Clock::time_point t0 = Clock::now();
  st = backend.InitialApproximation(problem, marchField, run, result, progress);
  if (!st)
  {
    return st;
  }
  result.marchSeconds = Since(t0);
  t0 = Clock::now();
  result.opticalDepthUsed = run.opticalDepth;
  std::vector<double> scattered;
  result.nearLightFluence.clear();
  result.collidedFacesSeconds = result.collidedVirtualMarchSeconds = result.collidedSharesSeconds = 0.0;
  result.collidedDeviceNote.clear();
  result.nearLightVirtualLights = 0;
  result.nearLightScatteredFraction = 0.0;
  result.nearLightNote.clear();
  if (options.nearLightCells >= 0 && !StoresWholeGrid(problem))
    result.nearLightNote = "near-light scattering of a slab needs the ranks' communicator "
                           "(ApplyNearLightScattering): not applied";
  if (options.nearLightCells >= 0 && StoresWholeGrid(problem))
  {
    st = NearLightScattering(backend, problem, marchField, run, options.nearLightCells, nullptr,
                             result, scattered);
    if (!st)
      return st;
  }
  else
    ComputeCollidedSource(problem, result.opticalDepth, result.source, &scattered, DeviceOf(backend),
                          &result.collidedDeviceNote);
  result.scatteredPower.assign(scattered.begin(), scattered.end());
  result.collidedSeconds = Since(t0);
  result.guessUsed = MediaGuess::Analytic;
  result.bootstrapped = false;
  result.guessNote.clear();
  result.diffusionFluence.clear();
  result.diffusionIterations = 0;
  result.diffusionSeconds = 0.0;
  result.diffusionSolvedOn.clear();
  result.diffusionDeviceNote.clear();
  if (StoresWholeGrid(problem))
  {
    st = ApplyMediaGuess(problem, options, result, nullptr, DeviceOf(backend));
    // the march left the guess empty (directTermOnly); no diffusion guess replaced it: zero
    if (st && result.mediaRadiance.points != problem.StoredPoints())
      result.mediaRadiance.Resize(problem.StoredPoints());
    return st;
  }
  if (options.bootstrap || (options.diffusionGuess && options.guess == MediaGuess::Diffusion))
    result.guessNote = "the diffusion solve of a slab needs the ranks' communicator (ApplyMediaGuess): "
                       "the analytic guess (eqs. 8-9) was used, and no bootstrap";
  return Status::Success();
}
} // namespace

namespace
{
// The medium (sigma_t, albedo, g) of the whole grid on every rank of a distributed run: each rank
// fills its owned layers, the sum over ranks is the whole field (8 bytes per grid point and
// field). `extra` (one value per stored point, optional) is gathered the same way.
Status GatherWholeProblem(const Problem& problem, Communicator& communicator,
                          const std::vector<float>* extra, Problem& global,
                          std::vector<double>* extraGlobal)
{
  const RteLattice& lat = problem.lattice;
  const std::size_t layer = problem.LayerPoints();
  const int nzAll = problem.grid.dims[2];
  const std::size_t all = layer * static_cast<std::size_t>(nzAll);
  const std::size_t count = extra ? 4 : 3;
  if (count * all > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    return Status::Error(ErrorCode::OutOfMemory, "gathering the medium takes " +
      std::to_string(count) + " x " + std::to_string(all) +
      " values, more than one exchange carries (2^31)");
  std::vector<double> fields(count * all, 0.0);
  for (int k = lat.kBegin; k < lat.kEnd; ++k)
    for (std::size_t q = 0; q < layer; ++q)
    {
      const std::size_t p = static_cast<std::size_t>(k) * layer + q;
      const std::size_t g = static_cast<std::size_t>(k + lat.kGlobal) * layer + q;
      fields[g] = problem.extinction[p];
      fields[all + g] = problem.albedo[p];
      fields[2 * all + g] = problem.uniformAnisotropy ? problem.anisotropy[0] : problem.anisotropy[p];
      if (extra)
        fields[3 * all + g] = (*extra)[p];
    }
  if (!communicator.AllReduceSum(fields.data(), static_cast<int>(fields.size())))
    return Status::Error(ErrorCode::CommunicationError, "gathering the medium of the whole grid failed");
  global = problem;
  global.lattice.nz = nzAll;
  global.lattice.kBegin = 0;
  global.lattice.kEnd = nzAll;
  global.lattice.kGlobal = 0;
  global.extinction.assign(all, 0.0f);
  global.albedo.assign(all, 0.0f);
  global.anisotropy.assign(all, 0.0f);
  global.uniformAnisotropy = false;
  for (std::size_t g = 0; g < all; ++g)
  {
    global.extinction[g] = static_cast<float>(fields[g]);
    global.albedo[g] = static_cast<float>(fields[all + g]);
    global.anisotropy[g] = static_cast<float>(fields[2 * all + g]);
  }
  if (extra && extraGlobal)
    extraGlobal->assign(fields.begin() + 3 * all, fields.end());
  return Status::Success();
}
} // namespace

Status ApplyNearLightScattering(Backend& backend, const Problem& problem,
                                const std::vector<float>& marchField,
                                const InitialApproximationOptions& options,
                                InitialApproximationResult& result, Communicator* communicator)
{
  const bool distributed = communicator && communicator->Size() > 1;
  // a whole grid had it in RunInitialApproximation; every rank of a distributed run enters
  if (options.nearLightCells < 0 || (!distributed && StoresWholeGrid(problem)))
    return Status::Success();
  if (!distributed)
    return Status::Success(); // a slab without a communicator: RunInitialApproximation's note stands
  InitialApproximationOptions run = options;
  run.opticalDepth = result.opticalDepthUsed;
  std::vector<double> scattered;
  Status st = NearLightScattering(backend, problem, marchField, run, options.nearLightCells,
                                  communicator, result, scattered);
  // every rank enters the exchange below, failed or not (a failure is agreed on after it)
  const bool ok = communicator->AllAgree(st.Ok());
  if (!ok)
    return st.Ok() ? Status::Error(ErrorCode::CommunicationError,
                                   "near-light scattering failed on another rank") : st;
  // the ghost layers' once-scattered fluence from their owners (a rank's own cell averages of a
  // ghost layer see only its stored layers' optical depths): what the render interpolates
  const RteLattice& lat = problem.lattice;
  const std::size_t layer = problem.LayerPoints();
  std::vector<float>& phi = result.nearLightFluence;
  // (a rank that stores nothing takes part with no layers, as FCCIteration's outputs do)
  const bool stores = problem.StoredPoints() > 0 && phi.size() == problem.StoredPoints();
  const bool hasLower = stores && lat.kBegin > 0, hasUpper = stores && lat.kEnd < lat.nz;
  std::vector<float> toLower, toUpper, fromLower, fromUpper;
  if (hasLower)
    toLower.assign(phi.begin() + lat.kBegin * layer, phi.begin() + (lat.kBegin + 1) * layer);
  if (hasUpper)
    toUpper.assign(phi.begin() + (lat.kEnd - 1) * layer, phi.begin() + lat.kEnd * layer);
  if (!communicator->ExchangeLayers(toLower, toUpper, fromLower, fromUpper, hasLower, hasUpper))
    return Status::Error(ErrorCode::CommunicationError, "near-light scattering: exchanging the ghost layers failed");
  if (hasLower && fromLower.size() == layer)
    std::copy(fromLower.begin(), fromLower.end(), phi.begin() + (lat.kBegin - 1) * layer);
  if (hasUpper && fromUpper.size() == layer)
    std::copy(fromUpper.begin(), fromUpper.end(), phi.begin() + lat.kEnd * layer);
  result.scatteredPower.assign(scattered.begin(), scattered.end());
  result.nearLightNote.clear();
  return Status::Success();
}

namespace
{
Status ApplyMediaGuessUntimed(const Problem& problem, const InitialApproximationOptions& options,
                              InitialApproximationResult& result, Communicator* communicator,
                              Backend* device)
{
  // the solve serves the guess (unless the guess is off: start from zero) and the bootstrap
  const bool wantGuess = options.diffusionGuess && options.guess == MediaGuess::Diffusion;
  if (!wantGuess && !options.bootstrap)
    return Status::Success();
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  if (result.scatteredPower.size() != n)
    return Status::Error(ErrorCode::InvalidState, "ApplyMediaGuess: the result holds " +
      std::to_string(result.scatteredPower.size()) + " scattered powers for " + std::to_string(n) +
      " points (run RunInitialApproximation first)");
  // every rank of a distributed run takes the collective path (the same decision everywhere)
  const bool distributed = communicator && communicator->Size() > 1;
  const bool whole = !distributed && StoresWholeGrid(problem);
  if (!whole && !distributed)
  {
    result.guessNote = "the diffusion solve needs the whole grid (this rank stores " +
      std::to_string(lat.nz) + " of " + std::to_string(problem.grid.dims[2]) +
      " layers and has no communicator): the analytic guess (eqs. 8-9) was used";
    return Status::Success();
  }
  DiffusionResult diffusion;
  Status st = Status::Success();
  if (whole)
  {
    std::vector<double> source(result.scatteredPower.begin(), result.scatteredPower.end());
    st = SolveDiffusion(problem, source, DiffusionOptions(), diffusion, ProgressFunction(), device);
    if (!st)
      return st;
  }
  else
  {
    Problem global;
    std::vector<double> source;
    st = GatherWholeProblem(problem, *communicator, &result.scatteredPower, global, &source);
    if (!st)
      return st;
    DiffusionResult globalResult;
    st = SolveDiffusion(global, source, DiffusionOptions(), globalResult, ProgressFunction(), device);
    // every rank must hold the same solution: where one rank's device did not solve it (no GPU
    // backend, out of memory, a failure), every rank solves on its host (collective: all ranks
    // get here)
    const bool onDevice = st.Ok() && globalResult.solvedOn != "host";
    const bool allOnDevice = communicator->AllAgree(onDevice);
    if (onDevice && !allOnDevice)
    {
      st = SolveDiffusion(global, source, DiffusionOptions(), globalResult);
      globalResult.deviceNote = "another rank did not solve on its device: every rank solved on the host";
    }
    if (!st)
      return st;
    // this rank's stored layers (owned and ghosts)
    const std::size_t layer = problem.LayerPoints();
    diffusion = globalResult;
    diffusion.fluence.assign(n, 0.0f);
    diffusion.current.assign(3 * n, 0.0f);
    for (int k = 0; k < lat.nz; ++k)
      for (std::size_t q = 0; q < layer; ++q)
      {
        const std::size_t p = static_cast<std::size_t>(k) * layer + q;
        const std::size_t g = static_cast<std::size_t>(k + lat.kGlobal) * layer + q;
        diffusion.fluence[p] = globalResult.fluence[g];
        for (int c = 0; c < 3; ++c)
          diffusion.current[3 * p + c] = globalResult.current[3 * g + c];
      }
  }
  result.diffusionSolvedOn = diffusion.solvedOn;
  result.diffusionDeviceNote = diffusion.deviceNote;
  RadianceField diffusionRadiance;
  DiffusionRadiance(problem, diffusion, diffusionRadiance);
  if (options.bootstrap)
  {
    AddBootstrapCorrection(problem, diffusionRadiance, result.source, options.bootstrapQuadrature);
    result.bootstrapped = true;
  }
  if (!options.diffusionGuess)
  {
    // the bootstrap without a guess: the iteration starts from zero (the backend's guess is off)
    result.diffusionIterations = diffusion.iterations;
    result.diffusionSeconds = diffusion.seconds;
    return Status::Success();
  }
  result.mediaRadiance = std::move(diffusionRadiance);
  result.guessUsed = MediaGuess::Diffusion;
  result.guessNote.clear();
  result.diffusionIterations = diffusion.iterations;
  result.diffusionSeconds = diffusion.seconds;
  result.diffusionFluence = std::move(diffusion.fluence);
  return Status::Success();
}
} // namespace

Status ApplyMediaGuess(const Problem& problem, const InitialApproximationOptions& options,
                       InitialApproximationResult& result, Communicator* communicator,
                       Backend* device)
{
  const Clock::time_point t0 = Clock::now();
  const Status st = ApplyMediaGuessUntimed(problem, options, result, communicator, device);
  result.guessSeconds = Since(t0);
  return st;
}

namespace
{
// One FCCIteration run: RunFCCIteration's steps as named methods over the run's state
// (validate -> session -> acceleration -> [exchange, sweep, correct, reduce, record]* -> result).
// Every check that may fail on one rank only is made before the first collective call, and all
// ranks agree on the outcome, so that a failure on one rank cannot leave the others waiting in
// a halo exchange.
class IterationRun
{
public:
  IterationRun(Backend& backend, const Problem& problem, const RadianceField& source,
               RadianceField& radiance, const IterationOptions& options, IterationReport& report,
               Communicator* communicator, const ProgressFunction& progress)
    : B(backend)
    , P(problem)
    , Source(source)
    , Radiance(radiance)
    , O(options)
    , Report(report)
    , Comm(communicator)
    , Progress(progress)
    , Distributed(communicator && communicator->Size() > 1)
    , Lat(problem.lattice)
  {
  }

  Status Execute()
  {
    this->Report = IterationReport();
    Status st = this->Validate();
    this->T0 = Clock::now();
    if (st)
      st = this->CreateSession();
    this->Report.sessionSeconds = Since(this->T0);
    if (this->Distributed && !this->Comm->AllAgree(st.Ok()) && st)
    {
      return Status::Error(ErrorCode::CommunicationError,
        "FCCIteration failed on another rank (see that rank's message)");
    }
    if (!st)
      return st;
    if (this->O.acceleration != IterationAcceleration::Off && this->O.maxIterations > 0)
    {
      st = this->SetUpAcceleration();
      if (!st)
        return st;
    }
    this->SourceNonNegative = this->SourceHasNoNegative();
    if (this->Distributed && !this->Exchange(st))
      return st;
    st = this->Loop(st);
    if (this->Stopped)
      return st;
    if (this->Distributed)
    {
      // the ghost layers of the result are the neighbours' final values (a failure here is this
      // rank's alone: the caller agrees over the ranks, as after every stage)
      if (!this->Exchange(st) || !st)
        return st;
    }
    const Clock::time_point td = Clock::now();
    st = this->Session->Download(this->Radiance);
    this->Report.downloadSeconds = Since(td);
    this->Report.seconds = Since(this->T0);
    return st;
  }

private:
  // ---------------------------------------------------------------- set-up
  Status Validate() const
  {
    const IterationOptions& o = this->O;
    if (o.maxIterations < 0)
    {
      return Status::Error(ErrorCode::InvalidProperty,
        "NumberOfIterations is " + std::to_string(o.maxIterations) + ": it must be >= 0");
    }
    if (!(o.tolerance >= 0.0) || !std::isfinite(o.tolerance))
    {
      std::ostringstream s;
      s << "Tolerance is " << o.tolerance << ": it must be finite and >= 0";
      return Status::Error(ErrorCode::InvalidProperty, s.str());
    }
    if (o.haloExchangePeriod < 1)
    {
      return Status::Error(ErrorCode::InvalidProperty,
        "HaloExchangePeriod is " + std::to_string(o.haloExchangePeriod) + ": it must be >= 1");
    }
    if (!(o.timeLimit >= 0.0) || !std::isfinite(o.timeLimit))
    {
      std::ostringstream s;
      s << "TimeLimit is " << o.timeLimit << " s: it must be finite and >= 0 (0: no limit)";
      return Status::Error(ErrorCode::InvalidProperty, s.str());
    }
    if (o.residualInterval < 1)
    {
      return Status::Error(ErrorCode::InvalidProperty,
        "ResidualInterval is " + std::to_string(o.residualInterval) + ": it must be >= 1");
    }
    if (o.stoppingTest != StoppingTest::Global && o.stoppingTest != StoppingTest::Decades)
    {
      return Status::Error(ErrorCode::InvalidProperty,
        "StoppingTest is " + std::to_string(static_cast<int>(o.stoppingTest)) +
          ": it must be 0 (Global) or 1 (Decades)");
    }
    const MemoryEstimate need = EstimateMemory(
      this->P.StoredPoints(), this->P.grid.PointCount(), static_cast<int>(this->P.lights.size()));
    return CheckMemory(this->B, "FCCIteration", need.iteration);
  }

  // the backend's session, behind RTE_FAULT_INJECTION's decorator (rte/FaultInjection.h)
  Status CreateSession()
  {
    FaultInjection fault;
    Status st = FaultInjectionFromEnvironment(fault);
    if (st)
      st = this->B.CreateIteration(this->P, this->Source, this->Radiance, this->O.quadrature, this->Session);
    if (st)
      this->Session = InjectFault(std::move(this->Session), fault, this->Distributed ? this->Comm->Rank() : 0);
    return st;
  }

  // The synthetic acceleration: the same decision on every rank, and every rank builds the
  // operator of the whole grid (gathered) and repeats the solve, as the diffusion guess does.
  Status SetUpAcceleration()
  {
    IterationReport& report = this->Report;
    const IterationOptions& options = this->O;
    const Clock::time_point ta = Clock::now();
    Status st = Status::Success();
    // on one rank, a GPU backend solves the correction in its own memory (SyntheticSolver);
    // distributed, the correction is solved on the host of every rank from the gathered change
    const bool deviceSide = !this->Distributed && this->B.Kind() != BackendKind::CPU &&
      this->Session->SyntheticSolver() != nullptr;
    const bool autoOnDevice = deviceSide && (this->B.Kind() != BackendKind::CUDA || kSyntheticAutoOnCuda);
    // the whole grid's points (every rank sees the same grid)
    const bool autoSize = this->P.grid.PointCount() <= kSyntheticAutoMaxPoints;
    bool want = options.acceleration == IterationAcceleration::Synthetic ||
      (autoSize && (this->B.Kind() == BackendKind::CPU || autoOnDevice));
    if (this->Distributed)
      want = this->Comm->AllAgree(want);
    if (!want && !autoSize)
    {
      report.accelerationNote = "Auto: off, the grid has " + std::to_string(this->P.grid.PointCount()) +
        " points, more than " + std::to_string(kSyntheticAutoMaxPoints) +
        " (kSyntheticAutoMaxPoints: on larger grids the correction's set-up and the safeguard's"
        " late turn-off cost more than the sweeps it saves, BENCHMARKS.md); choose Acceleration ="
        " Diffusion synthetic to force it";
    }
    else if (!want && deviceSide)
    {
      report.accelerationNote = "Auto: off on " + this->B.Description() +
        " (the device-side correction runs and converges there, but its set-up on the host costs"
        " more than the sweeps it saves: kSyntheticAutoOnCuda; choose Acceleration ="
        " Diffusion synthetic to use it)";
    }
    else if (!want)
    {
      report.accelerationNote = "Auto: off on " + this->B.Description() +
        (this->Distributed ? " slabs" : "") +
        " (the correction is solved on the host and reads the scalar moment back and writes the"
        " correction every sweep, layer by layer; choose Acceleration = Diffusion synthetic to"
        " force it)";
    }
    else
    {
      Problem gathered;
      const Problem* whole = &this->P;
      if (this->Distributed)
      {
        st = GatherWholeProblem(this->P, *this->Comm, nullptr, gathered, nullptr);
        whole = &gathered;
      }
      // the operator, its multigrid and the solve's vectors live on the host: about
      // kSyntheticBytesPerPoint per point of the whole grid, on every rank
      bool fits = true;
      if (st)
      {
        const Status mem = CheckHostMemory("the synthetic acceleration (Acceleration)",
          kSyntheticBytesPerPoint * whole->StoredPoints());
        if (!mem && mem.code == ErrorCode::OutOfMemory &&
            options.acceleration == IterationAcceleration::Auto)
        {
          fits = false;
          report.accelerationNote = "Auto: off, " + mem.message;
        }
        else
          st = mem;
      }
      if (this->Distributed)
        fits = this->Comm->AllAgree(fits);
      if (!fits && report.accelerationNote.empty())
        report.accelerationNote = "Auto: off, another rank lacks the host memory for the synthetic acceleration";
      if (st && fits)
        st = SyntheticAcceleration::Create(*whole, options.quadrature, 0, this->Accel);
      if (this->Distributed && !this->Comm->AllAgree(st.Ok()) && st)
        st = Status::Error(ErrorCode::CommunicationError,
          "the synthetic acceleration failed on another rank (see that rank's message)");
      if (!st)
        return st;
    }
    this->ChooseAuto();
    this->UseDeviceSolve(deviceSide);
    report.accelerationSeconds += Since(ta);
    return Status::Success();
  }

  // What Auto keeps of the operator built, and the note that says why
  void ChooseAuto()
  {
    IterationReport& report = this->Report;
    const IterationOptions& options = this->O;
    if (this->Accel)
    {
      SyntheticAcceleration& accel = *this->Accel;
      report.acceleratedFraction = accel.ActiveFraction();
      std::ostringstream note;
      note.precision(3);
      note << 100.0 * accel.ActiveFraction() << " % of the medium's points are thick and scattering"
           << " enough for the correction (opacity x albedo x (1 - g) >= " << kSyntheticMinScatteringOpacity
           << ", |g| <= " << kSyntheticMaxAnisotropy << " or forward scattering with opacity x (1 - albedo) >= "
           << kSyntheticMinAbsorptionForward << "), " << 100.0 * accel.SlowFraction() << " % also slow for plain sweeps (opacity x (1 - albedo) <= "
           << kSyntheticMaxAbsorptionOpacity << ")";
      if (options.acceleration == IterationAcceleration::Auto &&
          accel.SlowFraction() < kSyntheticMinActiveFraction)
      {
        report.accelerationNote = "Auto: off, " + note.str();
        this->Accel.reset();
      }
      else if (accel.ActivePoints() == 0)
      {
        report.accelerationNote = "no point gets the correction: " + note.str();
        this->Accel.reset();
      }
      else
      {
        report.acceleration = IterationAcceleration::Synthetic;
        report.accelerationNote = (options.acceleration == IterationAcceleration::Auto ? "Auto: on, " : "") + note.str();
      }
    }
  }

  // The device-side solve: the operator uploaded next to the radiance (one-rank GPU backends);
  // when it cannot be set up, Auto turns the acceleration off and Diffusion synthetic solves on
  // the host
  void UseDeviceSolve(bool deviceSide)
  {
    IterationReport& report = this->Report;
    const IterationOptions& options = this->O;
    if (this->Accel && deviceSide)
    {
      const SyntheticOperator* op = nullptr;
      Status sd = this->Accel->DeviceOperator(op);
      if (sd)
        sd = CheckMemory(this->B, "the synthetic acceleration (Acceleration)", op->DeviceBytes());
      if (sd)
        sd = this->Session->SyntheticSolver()->Upload(*op);
      if (sd)
      {
        this->Synthetic = this->Session->SyntheticSolver();
        this->Accel->ReleaseDeviceArrays(); // the device holds them now
        report.accelerationNote += "; solved on the device";
      }
      else if (options.acceleration == IterationAcceleration::Auto)
      {
        report.acceleration = IterationAcceleration::Off;
        report.accelerationNote = "Auto: off, the device-side correction could not be set up: " + sd.message;
        this->Accel.reset();
      }
      else
        report.accelerationNote += "; solved on the host (the device-side solve could not be set up: " +
          sd.message + ")";
    }
    else if (this->Accel)
      report.accelerationNote += "; solved on the host";
  }

  // the correction cuts at 0 unless the source has negative values (the bootstrap's; see
  // rte::CorrectedRadiance): the same choice on every rank
  bool SourceHasNoNegative()
  {
    if (!this->Accel)
      return true;
    bool nonNegative = true;
    for (float v : this->Source.data)
      if (v < 0.0f)
      {
        nonNegative = false;
        break;
      }
    if (this->Distributed)
      nonNegative = this->Comm->AllAgree(nonNegative);
    return nonNegative;
  }

  // ---------------------------------------------------------------- the steps of an iteration
  // One correction after a sweep: r = the sweep's mean change on the owned points, gathered over
  // the ranks (with every rank's failure flag), c = A^-1 r - r added to every direction.
  Status Accelerate(bool failedHere)
  {
    IterationReport& report = this->Report;
    const Clock::time_point ta = Clock::now();
    if (this->Synthetic)
    {
      // one rank: the mean change, the solve and the correction stay on the device
      if (failedHere)
        return Status::Error(ErrorCode::BackendError, "a sweep failed");
      int cg = 0;
      const Status s = this->Accel->CorrectOn(*this->Synthetic, this->SourceNonNegative, &cg);
      this->HaveMeanBefore = true;
      ++report.accelerationSolves;
      report.accelerationCgIterations += cg;
      report.accelerationSeconds += Since(ta);
      return s;
    }
    const std::size_t layer = this->P.LayerPoints();
    const std::size_t all = this->Accel->Points();
    Status s = failedHere ? Status::Error(ErrorCode::BackendError, "a sweep failed") : Status::Success();
    if (s)
      s = this->Session->MeanRadiance(this->MeanAfter);
    // one rank owns every point: each value is written below, so no zeroing first
    if (this->Distributed)
      this->MeanChange.assign(all + 1, 0.0);
    else
      this->MeanChange.resize(all + 1);
    if (s)
      for (int k = this->Lat.kBegin; k < this->Lat.kEnd; ++k)
        for (std::size_t q = 0; q < layer; ++q)
        {
          const std::size_t p = static_cast<std::size_t>(k) * layer + q;
          this->MeanChange[static_cast<std::size_t>(k + this->Lat.kGlobal) * layer + q] =
            static_cast<double>(this->MeanAfter[p]) - this->MeanBefore[p];
        }
    this->MeanChange[all] = s ? 0.0 : 1.0;
    if (this->Distributed)
    {
      const Clock::time_point tc = Clock::now();
      if (!this->Comm->AllReduceSum(this->MeanChange.data(), static_cast<int>(this->MeanChange.size())))
        return Status::Error(ErrorCode::CommunicationError, "the acceleration's gather failed");
      report.communicationSeconds += Since(tc);
    }
    if (this->MeanChange[all] > 0.0)
      return s ? Status::Error(ErrorCode::CommunicationError,
                   "FCCIteration failed on another rank (see that rank's message)")
               : s;
    this->MeanChange.resize(all);
    int cg = 0;
    s = this->Accel->Correct(this->MeanChange, this->CorrectionGlobal, &cg);
    if (!s)
      return s; // the same outcome on every rank: the same data
    // the stored layers' part of the correction (on one rank: all of it, as it is)
    const std::vector<float>* stored = &this->CorrectionGlobal;
    if (this->Distributed || this->P.StoredPoints() != all)
    {
      this->CorrectionStored.assign(this->P.StoredPoints(), 0.0f);
      for (int k = 0; k < this->Lat.nz; ++k)
        for (std::size_t q = 0; q < layer; ++q)
          this->CorrectionStored[static_cast<std::size_t>(k) * layer + q] =
            this->CorrectionGlobal[static_cast<std::size_t>(k + this->Lat.kGlobal) * layer + q];
      stored = &this->CorrectionStored;
    }
    s = this->Session->AddIsotropic(*stored, this->SourceNonNegative);
    // the mean the next sweep starts from, when it is the next one accelerated
    this->MeanBefore.swap(this->MeanAfter);
    for (std::size_t p = 0; p < this->MeanBefore.size(); ++p)
      this->MeanBefore[p] += (*stored)[p];
    this->HaveMeanBefore = true;
    ++report.accelerationSolves;
    report.accelerationCgIterations += cg;
    report.accelerationSeconds += Since(ta);
    return s;
  }

  // One halo exchange. A rank whose session has failed (`st` already failed, or a ReadLayer /
  // WriteLayer here) still takes part, sending zeros of the right size, so that no neighbour
  // waits for it; the failure reaches every rank through the next residual reduction, and only
  // a failed exchange itself (the communicator's) returns false at once.
  bool Exchange(Status& st)
  {
    const Clock::time_point tc = Clock::now();
    const bool hasLower = this->Lat.kBegin > 0;
    const bool hasUpper = this->Lat.kEnd < this->Lat.nz;
    const bool owns = this->Lat.kEnd > this->Lat.kBegin;
    const std::size_t haloValues = this->P.LayerPoints() * RTE_NUM_DIRS;
    auto read = [&](int layer, std::vector<float>& out) {
      if (st)
        st = this->Session->ReadLayer(layer, out);
      if (!st || out.size() != haloValues)
      {
        if (st)
          st = Status::Error(ErrorCode::BackendError, "ReadLayer returned " + std::to_string(out.size()) +
                " values for a layer of " + std::to_string(haloValues));
        out.assign(haloValues, 0.0f);
      }
    };
    if (owns && hasLower)
      read(this->Lat.kBegin, this->ToLower);
    if (owns && hasUpper)
      read(this->Lat.kEnd - 1, this->ToUpper);
    if (!this->Comm->ExchangeLayers(this->ToLower, this->ToUpper, this->FromLower, this->FromUpper,
          owns && hasLower, owns && hasUpper))
    {
      st = Status::Error(ErrorCode::CommunicationError, "the halo exchange failed");
      return false;
    }
    if (st && owns && hasLower)
      st = this->Session->WriteLayer(this->Lat.kBegin - 1, this->FromLower);
    if (st && owns && hasUpper)
      st = this->Session->WriteLayer(this->Lat.kEnd, this->FromUpper);
    this->Report.communicationSeconds += Since(tc);
    return true;
  }

  // The contraction rate and the iteration-error estimate of a new residual record: plain sweeps
  // from the previous residual; accelerated ones over the last 3 residuals (their per-sweep
  // ratio oscillates, e.g. 0.55 0.46 0.69 at albedo 0.99 on 40^3, while its 3-sweep mean holds
  // within a few %).
  void EstimateError(ConvergenceRecord& rec)
  {
    const std::vector<ConvergenceRecord>& history = this->Report.history;
    const std::size_t window = rec.accelerated ? 3 : 1;
    const double settled = rec.accelerated ? 0.05 : 0.01;
    if (history.size() < window)
      return;
    const ConvergenceRecord& prev = history[history.size() - window];
    const int gap = rec.iteration - prev.iteration;
    if (prev.change > 0.0 && rec.change > 0.0 && gap > 0)
    {
      const double rho = std::pow(rec.change / prev.change, 1.0 / gap);
      // only once the rate has settled (within 1% of the previous one, 5% accelerated): before
      // that the iteration is still carrying light across the grid and the rate says nothing
      if (rho < 1.0 && this->LastRho > 0.0 && std::fabs(rho - this->LastRho) <= settled * rho)
        rec.iterationError = rec.residual * rho / (1.0 - rho);
      this->LastRho = rho;
    }
  }

  // The safeguard (Acceleration.h, kSyntheticDivergenceGrowth): the pair sums of the accelerated
  // changes growing at two consecutive residuals turn the correction off; from the global sums,
  // so every rank decides alike.
  void Safeguard(int it)
  {
    IterationReport& report = this->Report;
    const std::size_t m = report.history.size();
    auto pair = [&](std::size_t i) { return report.history[i].change + report.history[i - 1].change; };
    bool growing = m >= 6;
    for (std::size_t i = m - 1; growing && i + 2 >= m; --i)
      growing = report.history[i].accelerated && report.history[i - 3].accelerated &&
        pair(i) > kSyntheticDivergenceGrowth * pair(i - 2);
    if (growing)
    {
      this->Accel.reset();
      this->Synthetic = nullptr;
      report.accelerationTurnedOffAt = it;
      report.accelerationNote += "; turned off at iteration " + std::to_string(it) +
        ": the corrected iteration's change grew (unstable on this medium); plain sweeps go on";
    }
  }

  // ---------------------------------------------------------------- the loop
  enum class LoopStep
  {
    Continue, // sweep on
    Break,    // the run ends normally (converged, zero solution, time limit)
    Return    // the run ends with the status `exit`
  };

  // The sweep of iteration `it`, with the synthetic correction around it where it applies
  // (a failed sweep is carried in `st`); false when the run must end here with `exit`.
  bool SweepWithAcceleration(int it, bool wantResidual, ResidualNorms& norms,
                             ConvergenceRecord& rec, Status& st, Status& exit)
  {
    IterationReport& report = this->Report;
    const IterationOptions& options = this->O;
    // accelerated: every sweep on one rank, the last sweep before each halo exchange on slabs
    // (and only while the residual is above the float precision floor of the correction,
    // kSyntheticResidualFloor: below it plain sweeps go on)
    const bool accelerateHere = this->Accel && (!this->Distributed || it % options.haloExchangePeriod == 0) &&
      (report.history.empty() || report.history.back().residual > kSyntheticResidualFloor);
    if (st && accelerateHere && !this->HaveMeanBefore)
    {
      const Clock::time_point ta = Clock::now();
      st = this->Synthetic ? this->Synthetic->Snapshot() : this->Session->MeanRadiance(this->MeanBefore);
      report.accelerationSeconds += Since(ta);
    }
    if (st)
      st = this->Session->Iterate(1, wantResidual ? &norms : nullptr);
    this->HaveMeanBefore = false;
    if (accelerateHere)
    {
      const Status sa = this->Accelerate(!st.Ok());
      if (!sa && st && this->Synthetic)
      {
        // the device-side correction failed (one rank): the radiance is the sweep's (the
        // correction is added last), so plain sweeps go on, and the note says why
        this->Accel.reset();
        this->Synthetic = nullptr;
        report.accelerationTurnedOffAt = it;
        report.accelerationNote += "; the device-side correction failed at iteration " +
          std::to_string(it) + " (" + sa.message + "): turned off, plain sweeps go on";
      }
      else if (!sa)
      {
        report.reason = StopReason::Failed;
        exit = this->Stop(st ? sa : st); // every rank leaves here; a rank whose sweep failed says why
        return false;
      }
      else
        rec.accelerated = true;
    }
    return true;
  }

  // The reduction at iteration `it` and the stopping tests; `rec` goes into the history.
  LoopStep ReduceAndTest(int it, const ResidualNorms& norms, ConvergenceRecord& rec,
                         bool abortHere, bool failedHere, bool outOfTime, const Status& st,
                         Status& exit)
  {
    IterationReport& report = this->Report;
    const IterationOptions& options = this->O;
    // One reduction carries the residual norms, the abort flag, the failure flag and the time
    // flag, so that every rank stops at the same iteration.
    double sums[5] = { norms.change, norms.magnitude, abortHere ? 1.0 : 0.0, failedHere ? 1.0 : 0.0,
      outOfTime ? 1.0 : 0.0 };
    if (this->Distributed)
    {
      const Clock::time_point tc = Clock::now();
      if (!this->Comm->AllReduceSum(sums, 5))
      {
        exit = this->Stop(Status::Error(ErrorCode::CommunicationError, "the residual reduction failed"));
        return LoopStep::Return;
      }
      report.communicationSeconds += Since(tc);
    }
    if (sums[3] > 0.0)
    {
      report.reason = StopReason::Failed;
      report.seconds = Since(this->T0);
      exit = !st ? this->Stop(st)
                 : this->Stop(Status::Error(ErrorCode::CommunicationError, "FCCIteration failed on another rank at "
                     "iteration " + std::to_string(it) + " (see that rank's message)"));
      return LoopStep::Return;
    }
    if (sums[2] > 0.0)
    {
      report.reason = StopReason::Aborted;
      report.seconds = Since(this->T0);
      exit = this->Stop(Status::Error(ErrorCode::Aborted, "FCCIteration aborted at iteration " +
          std::to_string(it)));
      return LoopStep::Return;
    }
    rec.change = sums[0];
    rec.mediaFluenceSum = RTE_DIR_WEIGHT * sums[1];
    rec.residual = sums[1] > 0.0 ? sums[0] / sums[1] : 0.0;
    rec.seconds = Since(this->T0);
    this->EstimateError(rec);
    report.history.push_back(rec);
    report.residual = rec.residual;
    if (this->Accel && rec.accelerated)
      this->Safeguard(it);
    if (sums[1] == 0.0)
    {
      report.reason = StopReason::ZeroSolution;
      return LoopStep::Break;
    }
    if (options.tolerance > 0.0 && rec.residual <= options.tolerance)
    {
      bool converged = true;
      if (options.stoppingTest == StoppingTest::Decades)
      {
        // collective: every rank sees the same global residual, so all get here together
        const Clock::time_point tdc = Clock::now();
        const Status sd = this->CheckDecades(it, report.history.back(), converged);
        report.decadeSeconds += Since(tdc);
        if (!sd)
        {
          report.reason = StopReason::Failed;
          report.seconds = Since(this->T0);
          exit = this->Stop(sd);
          return LoopStep::Return;
        }
      }
      if (converged)
      {
        report.reason = StopReason::Converged;
        return LoopStep::Break;
      }
    }
    if (sums[4] > 0.0)
    {
      report.reason = StopReason::TimeLimit;
      return LoopStep::Break;
    }
    return LoopStep::Continue;
  }

  // Sweeps until a stop; `Stopped` is set when the run ends with an error or an abort (no
  // download then), and `st` carries a failure of this rank that the others learn of at the
  // next reduction.
  Status Loop(Status st)
  {
    IterationReport& report = this->Report;
    const IterationOptions& options = this->O;
    report.stoppingTest = options.stoppingTest;
    for (int it = 1; it <= options.maxIterations; ++it)
    {
      ConvergenceRecord rec;
      rec.iteration = it;
      if (this->Distributed && it > 1 && (it - 1) % options.haloExchangePeriod == 0)
      {
        if (!this->Exchange(st))
          return this->Stop(st);
        rec.exchanged = true;
      }
      // Distributed, the residual (a global reduction, a synchronisation of every rank) is taken
      // only at the iterations that exchange halos anyway, so that K > 1 saves communication.
      const int interval = this->Distributed ? std::max(options.residualInterval, options.haloExchangePeriod)
                                             : options.residualInterval;
      const bool wantResidual = (it % interval == 0) || it == options.maxIterations;
      ResidualNorms norms;
      Status exit;
      if (!this->SweepWithAcceleration(it, wantResidual, norms, rec, st, exit))
        return exit;
      // A failed sweep or exchange is carried to the next residual reduction (at most
      // max(ResidualInterval, HaloExchangePeriod) - 1 sweeps later; until then the other ranks
      // sweep on and this one only takes part in the exchanges).
      const bool failedHere = !st.Ok();
      const bool outOfTime = options.timeLimit > 0.0 && Since(this->T0) >= options.timeLimit;
      report.iterations = it;
      const bool abortHere = !failedHere && this->Progress &&
        !this->Progress(static_cast<double>(it) / options.maxIterations);
      if (!wantResidual)
        continue;
      const LoopStep step =
        this->ReduceAndTest(it, norms, rec, abortHere, failedHere, outOfTime, st, exit);
      if (step == LoopStep::Return)
        return exit;
      if (step == LoopStep::Break)
        break;
    }
    return st;
  }

  Status Stop(const Status& st)
  {
    this->Stopped = true;
    return st;
  }

  // StoppingTest Decades, once the global test has passed: the per-decade residual between the
  // mean radiance now and the snapshot taken at the previous check (the first check only takes
  // the snapshot). The first measurement comes one sweep after the snapshot (cheap when the far
  // field is already converged); after a failed one, every max(ResidualInterval, 5) sweeps.
  Status CheckDecades(int it, ConvergenceRecord& rec, bool& converged)
  {
    converged = false;
    IterationReport& report = this->Report;
    if (this->HaveDecadeSnapshot && it - this->DecadeSnapshotIteration < this->DecadeGap)
    {
      return Status::Success(); // too soon after the snapshot: keep sweeping
    }
    const std::size_t layer = static_cast<std::size_t>(this->Lat.nx) * this->Lat.ny;
    const std::size_t begin = static_cast<std::size_t>(this->Lat.kBegin) * layer;
    const std::size_t end = static_cast<std::size_t>(this->Lat.kEnd) * layer;
    const bool measure = this->HaveDecadeSnapshot;
    DecadeSums sums;
    // the session's sums (on the device where the backend can), and its snapshot for the next
    const Status st = this->Session->AccumulateDecadeSums(begin, end, measure, sums);
    // one reduction: the bins and the failure flag
    std::vector<double> buffer(2 * DecadeSums::kBins + 1, 0.0);
    std::copy(sums.change, sums.change + DecadeSums::kBins, buffer.begin());
    std::copy(sums.magnitude, sums.magnitude + DecadeSums::kBins, buffer.begin() + DecadeSums::kBins);
    buffer.back() = st ? 0.0 : 1.0;
    if (this->Distributed)
    {
      const Clock::time_point tc = Clock::now();
      if (!this->Comm->AllReduceSum(buffer.data(), static_cast<int>(buffer.size())))
        return Status::Error(ErrorCode::CommunicationError, "the per-decade residual reduction failed");
      report.communicationSeconds += Since(tc);
    }
    if (buffer.back() > 0.0)
    {
      return st ? Status::Error(ErrorCode::CommunicationError,
                    "the per-decade residual failed on another rank at iteration " + std::to_string(it))
                : st;
    }
    if (measure)
    {
      std::copy(buffer.begin(), buffer.begin() + DecadeSums::kBins, sums.change);
      std::copy(buffer.begin() + DecadeSums::kBins, buffer.end() - 1, sums.magnitude);
      const double r = DecadeResidual(sums, kStoppingDecades, it - this->DecadeSnapshotIteration);
      rec.decadeResidual = r;
      report.decadeResidual = r;
      ++report.decadeChecks;
      converged = r <= this->O.tolerance;
      this->DecadeGap = std::max(this->O.residualInterval, 5);
    }
    this->HaveDecadeSnapshot = true;
    this->DecadeSnapshotIteration = it;
    return Status::Success();
  }

  Backend& B;
  const Problem& P;
  const RadianceField& Source;
  RadianceField& Radiance;
  const IterationOptions& O;
  IterationReport& Report;
  Communicator* Comm;
  const ProgressFunction& Progress;
  const bool Distributed;
  const RteLattice& Lat;
  Clock::time_point T0;
  std::unique_ptr<IterationSession> Session;
  bool Stopped = false;
  // the synthetic acceleration
  std::unique_ptr<SyntheticAcceleration> Accel;
  SyntheticDevice* Synthetic = nullptr; // the session's device-side solve, when it is used
  bool SourceNonNegative = true;
  bool HaveMeanBefore = false;
  std::vector<float> MeanBefore, MeanAfter, CorrectionStored, CorrectionGlobal;
  std::vector<double> MeanChange;
  double LastRho = -1.0; // the contraction rate seen at the previous residual
  // StoppingTest Decades: whether the session holds the mean radiance of a check (its
  // snapshot), that check's iteration, and the sweeps to wait before the next measurement
  bool HaveDecadeSnapshot = false;
  int DecadeSnapshotIteration = 0;
  int DecadeGap = 1;
  // halo buffers
  std::vector<float> ToLower, ToUpper, FromLower, FromUpper;
};
} // namespace

static Status RunFCCIterationUnguarded(Backend& backend, const Problem& problem, const RadianceField& source,
                       RadianceField& radiance, const IterationOptions& options,
                       IterationReport& report, Communicator* communicator,
                       const ProgressFunction& progress)
{
  IterationRun run(backend, problem, source, radiance, options, report, communicator, progress);
  return run.Execute();
}

std::vector<float> MediaFluence(const Problem& problem, const RadianceField& radiance,
                                InScatterQuadrature quadrature)
{
  const RteLattice lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  std::vector<float> out(n, 0.0f);
  float incoming[RTE_NUM_DIRS], outgoing[RTE_NUM_DIRS], stepLength[3];
  rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
  const int rule = InScatterRule(quadrature);
  for (int k = 0; k < lat.nz; ++k)
  {
    for (int j = 0; j < lat.ny; ++j)
    {
      for (int i = 0; i < lat.nx; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
        rteGatherIncoming(radiance.data.data(), lat, i, j, k, incoming);
        for (int d = 0; d < RTE_NUM_DIRS; ++d)
        {
          outgoing[d] = radiance.data[d * n + p];
        }
        float alpha[3], weight[3];
        rtePlaneOpacities(problem.extinction[p], stepLength, alpha);
        rteInScatterWeights(rule, alpha, weight);
        out[p] = rteMediaFluencePoint(incoming, outgoing, weight);
      }
    }
  }
  return out;
}

std::vector<float> OutputMediaFluence(const Problem& problem, const RadianceField& radiance,
                                      int iterations, const std::vector<float>* diffusionFluence,
                                      const std::vector<float>* nearLightFluence,
                                      InScatterQuadrature quadrature)
{
  std::vector<float> out;
  if (iterations == 0 && diffusionFluence && diffusionFluence->size() == problem.StoredPoints() &&
      !diffusionFluence->empty())
    out = *diffusionFluence;
  else
    out = MediaFluence(problem, radiance, quadrature);
  if (nearLightFluence && nearLightFluence->size() == out.size())
    for (std::size_t p = 0; p < out.size(); ++p)
      out[p] += (*nearLightFluence)[p];
  return out;
}

double MediaAbsorbedPower(const Problem& problem, const std::vector<float>& mediaFluence)
{
  const RteLattice& lat = problem.lattice;
  const std::size_t layer = problem.LayerPoints();
  const double volume = static_cast<double>(lat.sx) * lat.sy * lat.sz;
  double sum = 0.0;
  for (std::size_t p = static_cast<std::size_t>(lat.kBegin) * layer;
       p < static_cast<std::size_t>(lat.kEnd) * layer && p < mediaFluence.size(); ++p)
    sum += (1.0 - problem.albedo[p]) * problem.extinction[p] * mediaFluence[p] * volume;
  return sum * problem.powerScale;
}

EnergyBalance ComputeEnergyBalance(const Problem& problem, const std::vector<float>& opticalDepth,
                                   const RadianceField& source, const RadianceField& radiance,
                                   InScatterQuadrature quadrature)
{
  EnergyBalance b;
  const RteLattice lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  const float volume = lat.sx * lat.sy * lat.sz;
  float stepLength[3];
  rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
  const std::vector<double> collided = CollidedPowerAllLights(problem, opticalDepth);
  const std::vector<char> scatters = ScatteringCells(problem);
  // per owned layer on the host's threads, the layers' sums added in layer order (the same bits
  // for any thread count)
  struct LayerSums
  {
    double mediaAbsorbed = 0, mediaAbsorbedFromFluence = 0, mediaEscaped = 0, sourcePower = 0,
           directScattered = 0, directAbsorbed = 0, directCollided = 0;
  };
  const int owned = std::max(lat.kEnd - lat.kBegin, 0);
  std::vector<LayerSums> layers(static_cast<std::size_t>(owned));
  ThreadPool pool(ThreadPool::DefaultThreads(0));
  pool.ParallelFor(static_cast<std::size_t>(owned), 1, [&](std::size_t l0, std::size_t l1, int) {
    float incoming[RTE_NUM_DIRS], outgoing[RTE_NUM_DIRS], q[RTE_NUM_DIRS];
    for (std::size_t l = l0; l < l1; ++l)
    {
      LayerSums& t = layers[l];
      const int k = lat.kBegin + static_cast<int>(l);
      for (int j = 0; j < lat.ny; ++j)
      {
        for (int i = 0; i < lat.nx; ++i)
        {
          const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
          const float g = problem.uniformAnisotropy ? problem.anisotropy[0] : problem.anisotropy[p];
          float kappa[5];
          rtePhaseKernel(problem.phaseTable.data(), g, kappa);
          const int inflow = rteGatherIncoming(radiance.data.data(), lat, i, j, k, incoming);
          int outside = 0;
          for (int d = 0; d < RTE_NUM_DIRS; ++d)
          {
            outgoing[d] = radiance.data[d * n + p];
            q[d] = source.data[d * n + p];
            int ox, oy, oz;
            rteDirectionOffset(d, &ox, &oy, &oz);
            const int a = i + ox, bb = j + oy, c = k + oz;
            if (a < 0 || a >= lat.nx || bb < 0 || bb >= lat.ny || c < 0 || c >= lat.nz)
            {
              outside |= 1 << d;
            }
          }
          float alpha3[3], weight[3];
          rtePlaneOpacities(problem.extinction[p], stepLength, alpha3);
          rteInScatterWeights(InScatterRule(quadrature), alpha3, weight);
          float absorbed, escaped, sourcePower;
          rteMediaBalancePoint(incoming, outgoing, weight, q, inflow, outside, problem.extinction[p],
                               problem.albedo[p], kappa, stepLength, volume, &absorbed, &escaped,
                               &sourcePower);
          t.mediaAbsorbed += absorbed;
          t.mediaAbsorbedFromFluence += (1.0 - problem.albedo[p]) * problem.extinction[p] *
            rteMediaFluencePoint(incoming, outgoing, weight) * volume;
          t.mediaEscaped += escaped;
          t.sourcePower += sourcePower;
          // what the source hands to the media term (ScatteringCells)
          if (scatters[p])
            t.directScattered += problem.albedo[p] * collided[p];
          // the direct light's collisions in the cell (rte/Collided.h), of which 1 - a absorbed
          t.directAbsorbed += (1.0 - problem.albedo[p]) * collided[p];
          t.directCollided += collided[p];
        }
      }
    }
  });
  for (const LayerSums& t : layers)
  {
    b.mediaAbsorbed += t.mediaAbsorbed;
    b.mediaAbsorbedFromFluence += t.mediaAbsorbedFromFluence;
    b.mediaEscaped += t.mediaEscaped;
    b.sourcePower += t.sourcePower;
    b.directScattered += t.directScattered;
    b.directAbsorbed += t.directAbsorbed;
    b.directCollided += t.directCollided;
  }
  for (const RteLight& l : problem.lights)
  {
    b.emitted += 4.0 * M_PI * l.intensity;
  }
  const double s = problem.powerScale;
  b.emitted *= s;
  b.directAbsorbed *= s;
  b.directScattered *= s;
  b.sourcePower *= s;
  b.mediaAbsorbed *= s;
  b.mediaEscaped *= s;
  b.directCollided *= s;
  b.mediaAbsorbedFromFluence *= s;
  return b;
}

// ----------------------------------------------------------------- rendering
CameraSpec AutoCamera(const GridGeometry& grid, const double direction[3], const double viewUp[3],
                      double viewAngle, int width, int height)
{
  CameraSpec c;
  double lo[3], hi[3], center[3], radius2 = 0.0;
  for (int a = 0; a < 3; ++a)
  {
    lo[a] = grid.origin[a] - 0.5 * grid.spacing[a];
    hi[a] = grid.origin[a] + (grid.dims[a] - 0.5) * grid.spacing[a];
    center[a] = 0.5 * (lo[a] + hi[a]);
    radius2 += 0.25 * (hi[a] - lo[a]) * (hi[a] - lo[a]);
  }
  const double radius = std::sqrt(radius2);
  double len = std::sqrt(direction[0] * direction[0] + direction[1] * direction[1] +
    direction[2] * direction[2]);
  if (!(len > 0.0))
  {
    len = 1.0;
  }
  const double angle = viewAngle * M_PI / 180.0;
  const double distance = radius / std::sin(0.5 * angle);
  for (int a = 0; a < 3; ++a)
  {
    c.focalPoint[a] = center[a];
    c.position[a] = center[a] + direction[a] / len * distance;
    c.viewUp[a] = viewUp[a];
  }
  c.viewAngle = viewAngle;
  c.parallelScale = radius;
  c.width = width;
  c.height = height;
  return c;
}

Status MakeCamera(const Problem& problem, const CameraSpec& spec, RteCamera& cam)
{
  if (spec.width < 1 || spec.height < 1 || spec.width > 16384 || spec.height > 16384)
  {
    return Status::Error(ErrorCode::InvalidProperty,
      "ImageResolution is (" + std::to_string(spec.width) + ", " + std::to_string(spec.height) +
        "): each must be in [1, 16384]");
  }
  if (!spec.parallel && !(spec.viewAngle > 0.0 && spec.viewAngle < 180.0))
  {
    std::ostringstream s;
    s << "CameraViewAngle is " << spec.viewAngle << ": it must be in (0, 180) degrees";
    return Status::Error(ErrorCode::InvalidProperty, s.str());
  }
  if (spec.parallel && !(spec.parallelScale > 0.0 && std::isfinite(spec.parallelScale)))
  {
    std::ostringstream s;
    s << "CameraParallelScale is " << spec.parallelScale << ": it must be > 0";
    return Status::Error(ErrorCode::InvalidProperty, s.str());
  }
  double f[3], u[3];
  for (int a = 0; a < 3; ++a)
  {
    if (!std::isfinite(spec.position[a]) || !std::isfinite(spec.focalPoint[a]) ||
      !std::isfinite(spec.viewUp[a]))
    {
      return Status::Error(ErrorCode::InvalidProperty,
        "CameraPosition, CameraFocalPoint and CameraViewUp must be finite");
    }
    f[a] = spec.focalPoint[a] - spec.position[a];
    u[a] = spec.viewUp[a];
  }
  const double fl = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  if (!(fl > 0.0))
  {
    return Status::Error(ErrorCode::InvalidProperty,
      "CameraPosition equals CameraFocalPoint: the view direction is undefined");
  }
  for (double& x : f)
  {
    x /= fl;
  }
  double r[3] = { f[1] * u[2] - f[2] * u[1], f[2] * u[0] - f[0] * u[2],
    f[0] * u[1] - f[1] * u[0] };
  const double rl = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  if (!(rl > 1e-12))
  {
    return Status::Error(ErrorCode::InvalidProperty,
      "CameraViewUp is parallel to the view direction (or zero)");
  }
  for (double& x : r)
  {
    x /= rl;
  }
  const double up[3] = { r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2],
    r[0] * f[1] - r[1] * f[0] };
  const double L = problem.lengthScale;
  const auto& o = problem.grid.origin;
  cam.eye = rteVec3(static_cast<float>((spec.position[0] - o[0]) / L),
    static_cast<float>((spec.position[1] - o[1]) / L),
    static_cast<float>((spec.position[2] - o[2]) / L));
  cam.forward = rteVec3(static_cast<float>(f[0]), static_cast<float>(f[1]), static_cast<float>(f[2]));
  cam.right = rteVec3(static_cast<float>(r[0]), static_cast<float>(r[1]), static_cast<float>(r[2]));
  cam.up = rteVec3(static_cast<float>(up[0]), static_cast<float>(up[1]), static_cast<float>(up[2]));
  cam.tanHalfAngle = static_cast<float>(std::tan(0.5 * spec.viewAngle * M_PI / 180.0));
  cam.parallelScale = static_cast<float>(spec.parallelScale / L);
  cam.parallel = spec.parallel ? 1 : 0;
  cam.width = spec.width;
  cam.height = spec.height;
  return Status::Success();
}

static Status RunVolumeRenderUnguarded(Backend& backend, const Problem& problem, const RenderInputs& inputs,
                       const CameraSpec& spec, RenderImage& image,
                       const ProgressFunction& progress)
{
  if (!(inputs.step >= kMinMarchStep) || !std::isfinite(inputs.step))
  {
    std::ostringstream s;
    s << "SampleDistance is " << inputs.step << " grid steps: it must be finite and >= "
      << kMinMarchStep << " (1000 samples per voxel)";
    return Status::Error(ErrorCode::InvalidProperty, s.str());
  }
  RteCamera cam;
  Status st = MakeCamera(problem, spec, cam);
  if (!st)
  {
    return st;
  }
  const MemoryEstimate need = EstimateMemory(
    problem.StoredPoints(), problem.grid.PointCount(), static_cast<int>(problem.lights.size()));
  st = CheckMemory(backend, "VolumeRender",
    need.render + static_cast<std::size_t>(spec.width) * spec.height * 2 * sizeof(float) +
      (inputs.mediaRadiance ? problem.StoredPoints() * RTE_NUM_DIRS * sizeof(float) : 0));
  if (!st)
  {
    return st;
  }
  return backend.Render(problem, inputs, cam, image, progress);
}

std::vector<unsigned char> ToneMap(const RenderImage& image, double exposure, double gamma,
                                   double* exposureUsed)
{
  std::vector<unsigned char> rgb(3 * image.radiance.size(), 0);
  if (!(exposure > 0.0))
  {
    std::vector<float> v;
    for (float x : image.radiance)
    {
      if (x > 0.0f && std::isfinite(x))
      {
        v.push_back(x);
      }
    }
    exposure = 1.0;
    if (!v.empty())
    {
      std::size_t idx = static_cast<std::size_t>(0.995 * (v.size() - 1));
      std::nth_element(v.begin(), v.begin() + idx, v.end());
      if (v[idx] > 0.0f)
      {
        exposure = 1.0 / v[idx];
      }
    }
  }
  if (exposureUsed)
  {
    *exposureUsed = exposure;
  }
  const double inv = gamma > 0.0 ? 1.0 / gamma : 1.0;
  for (std::size_t i = 0; i < image.radiance.size(); ++i)
  {
    double x = std::pow(std::max(0.0, exposure * image.radiance[i]), inv);
    unsigned char c = static_cast<unsigned char>(std::lround(255.0 * std::min(1.0, x)));
    rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = c;
  }
  return rgb;
}

// The stages' entry points: an allocation that fails inside a stage (a backend's buffers, the
// render's image, the acceleration's vectors) is reported as OutOfMemory naming the stage
// instead of escaping as std::bad_alloc. A distributed FCCIteration is the exception: a rank
// that left the iteration's collective protocol half way would leave the others waiting, so
// there the exception still ends the process (as an MPI job expects of a failed rank).
Status RunInitialApproximation(Backend& backend, const Problem& problem,
                               const std::vector<float>& marchField,
                               const InitialApproximationOptions& options,
                               InitialApproximationResult& result,
                               const ProgressFunction& progress)
{
  try
  {
    return RunInitialApproximationUnguarded(backend, problem, marchField, options, result, progress);
  }
  catch (const std::bad_alloc&)
  {
    return Status::Error(ErrorCode::OutOfMemory,
      "InitialApproximation: an allocation failed (out of memory) on " + backend.Description());
  }
}

Status RunFCCIteration(Backend& backend, const Problem& problem, const RadianceField& source,
                       RadianceField& radiance, const IterationOptions& options,
                       IterationReport& report, Communicator* communicator,
                       const ProgressFunction& progress)
{
  if (communicator && communicator->Size() > 1)
  {
    return RunFCCIterationUnguarded(backend, problem, source, radiance, options, report, communicator,
      progress);
  }
  try
  {
    return RunFCCIterationUnguarded(backend, problem, source, radiance, options, report, communicator,
      progress);
  }
  catch (const std::bad_alloc&)
  {
    report.reason = StopReason::Failed;
    return Status::Error(ErrorCode::OutOfMemory,
      "FCCIteration: an allocation failed (out of memory) on " + backend.Description());
  }
}

Status RunVolumeRender(Backend& backend, const Problem& problem, const RenderInputs& inputs,
                       const CameraSpec& spec, RenderImage& image,
                       const ProgressFunction& progress)
{
  try
  {
    return RunVolumeRenderUnguarded(backend, problem, inputs, spec, image, progress);
  }
  catch (const std::bad_alloc&)
  {
    return Status::Error(ErrorCode::OutOfMemory, "VolumeRender: an allocation failed (out of memory) for a " +
      std::to_string(spec.width) + " x " + std::to_string(spec.height) + " image on " + backend.Description());
  }
}

} // namespace rte
