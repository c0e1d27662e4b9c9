/*
 * rte/DiffusionKernels.h -- the per-cell bodies of the diffusion solve's multigrid-preconditioned
 * conjugate gradients (rte/Diffusion.h), written once for the host's solve (Diffusion.cpp) and
 * a device's (Backend::SolveDiffusionSystem; the CUDA backend launches one thread per cell
 * around them and adds the reductions).
 *
 * Compiled as C++ and CUDA C++ (rte/Portability.h), in double.
 *
 * A level is an nx x ny x nz grid of cells with the 7-point operator
 *   (A x)[p] = diag[p] x[p] - sum over the 6 faces of G x[neighbour],
 * G0/G1/G2[p] the conductance of the face between p and p + e_x / e_y / e_z (unused on the last
 * layer along that axis). A coarse level agglomerates 2 x 2 x 2 cells of the level above.
 */
#ifndef RTE_DIFFUSION_KERNELS_H
#define RTE_DIFFUSION_KERNELS_H

#include "rte/Portability.h"

typedef struct
{
  int nx, ny, nz;
} RteDiffDims;

/* (A x)[p] of cell p = (i, j, k) */
RTE_FN double rteDiffRow(RteDiffDims d, int i, int j, int k, RteIndex p, const double* diag,
                         const float* G0, const float* G1, const float* G2, const double* x)
{
  const RteIndex sx = 1, sy = d.nx, sz = (RteIndex)d.nx * d.ny;
  double v = diag[p] * x[p];
  if (i + 1 < d.nx) v -= G0[p] * x[p + sx];
  if (i > 0) v -= G0[p - sx] * x[p - sx];
  if (j + 1 < d.ny) v -= G1[p] * x[p + sy];
  if (j > 0) v -= G1[p - sy] * x[p - sy];
  if (k + 1 < d.nz) v -= G2[p] * x[p + sz];
  if (k > 0) v -= G2[p - sz] * x[p - sz];
  return v;
}

/* Damped Jacobi from x = 0: omega b / diag (the first pre-smoothing sweep, without the product) */
RTE_FN double rteDiffJacobiFromZero(double omega, double b, double diag)
{
  return 0.0 + omega * (b - 0.0) / diag;
}

/* One damped Jacobi sweep at p: x + omega (b - A x) / diag */
RTE_FN double rteDiffJacobiAt(RteDiffDims d, int i, int j, int k, RteIndex p, double omega,
                              const double* diag, const float* G0, const float* G1, const float* G2,
                              const double* x, const double* b)
{
  return x[p] + omega * (b[p] - rteDiffRow(d, i, j, k, p, diag, G0, G1, G2, x)) / diag[p];
}

/* The restriction of the residual b - A x to coarse cell (ci, cj, ck): the sum over its fine
 * cells, in the order a serial pass over the fine grid visits them */
RTE_FN double rteDiffRestrictAt(RteDiffDims f, int ci, int cj, int ck, const double* diag,
                                const float* G0, const float* G1, const float* G2, const double* x,
                                const double* b)
{
  double sum = 0.0;
  for (int k = 2 * ck; k < 2 * ck + 2 && k < f.nz; ++k)
    for (int j = 2 * cj; j < 2 * cj + 2 && j < f.ny; ++j)
      for (int i = 2 * ci; i < 2 * ci + 2 && i < f.nx; ++i)
      {
        const RteIndex p = ((RteIndex)k * f.ny + j) * f.nx + i;
        sum += b[p] - rteDiffRow(f, i, j, k, p, diag, G0, G1, G2, x);
      }
  return sum;
}

/* The coarse cell of fine cell (i, j, k) (piecewise-constant prolongation) */
RTE_FN RteIndex rteDiffParent(RteDiffDims c, int i, int j, int k)
{
  return ((RteIndex)(k / 2) * c.ny + j / 2) * c.nx + i / 2;
}

#endif /* RTE_DIFFUSION_KERNELS_H */
