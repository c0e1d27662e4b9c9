// rte/Diffusion.h -- a numerical diffusion solve on the voxel grid, and the bootstrap of the
// FCC iteration from it (issue 13; Szirmay-Kalos et al., "Parallel iteration to the radiative
// transport in inhomogeneous media with bootstrapping", IEEE TVCG 17(2), 2011).
//
// Diffusion. The scattered part of the direct light's collisions (rte/Collided.h) is the source
// of a cell-centred finite-volume diffusion equation on the voxels around the lattice points,
//     -div(D grad phi) + sigma_a phi = S / V,     D = 1 / (3 sigma_t'),  sigma_t' = sigma_t (1 - a g)
// (sigma_t' the transport-corrected extinction, so forward scattering enters through g), with
// the harmonic mean of D on the faces between voxels and Marshak's vacuum condition on the
// domain's faces (no diffuse light enters: J_out = phi_b / 2). The linear system is symmetric
// positive definite; it is solved by conjugate gradients preconditioned by a geometric multigrid
// V-cycle (2 x 2 x 2 agglomeration, damped Jacobi smoothing, a dense Cholesky solve on the
// coarsest level of at most 512 cells): 8-9 iterations from 33^3 to 99^3 where Jacobi took 45-128.
//
// Bootstrap. The media radiance is written L = L_D + delta, with L_D the P1 radiance of the
// diffusion solution on the 12 directions, L_D,d = phi / 4pi + 3 / (4pi) omega_d . E with
// E = -D grad phi. The FCC update A_h (eq. 10) is exact for the transport of the upstream
// radiance across a step, but approximates the in-scattering gathered along the step (the
// midpoint value, which is off by a factor that grows with the step's optical depth: 0.89x the
// plane-wave decay constant at sigma_t l = 1.41, docs/accuracy/planewave.txt). The bootstrap
// adds to the source Q the difference between the exact in-scattering of L_D along each step
// (a quadratic through the upstream point, the step's midpoint and the point, integrated exactly
// against e^-tau) and what the update gathers from L_D. The iteration then converges to
// L = L_D + delta where delta solves the discrete equation with the source Q + (T - A_h) L_D: the
// discretisation error of the update falls on delta, the correction to diffusion, not on the
// whole media term. The iteration starts from L_D.
#pragma once

#include "rte/Backend.h"
#include "rte/DiffusionKernels.h"
#include "rte/Problem.h"
#include "rte/Status.h"

#include <cstddef>
#include <string>
#include <vector>

namespace rte
{

// One level of the diffusion system: the 7-point operator on an nx x ny x nz grid of cells
// (rte/DiffusionKernels.h): G[a][p] the conductance of the face between p and p + e_a (0 on the
// last layer along a), diag[p] everything on phi_p.
struct DiffusionLevel
{
  int nx = 0, ny = 0, nz = 0;
  std::vector<float> G[3];
  std::vector<double> diag;

  std::size_t Cells() const
  {
    return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) * static_cast<std::size_t>(nz);
  }
  RteDiffDims Dims() const { return RteDiffDims{ nx, ny, nz }; }
  // (A x)[p] of the cell p = (i, j, k)
  double Row(int i, int j, int k, std::size_t p, const double* x) const
  {
    return rteDiffRow(this->Dims(), i, j, k, static_cast<RteIndex>(p), this->diag.data(),
                      this->G[0].data(), this->G[1].data(), this->G[2].data(), x);
  }
};

// The linear system of a diffusion solve as a device solves it (Backend::SolveDiffusionSystem):
// A x = rhs by conjugate gradients to the relative residual `tolerance`, preconditioned by one
// multigrid V-cycle (the host's: 2 x 2 x 2 agglomeration, damped Jacobi with `omega`, one sweep
// from zero and one more before each coarse correction, two after) over `grid` and `coarse`,
// the last level solved by its dense inverse.
struct DiffusionSystem
{
  const DiffusionLevel* grid = nullptr;  // level 0
  std::vector<DiffusionLevel> coarse;    // levels 1, 2, ...
  std::vector<double> coarsestInverse;   // the last level's, dense, row-major
  const std::vector<double>* rhs = nullptr;
  double tolerance = 1e-7;
  int maxIterations = 0;
  double omega = 0.8;

