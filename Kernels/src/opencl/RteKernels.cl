/* OpenCL kernels of the solver: one work item per lattice point or pixel, each calling the
 * per-point body of rte/Physics.h (the host prepends Portability.h and Physics.h to this file;
 * OpenCLBackend.cpp). Nothing here but indexing and the residual reduction. */

__kernel void rteInitialApproximationKernel(long count, long offset, RteParams prm,
                                            __global const float* extinction,
                                            __global const float* albedo,
                                            __global const float* anisotropy,
                                            __global const float* march,
                                            __global const float* depths,
                                            __global const RteLight* lights,
                                            __constant float* phaseTable,
                                            __global float* direct, __global float* depth,
                                            __global float* source, __global float* guess)
{
  long gid = get_global_id(0);
  if (gid >= count)
  {
    return;
  }
  rteInitialApproximationAt(gid + offset, prm, extinction, albedo, anisotropy, march, depths,
                            lights, phaseTable, direct, depth, source, guess);
}

/* One shell of the propagated optical depths (rtePropagatePointAt): the points
 * order[first .. first + count) of the whole grid, for one light, whose (tau, tauE) start at
 * depths[lightBase]. */
__kernel void rtePropagateKernel(long count, long first, __global const uint* order,
                                 RteVolume whole, float lx, float ly, float lz, float back,
                                 float maxStep, float spread, __global const float* march,
                                 __global float* depths, long lightBase)
{
  long gid = get_global_id(0);
  if (gid >= count)
  {
    return;
  }
  rtePropagatePointAt((RteIndex)order[first + gid], whole, rteVec3(lx, ly, lz), back, maxStep,
                      spread, march, depths + lightBase);
}

/* The residual's partial sums: double where the device has it (the host passes
 * -DRTE_RESIDUAL_FP64), as the CPU and CUDA backends sum in double. */
#ifdef RTE_RESIDUAL_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double RteSum;
#else
typedef float RteSum;
#endif

/* One Jacobi sweep over `count` points starting at storage index `offset` (the owned layers).
 * With wantResidual, each work group writes the sums of its L1 change and magnitude (a fixed
 * tree order: the same bits every run). */
__kernel void rteIterateKernel(long count, long offset, RteParams prm, __global const float* cur,
                               __global float* next, __global const float* source,
                               __global const float* extinction, __global const float* albedo,
                               __global const float* anisotropy, __constant float* phaseTable,
                               int wantResidual, __global RteSum* partials,
                               __local RteSum* scratch)
{
  long gid = get_global_id(0);
  int lid = get_local_id(0);
  int lsize = get_local_size(0);
  float change = 0.0f, magnitude = 0.0f;
  if (gid < count)
  {
    rteIteratePoint(gid + offset, prm, cur, next, source, extinction, albedo, anisotropy,
                    phaseTable, &change, &magnitude);
  }
  if (wantResidual)
  {
    scratch[lid] = change;
    scratch[lsize + lid] = magnitude;
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int s = lsize / 2; s > 0; s >>= 1)
    {
      if (lid < s)
      {
        scratch[lid] += scratch[lid + s];
        scratch[lsize + lid] += scratch[lsize + lid + s];
      }
      barrier(CLK_LOCAL_MEM_FENCE);
    }
    if (lid == 0)
    {
      partials[2 * get_group_id(0)] = scratch[0];
      partials[2 * get_group_id(0) + 1] = scratch[lsize];
    }
  }
}

__kernel void rteMediaViewKernel(long count, RteParams prm, RteCamera cam,
                                 __global const float* radiance,
                                 __global const float* anisotropy, __constant float* phaseTable,
                                 __global float* mediaView)
{
  long gid = get_global_id(0);
  if (gid >= count)
  {
    return;
  }
  mediaView[gid] = rteMediaViewAt(gid, prm, cam, radiance, anisotropy, phaseTable);
}

__kernel void rteRenderKernel(RteCamera cam, RteRenderParams rp, __global const float* extinction,
                              __global const float* albedo, __global const float* anisotropy,
                              __global const float* opticalDepth,
                              __global const float* mediaView, __global const RteLight* lights,
                              __global float* radiance, __global float* opacity)
{
  int px = get_global_id(0);
  int py = get_global_id(1);
  if (px >= cam.width || py >= cam.height)
  {
    return;
  }
  rteRenderPixel(px, py, cam, rp, extinction, albedo, anisotropy, opticalDepth, mediaView,
                 lights, radiance, opacity);
}

