// rte/Acceleration.h -- diffusion synthetic acceleration (DSA) of the FCC iteration (issue 14).
//
// The Jacobi iteration of eq. 10 moves light one lattice step per sweep and loses only
// (1 - albedo) per collision, so in thick, highly scattering media its slowest error modes are
// nearly isotropic and smooth, with a contraction close to 1 (649 sweeps at albedo 0.99 on 64^3).
// After a sweep, the isotropic part of the change r = mean_d (L_after - L_before) is the
// residual of those modes. On them the sweep acts as lambda(k) = 1 - A(k), with
//     A = sigma_L - div D_L grad           (per sweep, in lattice-index units)
// the lattice's OWN diffusion operator, derived from the plane-wave symbol of the update
// (second-order perturbation of its slowest eigenvalue about k = 0):
//     sigma_L = alpha (1 - a),
//     D_L = 2/3 { (1 - alpha)/2 + alpha a beta/2
//                 + [(1 - alpha) + alpha a beta] [(1 - alpha) + alpha a beta g] / (alpha a (1 - g)) },
// alpha the opacity of one lattice step, a the albedo, g the mean cosine of the discrete kernel
// (rte/PhaseTable.h keeps it equal to the Henyey-Greenstein g), beta = 1/2 for the midpoint
// quadrature and 1 for the upstream one. It is NOT the physical diffusion coefficient
// 1 / (3 sigma_t'): at sigma_t h = 5, a = 0.99 the lattice diffuses 12x further (squared
// diffusion length) than the medium does; an acceleration built on the physical operator
// stalls (the prototype: rate 0.9 late in the run). The operator is discretised on the
// 12 FCC neighbours, not on the 7-point stencil: the lattice directions never change the parity
// of i + j + k, so the grid holds two independent FCC sub-lattices, and a 7-point operator would
// treat their difference (a perfectly slow mode) as the roughest one and never correct it
// (measured: no gain for a point source, which lights one sub-lattice).
//
// The correction: the error left after the sweep is lambda / (1 - lambda) r on those modes, so
//     c = A^-1 r - r,   L_e += c   for every direction e.
// It is applied only in cells where the slow modes are diffusive and the current decays fast:
// alpha a (1 - g) >= 0.3 (kSyntheticMinScatteringOpacity; alpha a (1 - g) is the gap between the
// sweep's isotropic eigenvalue 1 - alpha (1 - a) and its first-harmonic one 1 - alpha + alpha a g).
// Elsewhere the isotropic change is not the only slow mode: in thin media, voids and absorbers
// the correction would slow the iteration down (measured: 165 instead of 96 sweeps at
// sigma_t h = 0.2), and in strongly forward-scattering cells (g = 0.9, 0.99) the current's modes
// are as slow as the isotropic one (plane-wave rate of the corrected sweep 0.974 / 0.9993 at
// sigma_t h = 5, a = 0.99, against 0.036 at g = 0) and the correction made the hard cases rise,
// go negative and, on 3 slabs at K = 4, diverge. Those cells get none (they are Dirichlet cells
// of A). A transport-corrected (similarity) iteration, g' = 0, would let it act there (issue 13).
// A direction the correction would make negative is cut at 0 unless the source has negative
// values (CorrectedRadiance says why).
// A is symmetric positive definite; it is solved loosely (one or three conjugate-gradient steps,
// Tolerance / MaxIterations below: the next sweep corrects what is left), preconditioned by an
// aggregation multigrid V-cycle that keeps the two sub-lattices apart on every level.
#pragma once

