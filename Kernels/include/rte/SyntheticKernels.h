/*
 * rte/SyntheticKernels.h -- the per-element bodies of the synthetic acceleration's solve on a
 * device (rte/Acceleration.h: SyntheticAcceleration::CorrectOn, the SyntheticDevice interface).
 *
 * Compiled, like rte/Physics.h, as C++, OpenCL C 1.2 and CUDA C++ (rte/Portability.h): the CUDA
 * and OpenCL backends launch one work item per element around these functions and add only
 * the reductions (dot products) and buffer management. The operator itself (conductances,
 * aggregates, coarse levels, the coarsest inverse) is built once on the host, by
 * SyntheticAcceleration::Create, and uploaded as flat arrays (rte::SyntheticOperator).
 *
 * Layout
 *  - The grid level: n points of the lattice, 6 conductance arrays G[m * n + p] (the lattice
 *    step from p along direction 2m, stored at its lower end; 0 where the step leaves the grid
 *    or reaches a point without the correction), the diagonal, and step[m], the index offset of
 *    direction 2m. An uncorrected point is an identity row (diagonal 1, no conductance).
 *  - A coarse level: compressed rows (rowStart, col, cond) of the off-diagonal conductances and
 *    the diagonal; A x = diag x - sum cond x_col.
 *  - Restriction from a level to the next: the members of each coarse node (memberStart,
 *    members); prolongation: aggregate[i], the coarse node of fine node i (-1: none).
 */
#ifndef RTE_SYNTHETIC_KERNELS_H
#define RTE_SYNTHETIC_KERNELS_H

#ifndef __OPENCL_VERSION__
#include "rte/Portability.h"
#endif

/* Half of the 12 lattice directions: one conductance per lattice step. */
#define RTE_SYN_STEPS 6

/* Index offsets of the grid level's 6 step directions (2m, m = 0..5). */
typedef struct
{
  RteIndex step[RTE_SYN_STEPS];
  RteIndex n;
} RteSynStencil;

/* One direction's radiance after the isotropic correction c (rte::CorrectedRadiance says why
 * there is a cut at 0 only when the source has no negative value). */
RTE_FN float rteSynCorrected(float value, float correction, int nonNegative)
{
  float v = value + correction;
  return (nonNegative && v < 0.0f) ? 0.0f : v;
}

/* The mean over the 12 directions of a direction-major radiance field at point p. */
RTE_FN float rteSynMean(RteIndex p, RteIndex stride, const RTE_GLOBAL float* radiance)
{
  float s = 0.0f;
  for (int d = 0; d < 12; ++d)
    s += radiance[d * stride + p];
  return s * (1.0f / 12.0f);
}

/* After a sweep: the mean change r at a corrected point (0 elsewhere); `before` takes the mean
 * the next correction measures its change from. */
RTE_FN void rteSynMeanChangeAt(RteIndex p, RteIndex stride, const RTE_GLOBAL float* radiance,
                               const RTE_GLOBAL int* aggregate, RTE_GLOBAL float* before,
                               RTE_GLOBAL float* change)
{
  float m = rteSynMean(p, stride, radiance);
  change[p] = aggregate[p] >= 0 ? m - before[p] : 0.0f;
  before[p] = m;
}

/* The grid level's operator at p: out = diag in - sum over the 12 steps of G in. */
RTE_FN float rteSynStencilAt(RteIndex p, RteSynStencil st, const RTE_GLOBAL float* G,
                             const RTE_GLOBAL float* diag, const RTE_GLOBAL float* in)
{
  float v = diag[p] * in[p];
  for (int m = 0; m < RTE_SYN_STEPS; ++m)
  {
    RteIndex up = p + st.step[m], down = p - st.step[m];
    if (up >= 0 && up < st.n)
      v -= G[m * st.n + p] * in[up];
    if (down >= 0 && down < st.n)
      v -= G[m * st.n + down] * in[down];
  }
  return v;
}

/* A coarse level's operator at row i. */
RTE_FN float rteSynRowAt(RteIndex i, const RTE_GLOBAL int* rowStart, const RTE_GLOBAL int* col,
                         const RTE_GLOBAL float* cond, const RTE_GLOBAL float* diag,
                         const RTE_GLOBAL float* in)
{
  float v = diag[i] * in[i];
  for (int e = rowStart[i]; e < rowStart[i + 1]; ++e)
    v -= cond[e] * in[col[e]];
  return v;
}

/* Damped Jacobi: x += omega (b - Ax) / diag, with r = Ax. */
RTE_FN void rteSynJacobiAt(RteIndex i, float omega, RTE_GLOBAL float* x, const RTE_GLOBAL float* b,
                           const RTE_GLOBAL float* r, const RTE_GLOBAL float* diag)
{
  x[i] += omega * (b[i] - r[i]) / diag[i];
}

/* Restriction of the residual b - r to coarse node a: the sum over its members. */
RTE_FN float rteSynRestrictAt(RteIndex a, const RTE_GLOBAL int* memberStart,
                              const RTE_GLOBAL int* members, const RTE_GLOBAL float* b,
                              const RTE_GLOBAL float* r)
{
  float s = 0.0f;
  for (int e = memberStart[a]; e < memberStart[a + 1]; ++e)
    s += b[members[e]] - r[members[e]];
  return s;
}

/* Prolongation: fine node i takes its coarse node's value. */
RTE_FN void rteSynProlongAt(RteIndex i, const RTE_GLOBAL int* aggregate, RTE_GLOBAL float* x,
                            const RTE_GLOBAL float* coarse)
{
  int a = aggregate[i];
  if (a >= 0)
    x[i] += coarse[a];
}

/* The coarsest level: row i of x = inverse b (the inverse dense, row-major, n x n). */
RTE_FN float rteSynDenseAt(RteIndex i, RteIndex n, const RTE_GLOBAL float* inverse,
                           const RTE_GLOBAL float* b)
{
  float v = 0.0f;
  for (RteIndex j = 0; j < n; ++j)
    v += inverse[i * n + j] * b[j];
  return v;
}

/* The correction c = A^-1 r - r at a corrected point (x holds A^-1 r, r the mean change; 0
 * elsewhere), added to the 12 directions of the radiance at every point (so that the cut at 0
 * acts everywhere, as on the host path); `before` moves with it. */
RTE_FN void rteSynFinishAt(RteIndex p, RteIndex stride, const RTE_GLOBAL int* aggregate,
                           const RTE_GLOBAL float* x, const RTE_GLOBAL float* change,
                           RTE_GLOBAL float* before, RTE_GLOBAL float* radiance, int nonNegative)
{
  float c = aggregate[p] >= 0 ? x[p] - change[p] : 0.0f;
  for (int d = 0; d < 12; ++d)
    radiance[d * stride + p] = rteSynCorrected(radiance[d * stride + p], c, nonNegative);
  before[p] += c;
}

#endif /* RTE_SYNTHETIC_KERNELS_H */
