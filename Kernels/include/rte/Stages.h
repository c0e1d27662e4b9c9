// rte/Stages.h -- the three stages of the method, one entry point each (TTK style: inputs
// through the arguments, preconditions first, progress through one callback).
//
//   InitialApproximation : direct term, diffusion guess of the media term, source Q
//   FCCIteration         : Jacobi iteration of eq. 10 on the FCC lattice
//   VolumeRender         : ray casting with alpha blending towards the eye
#pragma once

#include "rte/Acceleration.h"
#include "rte/Backend.h"
#include "rte/Problem.h"
#include "rte/Status.h"

#include <string>
#include <vector>

namespace rte
{

// ----------------------------------------------------------------- distributed runs
// What the iteration needs from the ranks' communication layer. The VTK layer implements it
// over vtkMultiProcessController; a single rank needs none (pass nullptr).
class Communicator
{
public:
  virtual ~Communicator() = default;
  virtual int Rank() const = 0;
  virtual int Size() const = 0;
  // Sum `values` over all ranks, in place.
  virtual bool AllReduceSum(double* values, int count) = 0;
  // Logical AND of `ok` over all ranks (used so that all ranks fail together).
  virtual bool AllAgree(bool ok) = 0;
  // Send `toLower`/`toUpper` to the neighbouring slabs and receive theirs. A neighbour that
  // does not exist (rank 0's lower, the last rank's upper) is skipped: its buffer is untouched.
  virtual bool ExchangeLayers(const std::vector<float>& toLower, const std::vector<float>& toUpper,
                              std::vector<float>& fromLower, std::vector<float>& fromUpper,
                              bool hasLower, bool hasUpper) = 0;
};

// ----------------------------------------------------------------- InitialApproximation
// The field the direct term is ray marched through: (sigma_t, sigma_e) interleaved for every
// point of the whole grid (solver units). Built from the stored part of `problem`, which must
// then be the whole grid; distributed runs gather it from all slabs (see BuildMarchFieldLayers).
std::vector<float> BuildMarchField(const Problem& problem);
// (sigma_t, sigma_e) for the owned layers of `problem` only, to be gathered across ranks.
std::vector<float> BuildMarchFieldLayers(const Problem& problem);

Status RunInitialApproximation(Backend& backend, const Problem& problem,
                               const std::vector<float>& marchField,
                               const InitialApproximationOptions& options,
                               InitialApproximationResult& result,
                               const ProgressFunction& progress = ProgressFunction());

// Near-light scattering (InitialApproximationOptions::nearLightCells) of a slab of a distributed
// run, collective: every rank calls it after RunInitialApproximation (which applies it itself
// on a whole grid and leaves a slab to this call) and before ApplyMediaGuess; the near cells'
// power is summed over the ranks, so every rank marches the same virtual lights. No-op when the
// option is off, on a whole grid, or without a communicator of more than one rank.
Status ApplyNearLightScattering(Backend& backend, const Problem& problem,
                                const std::vector<float>& marchField,
                                const InitialApproximationOptions& options,
                                InitialApproximationResult& result, Communicator* communicator);

// The media guess of `options.guess` (and the bootstrap) from the result of the direct term:
// the numerical diffusion solve (rte/Diffusion.h) replaces the analytic guess. Called by
// RunInitialApproximation when `problem` stores the whole grid. A distributed run (a slab per
// rank) calls it after RunInitialApproximation has succeeded on every rank, on every rank,
// with the ranks' communicator: the medium and the source are gathered on every rank (8 bytes
// per grid point and field) and the solve is repeated there, so every rank gets the same
// solution. Without a communicator a slab keeps the analytic guess and guessNote says why.
// With `device`, the solve's conjugate gradients run on that backend's device where it has them
// (rte/Diffusion.h, SolveDiffusion); RunInitialApproximation passes its backend.
Status ApplyMediaGuess(const Problem& problem, const InitialApproximationOptions& options,
                       InitialApproximationResult& result, Communicator* communicator = nullptr,
                       Backend* device = nullptr);

// The direct light's collisions per stored point (rte/Collided.h), summed over the lights.
std::vector<double> CollidedPowerAllLights(const Problem& problem,
                                           const std::vector<float>& opticalDepth);
// The volumetric source Q from the direct light's collisions: each point's cell scatters
// albedo x its collided power (rte/Collided.h) of every light, shared among the 12 directions by
// the phase function from that light's direction (1/12 each when isotropic); Q_e is set so that
// the update injects exactly that share into direction e (rteSourceBeamPower, half steps at the
// boundary included). RunInitialApproximation calls it: the source hands exactly the scattered
// part of the direct light's collisions to the media term, near the light, in thick cells, and
// for a light on a lattice point, a cell corner, the boundary or outside.
// `scattered`, when given, receives albedo x the collided power per stored point (the source of
// the diffusion solve, rte/Diffusion.h).
// `device`: the backend whose device computes the face fluxes where it can (CollidedPower);
// `deviceNote`, when given and empty, receives the first light's note of a device failure.
void ComputeCollidedSource(const Problem& problem, const std::vector<float>& opticalDepth,
                           RadianceField& source, std::vector<double>* scattered = nullptr,
                           Backend* device = nullptr, std::string* deviceNote = nullptr);

// ----------------------------------------------------------------- FCCIteration
// When FCCIteration stops (IterationOptions::stoppingTest; FCCIteration's StoppingTest).
enum class StoppingTest
{
  // the relative L1 residual of the whole grid (||L_k - L_(k-1)||_1 / ||L_k||_1) <= tolerance:
  // dominated by the bright region around the light
  Global = 0,
  // also per decade of the media term: once the global test passes, the mean radiance's change
  // per sweep relative to its size must be <= tolerance in each of the kStoppingDecades decades
  // of magnitude below the brightest (DecadeResidual), so that the dim far field is converged
  // too (issue 13: the far shells were 15 % apart between two starting guesses)
  Decades = 1
};
const char* StoppingTestName(StoppingTest test);
constexpr int kStoppingDecades = RTE_STOPPING_DECADES;

// (DecadeSums: rte/Backend.h.) Add |after - before| and |after| of points [begin, end) to their
// bins (points with after <= 0 or not finite are skipped; rteDecadeBin, rte/DecadeBins.h).
void AccumulateDecades(const float* before, const float* after, std::size_t begin,
                       std::size_t end, DecadeSums& sums);
// The table rteDecadeBin compares against: 10^(b + DecadeSums::kLowestExponent), b = 0 .. kBins.
const double* DecadePowers();
// The largest change / magnitude / sweeps over the `decades` bins from the highest non-empty
// one down (empty bins skipped); 0 when every bin is empty.
double DecadeResidual(const DecadeSums& sums, int decades, int sweeps);

struct IterationOptions
{
  int maxIterations = 200;      // NumberOfIterations
  double tolerance = 1e-5;      // relative residual to stop at (0: run all iterations)
  int haloExchangePeriod = 1;   // K: exchange boundary layers every K iterations
  int residualInterval = 1;     // compute the residual every this many iterations
  InScatterQuadrature quadrature = InScatterQuadrature::ThickStep;
  // Diffusion synthetic acceleration (rte/Acceleration.h). Auto: on when at least 1% of the
  // medium is thick and scattering enough to gain from it (CPU; one-rank OpenCL/CUDA on the device).
  IterationAcceleration acceleration = IterationAcceleration::Auto;
  // TimeLimit: stop (with the solution so far, StopReason TimeLimit) at the first residual
  // after this many seconds of iterating; 0: no limit. On slabs any rank's clock stops all.
  double timeLimit = 0.0;
  // Global here (what the core's tests pin down); FCCIteration, rte_solve and
  // FilterDefaultOptions (rte/Pipeline.h) default to Decades
  StoppingTest stoppingTest = StoppingTest::Global;
};

enum class StopReason
{
  Converged,          // relative residual <= tolerance
  IterationLimit,     // NumberOfIterations reached
  ZeroSolution,       // no media radiance at all (nothing scatters)
  Aborted,            // the progress callback asked to stop
  Failed,             // a rank's sweep or exchange failed (every rank stops together)
  TimeLimit           // IterationOptions::timeLimit seconds passed (the solution so far)
};
const char* StopReasonName(StopReason reason);

struct ConvergenceRecord
{
  int iteration = 0;
  double residual = 0.0;      // ||L_k - L_(k-1)||_1 / ||L_k||_1 over the whole grid
  double change = 0.0;        // ||L_k - L_(k-1)||_1 (solver units)
  double seconds = 0.0;       // wall time since the iteration started
  double mediaFluenceSum = 0.0; // sum of w * L over the grid (solver units), a power proxy
  bool exchanged = false;     // halos were exchanged before this iteration
  // Estimated relative distance of this iterate from the converged solution (of the
  // discrete equations; not the discretisation error): residual * rho / (1 - rho), with
  // rho the observed contraction per iteration (the a-posteriori bound of a contraction with
  // that rate); -1 until rho has settled (changes by less than 1% between residuals) below 1.
  double iterationError = -1.0;
  bool accelerated = false;   // the synthetic acceleration corrected this iteration's result
  // StoppingTest Decades: the per-decade residual (DecadeResidual) measured at this iteration,
  // -1 where it was not measured (before the global test passed, or with the Global test)
  double decadeResidual = -1.0;
};

struct IterationReport
{
  int iterations = 0;
  double residual = 0.0;
  StopReason reason = StopReason::IterationLimit;
  double seconds = 0.0;
  double communicationSeconds = 0.0;
  std::vector<ConvergenceRecord> history;
  IterationAcceleration acceleration = IterationAcceleration::Off; // what ran (never Auto)
  std::string accelerationNote;       // what Auto decided and why
  double acceleratedFraction = 0.0;   // of the medium's points, those that get the correction
  int accelerationSolves = 0;         // corrections applied
  int accelerationCgIterations = 0;   // conjugate-gradient iterations over all corrections
  double accelerationSeconds = 0.0;   // set-up, solves and moment transfers (inside seconds)
  int accelerationTurnedOffAt = 0;    // the safeguard's iteration (0: it never intervened)
  StoppingTest stoppingTest = StoppingTest::Global; // the test that was applied
  double decadeResidual = -1.0;       // the last per-decade residual measured (-1: none)
  int decadeChecks = 0;               // how many times it was measured
  // Where `seconds` went besides the sweeps (wall seconds, all inside it): the backend's session
  // (its buffers and the upload of the medium, the source and the starting radiance), the
  // per-decade checks (the mean radiance read back and binned), and the download of the result.
  double sessionSeconds = 0.0;
  double decadeSeconds = 0.0;
  double downloadSeconds = 0.0;
};

// Iterate starting from `radiance` (the guess, stored points); on return `radiance` holds the
// result. `communicator` may be null (one rank).
Status RunFCCIteration(Backend& backend, const Problem& problem, const RadianceField& source,
                       RadianceField& radiance, const IterationOptions& options,
                       IterationReport& report, Communicator* communicator = nullptr,
                       const ProgressFunction& progress = ProgressFunction());

// Media fluence phi_m(p) = w sum_d M_d per stored point, M_d = w_d I_d + (1 - w_d) L_d the
// radiance the in-scattering of `quadrature` gathers (rteMediaFluencePoint; for the midpoint rule
// the mean of the incoming and outgoing radiance, a second-order estimate at p by the symmetry
// of the 12 directions).
std::vector<float> MediaFluence(const Problem& problem, const RadianceField& radiance,
                                InScatterQuadrature quadrature = InScatterQuadrature::ThickStep);

// The media fluence an output reports: the diffusion solve's own fluence `diffusionFluence`
// (InitialApproximationResult::diffusionFluence) when the media term is that solve's guess, not
// iterated (`iterations` == 0: MediaFluence of its P1 radiance would average each point with its
// upstream neighbours, a third low at the vacuum boundary and smoothed next to the light), else
// MediaFluence(problem, radiance). `diffusionFluence` may be null or empty (no diffusion solve).
// `nearLightFluence` (InitialApproximationResult::nearLightFluence; null or empty: none) is added.
std::vector<float> OutputMediaFluence(const Problem& problem, const RadianceField& radiance,
                                      int iterations, const std::vector<float>* diffusionFluence,
                                      const std::vector<float>* nearLightFluence = nullptr,
                                      InScatterQuadrature quadrature = InScatterQuadrature::ThickStep);
// sigma_a * mediaFluence * V summed over the owned points (world power units).
double MediaAbsorbedPower(const Problem& problem, const std::vector<float>& mediaFluence);

// ----------------------------------------------------------------- energy bookkeeping
struct EnergyBalance
{
  double emitted = 0.0;         // sum of light powers (world units)
  double directAbsorbed = 0.0;  // sigma_a phi_cell V of the direct light over the owned points
  double directScattered = 0.0; // albedo x the direct light's collisions (what the media term carries)
  double sourcePower = 0.0;     // the power the source Q injects per sweep (rteSourceBeamPower);
                                // equals directScattered unless bootstrapped (rte/Diffusion.h)
  double mediaAbsorbed = 0.0;   // discrete absorption of the media term (rteMediaBalancePoint)
  double mediaEscaped = 0.0;    // media radiance leaving through the boundary
  double directCollided = 0.0;  // sigma_t phi_cell V: what the direct light loses in the medium
  double mediaAbsorbedFromFluence = 0.0; // sigma_a phi_m V with phi_m the output MediaFluence
};
// Owned points only; sum over ranks for the whole grid.
EnergyBalance ComputeEnergyBalance(const Problem& problem, const std::vector<float>& opticalDepth,
                                   const RadianceField& source, const RadianceField& radiance,
                                   InScatterQuadrature quadrature = InScatterQuadrature::ThickStep);

// ----------------------------------------------------------------- VolumeRender
struct CameraSpec
{
  double position[3] = { 0, 0, 1 };   // world units
  double focalPoint[3] = { 0, 0, 0 };
  double viewUp[3] = { 0, 1, 0 };
  double viewAngle = 30.0;            // degrees (perspective)
  bool parallel = false;
  double parallelScale = 1.0;         // world units (parallel)
  int width = 512, height = 512;
};
// A camera looking at the centre of the grid from `direction`, fitting the grid's bounds.
CameraSpec AutoCamera(const GridGeometry& grid, const double direction[3], const double viewUp[3],
                      double viewAngle, int width, int height);
Status MakeCamera(const Problem& problem, const CameraSpec& spec, RteCamera& camera);

Status RunVolumeRender(Backend& backend, const Problem& problem, const RenderInputs& inputs,
                       const CameraSpec& camera, RenderImage& image,
                       const ProgressFunction& progress = ProgressFunction());

// 8-bit display colour of a radiance image: (exposure * L)^(1/gamma), clipped at 1 for display
// only (the float radiance is kept). exposure <= 0 picks one from the 99.5th percentile.
std::vector<unsigned char> ToneMap(const RenderImage& image, double exposure, double gamma,
                                   double* exposureUsed);

} // namespace rte