/* ---- The synthetic acceleration's correction on the device (rte/SyntheticKernels.h; the
 * V-cycle and conjugate gradients that call these: SyntheticAcceleration::CorrectOn). */

__kernel void rteSynSnapshotKernel(long n, long stride, __global const float* radiance,
                                   __global float* before)
{
  long p = get_global_id(0);
  if (p < n)
    before[p] = rteSynMean(p, stride, radiance);
}

__kernel void rteSynMeanChangeKernel(long n, long stride, __global const float* radiance,
                                     __global const int* aggregate, __global float* before,
                                     __global float* change)
{
  long p = get_global_id(0);
  if (p < n)
    rteSynMeanChangeAt(p, stride, radiance, aggregate, before, change);
}

__kernel void rteSynStencilKernel(RteSynStencil st, __global const float* G,
                                  __global const float* diag, __global const float* in,
                                  __global float* out)
{
  long p = get_global_id(0);
  if (p < st.n)
    out[p] = rteSynStencilAt(p, st, G, diag, in);
}

__kernel void rteSynRowKernel(long n, __global const int* rowStart, __global const int* col,
                              __global const float* cond, __global const float* diag,
                              __global const float* in, __global float* out)
{
  long i = get_global_id(0);
  if (i < n)
    out[i] = rteSynRowAt(i, rowStart, col, cond, diag, in);
}

__kernel void rteSynJacobiKernel(long n, float omega, __global float* x, __global const float* b,
                                 __global const float* r, __global const float* diag)
{
  long i = get_global_id(0);
  if (i < n)
    rteSynJacobiAt(i, omega, x, b, r, diag);
}

__kernel void rteSynRestrictKernel(long n, __global const int* memberStart,
                                   __global const int* members, __global const float* b,
                                   __global const float* r, __global float* coarse)
{
  long a = get_global_id(0);
  if (a < n)
    coarse[a] = rteSynRestrictAt(a, memberStart, members, b, r);
}

__kernel void rteSynProlongKernel(long n, __global const int* aggregate, __global float* x,
                                  __global const float* coarse)
{
  long i = get_global_id(0);
  if (i < n)
    rteSynProlongAt(i, aggregate, x, coarse);
}

__kernel void rteSynDenseKernel(long n, __global const float* inverse, __global const float* b,
                                __global float* x)
{
  long i = get_global_id(0);
  if (i < n)
    x[i] = rteSynDenseAt(i, n, inverse, b);
}

__kernel void rteSynAxpyKernel(long n, __global float* y, float a, __global const float* x)
{
  long i = get_global_id(0);
  if (i < n)
    y[i] += a * x[i];
}

__kernel void rteSynXpayKernel(long n, __global float* y, __global const float* x, float b)
{
  long i = get_global_id(0);
  if (i < n)
    y[i] = x[i] + b * y[i];
}

/* Partial dot products: each work group of a fixed-size grid strides over the vectors and
 * writes its sum (the host adds the groups' sums in double). */
__kernel void rteSynDotKernel(long n, __global const float* a, __global const float* b,
                              __global float* partials, __local float* scratch)
{
  int lid = get_local_id(0);
  int lsize = get_local_size(0);
  float s = 0.0f;
  for (long i = get_global_id(0); i < n; i += get_global_size(0))
    s += a[i] * b[i];
  scratch[lid] = s;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int h = lsize / 2; h > 0; h >>= 1)
  {
    if (lid < h)
      scratch[lid] += scratch[lid + h];
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lid == 0)
    partials[get_group_id(0)] = scratch[0];
}

__kernel void rteSynFinishKernel(long n, long stride, __global const int* aggregate,
                                 __global const float* x, __global const float* change,
                                 __global float* before, __global float* radiance,
                                 int nonNegative)
{
  long p = get_global_id(0);
  if (p < n)
    rteSynFinishAt(p, stride, aggregate, x, change, before, radiance, nonNegative);
}