#include "rte/Backend.h"
#include "rte/Problem.h"
#include "rte/Status.h"
#include "rte/SyntheticKernels.h"

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace rte
{

// FCCIteration's Acceleration property.
enum class IterationAcceleration
{
  Off = 0,       // plain Jacobi sweeps (the paper's iteration)
  Synthetic = 1, // diffusion synthetic acceleration after every sweep (on slabs: after the
                 // last sweep before each halo exchange)
  Auto = 2       // Synthetic where it pays (see ChooseAcceleration), else Off
};
const char* IterationAccelerationName(IterationAcceleration a);

// The cells that get the correction: alpha a (1 - g) at or above this.
constexpr double kSyntheticMinScatteringOpacity = 0.3;
// ... and whose anisotropy is in the range where the correction is stable. Measured on
// homogeneous 16^3-20^3 cubes, sigma_t h = 1-100 (Kernels.Acceleration, docs/Acceleration.md):
// with backward scattering (g <= -0.1) the corrected iteration diverges (an odd-even mode grows,
// 1e38 after 50-250 sweeps, at albedo 0.95-1) or stalls; with forward scattering (g 0.1-0.5) it
// diverges in conservative media (albedo 1, sigma_t h >= 10) but converges at albedo <= 0.99
// (alpha (1 - a) >= 0.01). So: |g| <= kSyntheticMaxAnisotropy everywhere, and forward
// scattering beyond it only where alpha (1 - a) >= kSyntheticMinAbsorptionForward.
constexpr double kSyntheticMaxAnisotropy = 0.05;
constexpr double kSyntheticMinAbsorptionForward = 0.005;
// The safeguard for what these rules miss (heterogeneous media): when the pair sum of two
// consecutive accelerated changes (which cancels the odd-even swing) grows by more than this
// factor at two consecutive residuals, the correction is turned off for the rest of the run and
// the plain sweeps, which always converge, go on (the note says so).
constexpr double kSyntheticDivergenceGrowth = 1.05;
// Auto counts only the corrected points where the plain sweep is slow: its isotropic eigenvalue
// 1 - alpha (1 - a) at or above 0.8 (more than 10 sweeps per decade), i.e. alpha (1 - a) <= 0.2.
// Where the plain sweep is fast, a correction (about 1.5 sweeps' time at 64^3 here) does not pay:
// measured at sigma_t h = 1 on 64^3 (rte_accel_bench, BENCHMARKS.md): albedo 0.5 (alpha (1 - a)
// = 0.38) 3x slower accelerated, albedo 0.9 (0.076) 1.7x faster, 0.99 16x faster.
constexpr double kSyntheticMaxAbsorptionOpacity = 0.2;
// Auto turns the acceleration on when at least this fraction of the medium's points (sigma_t > 0)
// get the correction and are slow (above), on the CPU backend and on one-rank OpenCL / CUDA
// (solved on the device: SyntheticDevice); not on GPU slabs, where the correction is solved on
// the host and the radiance moves through it layer by layer per corrected sweep.
constexpr double kSyntheticMinActiveFraction = 0.01;
// Auto leaves the correction off on grids of more than this many points (128^3). Measured at
// albedo 0.99, sigma_t h = 1, tolerance 1e-5, CPU backend (2026-12-22, BENCHMARKS.md): on the
// development VM (2 threads) plain / accelerated time 1.3 at 64^3, 1.2 at 128^3, 0.8 at 192^3; on
// the GPU host's 16 cores 0.25 at 256^3. On 192^3 and 256^3 the correction shrinks for 16-20
// corrections, then grows and the safeguard turns it off (kSyntheticDivergenceGrowth), and the
// set-up on the host (4.9 s at 256^3 on the GPU host's one core, before it ran on the pool's
// threads; 0.51-0.77 s at 128^3 on the VM's 2 threads since) is 40-100 sweeps' time.
constexpr std::size_t kSyntheticAutoMaxPoints = std::size_t(128) * 128 * 128;
// Above this many points the correction's solve takes three CG steps instead of one
// (SyntheticAcceleration::MaxIterations says why).
constexpr std::size_t kSyntheticLargeGridPoints = std::size_t(128) * 128 * 128;
// Auto's device-side correction on CUDA: off. It has run on a GPU (an H200, 2026-12-22:
// Kernels.Acceleration.CUDA passes, the same iterations as the CPU backend), but it does not pay
// there: the operator and its multigrid are built on the host (the acceleration's time, nearly
// constant in the iteration count, so mostly that set-up, serial then: 0.06 s at 64^3, 0.55 s at
// 128^3, 4.9 s at 256^3; on the thread pool since: 0.037 / 0.228 / 2.06 s on the H200's 16
// cores, and the accelerated solve at 128^3 took 0.42 s against 0.072 s plain), against plain sweeps of 0.07 ms (128x128x64) to 1 ms (256^3) on the device;
// at albedo 0.99 on 64^3 the plain iteration reached the accelerated error in 0.3x its time
// (BENCHMARKS.md). Diffusion synthetic uses it on CUDA.
constexpr bool kSyntheticAutoOnCuda = false;

// Host memory the acceleration needs per point of the whole grid (the 12-neighbour operator, its
// multigrid, the solve's vectors and the mean radiances; measured 105 bytes per point on 96^3).
constexpr std::size_t kSyntheticBytesPerPoint = 120;

// A device-side correction (SyntheticDevice) inverts the coarsest level densely: at most this
// many nodes (the coarsening stops at 256 unless it stalls).
constexpr std::size_t kSyntheticMaxDenseCoarsest = 1024;

// Below this relative residual the correction stops and plain sweeps go on: the correction is
// computed from a float radiance, and its amplification of the change (up to 1 / (1 - albedo))
// puts a floor of about 5e-8 under the accelerated residual (measured at albedo 1 on 48^3).
constexpr double kSyntheticResidualFloor = 1e-7;

// One direction's radiance after the isotropic correction c (IterationSession::AddIsotropic).
// nonNegative (the source has no negative value, so the fixed point has none): max(value + c, 0),
// so that no iterate shows a negative radiance after a fixed number of iterations; near the fixed
// point c -> 0 and the cut is idle. Otherwise (the bootstrap's source, rte/Diffusion.h, has
// negative values and so has the fixed point): value + c, unlimited, so the iteration stays
// linear. Cutting there adds energy every sweep where the fixed point is near or below 0, and the
// correction amplifies it up to 1 / (1 - a): the bootstrapped MCX inclusion scene reached 1e11
// after 160 sweeps with the cut, and converges in 16 iterations without it.
inline float CorrectedRadiance(float value, float correction, bool nonNegative)
{
  return rteSynCorrected(value, correction, nonNegative ? 1 : 0);
}

// The lattice diffusion coefficient D_L above (lattice-index units per sweep) for one cell;
// upstreamWeight: the in-scatter rule's weight w of the upstream radiance (rteInScatterWeights:
// 1/2 midpoint, 1 upstream, rteThickStepWeight for ThickStep).
double LatticeDiffusionCoefficient(double alpha, double albedo, double g, double upstreamWeight);

// The correction's operator and multigrid as flat arrays (rte/SyntheticKernels.h describes the
// layout), for a backend that solves the correction in its own memory (SyntheticDevice).
struct SyntheticOperator
{
  struct Coarse
  {
    std::size_t n = 0;
    std::vector<int> rowStart, col; // compressed rows of the off-diagonal conductances
    std::vector<float> cond, diag;
    // from the level above (the grid, or the previous coarse level) to this one
    std::vector<int> memberStart, members; // restriction: the fine nodes of each node
    std::vector<int> parentAggregate;      // prolongation: fine node -> node here (-1: none)
  };
  RteSynStencil stencil;          // the grid level's step offsets and point count
  std::vector<float> G;           // 6 x n conductances
  std::vector<float> diag;        // n
  std::vector<int> active;        // n: >= 0 where a point gets the correction, -1 elsewhere
  std::vector<Coarse> levels;     // coarse levels 1, 2, ... (empty: the grid level is smoothed only)
  std::vector<float> coarsestInverse; // the last level's inverse, dense, row-major
  float omega = 0.7f;             // damped Jacobi
  int fineSweeps = 1, coarseSweeps = 1, smoothOnlySweeps = 4;
  std::size_t DeviceBytes() const;
};

// The vectors of a correction solved on a backend's device. Every level (0: the grid, l >= 1
// the coarse level l) has X, B and R; the grid level also the conjugate-gradient vectors.
enum class SynVec
{
  X = 0, B, R,                    // the V-cycle's iterate, right-hand side and A x
  Change, Residual, Z, Direction, ADirection, Solution // the grid's CG (Change: the mean change)
};

// What a backend provides to solve the correction next to its radiance (IterationSession::
// SyntheticSolver): the element loops of rte/SyntheticKernels.h and the reductions. The V-cycle
// and the conjugate gradients are written once, in SyntheticAcceleration::CorrectOn.
class SyntheticDevice
{
public:
  virtual ~SyntheticDevice() = default;
  virtual Status Upload(const SyntheticOperator& op) = 0;
  // `before` = the mean radiance now (before a sweep that will be corrected)
  virtual Status Snapshot() = 0;
  // Change = mean radiance - before on corrected points, 0 elsewhere; before = mean radiance
  virtual Status MeanChange() = 0;
  virtual Status Apply(int level, SynVec in, SynVec out) = 0;   // out = A in
  virtual Status Jacobi(int level, float omega) = 0;           // X += omega (B - R) / diag
  virtual Status Restrict(int level) = 0;  // B(level + 1) = sum over members of B - R (level)
  virtual Status Prolong(int level) = 0;   // X(level) += X(level + 1) at its aggregate
  virtual Status SolveCoarsest(int level) = 0;                 // X = inverse B
  virtual Status Zero(int level, SynVec v) = 0;
  virtual Status Copy(int level, SynVec to, SynVec from) = 0;
  virtual Status Axpy(int level, SynVec y, float a, SynVec x) = 0; // y += a x
  virtual Status Xpay(int level, SynVec y, SynVec x, float b) = 0; // y = x + b y
  virtual Status Dot(int level, SynVec a, SynVec b, double& out) = 0;
  // radiance += Solution - Change (corrected points) with the cut of CorrectedRadiance
  virtual Status Finish(bool nonNegative) = 0;
};

class SyntheticAcceleration
{
public:
  ~SyntheticAcceleration();
  // Build the operator and its multigrid for `wholeGrid` (a problem that stores the whole grid:
  // distributed runs pass the gathered medium). threads <= 0: RTE_NUM_THREADS or hardware.
  static Status Create(const Problem& wholeGrid, InScatterQuadrature quadrature, int threads,
                       std::unique_ptr<SyntheticAcceleration>& out);
  // Points that get the correction, and their fraction of the points with sigma_t > 0.
  std::size_t ActivePoints() const;
  double ActiveFraction() const;
  // The fraction of the medium's points that get the correction and where the plain sweep is slow
  // (alpha (1 - a) <= kSyntheticMaxAbsorptionOpacity): what Auto decides on.
  double SlowFraction() const;
  std::size_t Points() const;
  // The correction c per grid point from the mean change r of one sweep per grid point (both
  // whole grid; 0 is returned where a point gets no correction). Returns the conjugate-gradient
  // iterations through `iterations`.
  Status Correct(const std::vector<double>& meanChange, std::vector<float>& correction,
                 int* iterations);
  double SetupSeconds() const;
  // The operator as flat arrays for a device (built on the first call; empty levels when no
  // point gets the correction). Fails when the coarsest level is too large for a dense inverse.
  Status DeviceOperator(const SyntheticOperator*& op);
  // After the device holds the operator: free the host copy's arrays (about 128 bytes per
  // point), keeping what CorrectOn reads (the level count and sizes, the smoother's settings);
  // DeviceOperator then returns that metadata only (one upload per acceleration object).
  void ReleaseDeviceArrays();
  // The same correction as Correct, solved on the device next to the radiance: the mean change
  // of the sweep just made (device.MeanChange()), the V-cycle preconditioned CG, and the
  // correction added to the radiance (device.Finish). Only scalars come back to the host.
  Status CorrectOn(SyntheticDevice& device, bool nonNegative, int* iterations);
  // The solve of A c' = r: conjugate gradients preconditioned by the V-cycle, to this relative
  // residual or this many iterations. Create sets one on grids of at most
  // kSyntheticLargeGridPoints points, three above. On 64^3 at albedo 0.99 the outer iteration
  // count is the same (17) with 1, 2 or 4, one costs the least, and three let the residual of
  // the hard cases' conservative cubes rise (Kernels.HardCases); on larger grids one or two
  // leave an error in the correction that grows from one correction to the next (192^3 and
  // 256^3 at albedo 0.99: the safeguard turned the correction off at iteration 7, and the
  // polluted iterate then took 543 / 593 plain sweeps against 143 from the start; CPU and CUDA
  // alike, 2026-12-22, BENCHMARKS.md), with three it shrinks for 16-20 corrections.
  double Tolerance = 1e-2;
  int MaxIterations = 1;

private:
  SyntheticAcceleration();
  struct Impl;
  std::unique_ptr<Impl> P;
};

} // namespace rte