  std::size_t Levels() const { return this->coarse.size() + 1; }
  const DiffusionLevel& Level(std::size_t l) const { return l == 0 ? *this->grid : this->coarse[l - 1]; }
};
// A device's multigrid ends at this many cells or fewer (a dense inverse; the host's Cholesky
// factor stops at 512)
constexpr std::size_t kDeviceDiffusionCoarsest = 64;

struct DiffusionOptions
{
  double tolerance = 1e-7;     // relative residual ||b - A phi|| / ||b|| of the linear system
  int maxIterations = 0;       // 0: 20 x (nx + ny + nz)
  // Floor on sigma_t' in the diffusion coefficient, per smallest spacing: a void (sigma_t = 0)
  // would have an infinite D; at the floor, D = 3.3 spacings. Chosen on the MCX scene with a
  // void next to the light (L2 12.3 % at 0.01, 8.6 % at 0.1, 14.1 % at 0.33); it also bounds the
  // conjugate gradients' condition number where a grid is mostly vacuum (a cloud).
  double minTransportExtinction = 0.1;
  int threads = 0;             // <= 0: hardware concurrency (or RTE_NUM_THREADS)
};

struct DiffusionResult
{
  std::vector<float> fluence;   // phi per stored point (solver units)
  std::vector<float> current;   // E = -D grad phi, 3 per stored point (x, y, z)
  int iterations = 0;
  double residual = 0.0;        // relative residual reached
  bool converged = false;
  double seconds = 0.0;
  std::string solvedOn;         // "host", or the backend's description where its device solved it
  std::string deviceNote;       // why the device asked for did not solve it (empty otherwise)
};

// Solve the diffusion equation with the per-cell source `cellSource` (power per stored point,
// solver units: the scattered part of the collisions, albedo x CollidedPowerAllLights). The
// problem must store the whole grid (one rank). Fails with a message naming the iteration count
// and the residual reached when CG does not reach the tolerance. With `device`, the conjugate
// gradients run on that backend's device where it has them (Backend::SolveDiffusionSystem; the
// operator is assembled on the host either way); where it has not, or its solve fails other than
// by not converging, on the host (result.solvedOn and deviceNote say which and why).
Status SolveDiffusion(const Problem& problem, const std::vector<double>& cellSource,
                      const DiffusionOptions& options, DiffusionResult& result,
                      const ProgressFunction& progress = ProgressFunction(),
                      Backend* device = nullptr);

// The P1 radiance of a diffusion solution on the 12 lattice directions. Where the current is
// larger than a non-negative radiance can carry (|3 omega_d . E| > phi for some d: next to the
// light, at the vacuum boundary) its vector part is scaled down to that bound (a flux limiter;
// the fluence is kept), so that the radiance is never negative.
void DiffusionRadiance(const Problem& problem, const DiffusionResult& diffusion,
                       RadianceField& radiance);

// Add (T - A_h) L_D to `source` (see above), for the owned points; `diffusionRadiance` from
// DiffusionRadiance. Directions entering from the vacuum (the half step at the boundary) get no
// correction. Returns the largest |correction| / max|Q| (a diagnostic).
double AddBootstrapCorrection(const Problem& problem, const RadianceField& diffusionRadiance,
                              RadianceField& source,
                              InScatterQuadrature quadrature = InScatterQuadrature::ThickStep);

// The moments int_0^1 tau e^(-tau u) u^k du, k = 0, 1, 2, of the step's attenuation weight
// (u = distance from the point in steps), without cancellation for small tau.
void StepWeightMoments(double tau, double* m0, double* m1, double* m2);

} // namespace rte
