/*
 * rte/physics/PerPoint.h -- the per-point bodies every backend runs (one lattice point or pixel each).
 * Part of rte/Physics.h (the one source of truth for the equations; conventions there), in the
 * same C subset for C++, OpenCL C and CUDA (rte/Portability.h).
 */
#ifndef RTE_PHYSICS_PERPOINT_H
#define RTE_PHYSICS_PERPOINT_H

#ifndef __OPENCL_VERSION__
#include "rte/physics/Render.h"
#endif

/* ------------------------------------------------------------------ per-point bodies
 * What every backend runs for one lattice point or pixel: the CPU backend loops over them, the
 * OpenCL and CUDA kernels call them once per work item / thread. Indices are storage indices
 * p = (k*ny + j)*nx + i of the stored (local) lattice. */

RTE_FN void rteStorageIndex(RteIndex p, RteLattice lat, int* i, int* j, int* k)
{
  RteIndex layer = (RteIndex)lat.nx * (RteIndex)lat.ny;
  *k = (int)(p / layer);
  RteIndex r = p - (RteIndex)(*k) * layer;
  *j = (int)(r / lat.nx);
  *i = (int)(r - (RteIndex)(*j) * lat.nx);
}

/* The whole grid (every z layer, not only the stored ones) of a lattice, as a volume to sample:
 * what the lights are marched and propagated through. */
RTE_FN RteVolume rteWholeVolume(RteLattice lat)
{
  RteVolume whole;
  whole.nx = lat.nx;
  whole.ny = lat.ny;
  whole.nz = lat.nzGlobal;
  whole.sx = lat.sx;
  whole.sy = lat.sy;
  whole.sz = lat.sz;
  return whole;
}

/* InitialApproximation at point p: ray march every light through the whole grid's march field
 * ((sigma_t, sigma_e) interleaved), then the direct fluence, optical depths, source and guess.
 * `depths` (may be 0): (tau, tauE) of each light at every point of the whole grid, computed
 * beforehand (rtePropagatePointAt; light l's at (l * whole points + q) * 2), used instead of
 * the march. prm.directOnly: only the direct fluence and the optical depths (source and guess are
 * not written and may be 0: RunInitialApproximation replaces them). */
RTE_FN void rteInitialApproximationAt(RteIndex p, RteParams prm, const RTE_GLOBAL float* extinction,
                                      const RTE_GLOBAL float* albedo,
                                      const RTE_GLOBAL float* anisotropy,
                                      const RTE_GLOBAL float* march,
                                      const RTE_GLOBAL float* depths,
                                      const RTE_GLOBAL RteLight* lights,
                                      const RTE_CONSTANT float* phaseTable,
                                      RTE_GLOBAL float* direct, RTE_GLOBAL float* depth,
                                      RTE_GLOBAL float* source, RTE_GLOBAL float* guess)
{
  RteLattice lat = prm.lat;
  RteIndex n = (RteIndex)lat.nx * (RteIndex)lat.ny * (RteIndex)lat.nz;
  int i, j, k;
  rteStorageIndex(p, lat, &i, &j, &k);
  RteVolume whole = rteWholeVolume(lat);
  RteVec3 x = rteVec3((float)i * lat.sx, (float)j * lat.sy, (float)(k + lat.kGlobal) * lat.sz);
  float g = prm.uniformAnisotropy ? anisotropy[0] : anisotropy[p];
  float q[RTE_NUM_DIRS], guessHere[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    q[d] = 0.0f;
    guessHere[d] = 0.0f;
  }
  float fluence = 0.0f;
  for (int l = 0; l < prm.numLights; ++l)
  {
    RteLight light = lights[l];
    float tau, tauE;
    if (depths)
    {
      RteIndex wholePoints = (RteIndex)lat.nx * (RteIndex)lat.ny * (RteIndex)lat.nzGlobal;
      RteIndex q = p + (RteIndex)lat.kGlobal * (RteIndex)lat.nx * (RteIndex)lat.ny;
      tau = depths[((RteIndex)l * wholePoints + q) * 2];
      tauE = depths[((RteIndex)l * wholePoints + q) * 2 + 1];
    }
    else
    {
      rteMarchOpticalDepth(march, whole, rteVec3(light.x, light.y, light.z), x, prm.marchStep,
                           &tau, &tauE);
    }
    fluence += prm.directOnly
      ? rteDirectFluencePoint(x, light, tau, lat.sx, lat.sy, lat.sz)
      : rteInitialApproximationPoint(x, extinction[p], albedo[p], g, light, tau, tauE, lat.sx,
                                     lat.sy, lat.sz, phaseTable, q, guessHere);
    depth[p * prm.numLights + l] = tau;
  }
  direct[p] = fluence;
  if (prm.directOnly)
    return;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    source[(RteIndex)d * n + p] = q[d];
    guess[(RteIndex)d * n + p] = prm.diffusionGuess ? guessHere[d] : 0.0f;
  }
}

/* The optical depths (tau, tauE) of one light at point q of the whole grid `whole` (storage
 * index, z from layer 0), propagated from the points nearer the light (rtePropagateOpticalDepth)
 * or, where that does not apply, marched exactly; written to depths[2q], depths[2q + 1]. The
 * caller runs the points in the shell order (PropagationOrder, BackendCommon.h). */
RTE_FN void rtePropagatePointAt(RteIndex q, RteVolume whole, RteVec3 lightPos, float back,
                                float maxStep, float spread, const RTE_GLOBAL float* march,
                                RTE_GLOBAL float* depths)
{
  RteIndex layer = (RteIndex)whole.nx * (RteIndex)whole.ny;
  int k = (int)(q / layer);
  RteIndex r = q - (RteIndex)k * layer;
  int j = (int)(r / whole.nx);
  int i = (int)(r - (RteIndex)j * whole.nx);
  RteVec3 x = rteVec3((float)i * whole.sx, (float)j * whole.sy, (float)k * whole.sz);
  float tau = 0.0f, tauE = 0.0f;
  if (!rtePropagateOpticalDepth(march, whole, lightPos, x, back, maxStep, spread, depths, &tau,
                                &tauE))
  {
    rteMarchOpticalDepth(march, whole, lightPos, x, maxStep, &tau, &tauE);
  }
  depths[2 * q] = tau;
  depths[2 * q + 1] = tauE;
}

/* One Jacobi update of point (i,j,k) (owned): read the upstream neighbours and the point's own
 * previous radiance from `cur`, write `next`; accumulates the L1 change and magnitude. */
RTE_FN void rteIteratePointAt(int i, int j, int k, RteParams prm, const RTE_GLOBAL float* cur,
                              RTE_GLOBAL float* next, const RTE_GLOBAL float* source,
                              const RTE_GLOBAL float* extinction, const RTE_GLOBAL float* albedo,
                              const RTE_GLOBAL float* anisotropy,
                              const RTE_CONSTANT float* phaseTable, float* change,
                              float* magnitude)
{
  RteLattice lat = prm.lat;
  RteIndex n = (RteIndex)lat.nx * (RteIndex)lat.ny * (RteIndex)lat.nz;
  RteIndex p = ((RteIndex)k * lat.ny + j) * lat.nx + i;
  float incoming[RTE_NUM_DIRS], previous[RTE_NUM_DIRS], q[RTE_NUM_DIRS], out[RTE_NUM_DIRS];
  int inflow = rteGatherIncoming(cur, lat, i, j, k, incoming);
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    previous[d] = cur[(RteIndex)d * n + p];
    q[d] = source[(RteIndex)d * n + p];
  }
  float stepLength[3], alpha[3];
  rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
  rtePlaneOpacities(extinction[p], stepLength, alpha);
  float weight[3];
  rteInScatterWeights(prm.inScatterRule, alpha, weight);
  int implicitMean = prm.inScatterRule == RTE_INSCATTER_THICK;
  if (prm.isotropic)
  {
    rteTransportUpdateIsotropic(incoming, previous, weight, implicitMean, q, alpha, albedo[p],
                                inflow, out);
  }
  else
  {
    float kappa[5];
    rtePhaseKernel(phaseTable, prm.uniformAnisotropy ? anisotropy[0] : anisotropy[p], kappa);
    rteTransportUpdate(incoming, previous, weight, implicitMean, q, alpha, albedo[p], kappa, inflow,
                       out);
  }
  float ch = 0.0f, mag = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    next[(RteIndex)d * n + p] = out[d];
    ch += RTE_FABS(out[d] - previous[d]);
    mag += out[d];
  }
  *change = ch;
  *magnitude = mag;
}

/* The same by storage index (for backends that enumerate points linearly). */
RTE_FN void rteIteratePoint(RteIndex p, RteParams prm, const RTE_GLOBAL float* cur,
                            RTE_GLOBAL float* next, const RTE_GLOBAL float* source,
                            const RTE_GLOBAL float* extinction, const RTE_GLOBAL float* albedo,
                            const RTE_GLOBAL float* anisotropy,
                            const RTE_CONSTANT float* phaseTable, float* change,
                            float* magnitude)
{
  int i, j, k;
  rteStorageIndex(p, prm.lat, &i, &j, &k);
  rteIteratePointAt(i, j, k, prm, cur, next, source, extinction, albedo, anisotropy, phaseTable,
                    change, magnitude);
}

/* The media radiance at point p scattered towards the eye (the render's pre-pass). */
RTE_FN float rteMediaViewAt(RteIndex p, RteParams prm, RteCamera cam,
                            const RTE_GLOBAL float* radiance, const RTE_GLOBAL float* anisotropy,
                            const RTE_CONSTANT float* phaseTable)
{
  RteLattice lat = prm.lat;
  RteIndex n = (RteIndex)lat.nx * (RteIndex)lat.ny * (RteIndex)lat.nz;
  int i, j, k;
  rteStorageIndex(p, lat, &i, &j, &k);
  RteVec3 towardsEye;
  if (cam.parallel)
  {
    towardsEye = rteVec3(-cam.forward.x, -cam.forward.y, -cam.forward.z);
  }
  else
  {
    RteVec3 x = rteVec3((float)i * lat.sx, (float)j * lat.sy, (float)(k + lat.kGlobal) * lat.sz);
    RteVec3 e = rteSub(cam.eye, x);
    float l = rteLength(e);
    towardsEye = l > 0.0f ? rteVec3(e.x / l, e.y / l, e.z / l) : rteVec3(0.0f, 0.0f, 1.0f);
  }
  float rad[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    rad[d] = radiance[(RteIndex)d * n + p];
  }
  float g = prm.uniformAnisotropy ? anisotropy[0] : anisotropy[p];
  return rteMediaInScatterTowards(rad, towardsEye, g, phaseTable, lat.sx, lat.sy, lat.sz);
}

/* The render parameters for a lattice and an owned sample range. */
RTE_FN RteRenderParams rteMakeRenderParams(RteParams prm, float step, float zOwnedLo,
                                           float zOwnedHi)
{
  RteRenderParams rp;
  RteLattice lat = prm.lat;
  rp.vol.nx = lat.nx;
  rp.vol.ny = lat.ny;
  rp.vol.nz = lat.nz;
  rp.vol.sx = lat.sx;
  rp.vol.sy = lat.sy;
  rp.vol.sz = lat.sz;
  rp.zOffset = (float)lat.kGlobal * lat.sz;
  rteDomainBox(rteWholeVolume(lat), &rp.globalLo, &rp.globalHi);
  rp.zOwnedLo = zOwnedLo;
  rp.zOwnedHi = zOwnedHi;
  rp.step = step;
  rp.ballRadius = 0.5f * step;
  rp.numLights = prm.numLights;
  rp.uniformAnisotropy = prm.uniformAnisotropy;
  return rp;
}

/* One pixel: the camera ray and the march. */
RTE_FN void rteRenderPixel(int px, int py, RteCamera cam, RteRenderParams rp,
                           const RTE_GLOBAL float* extinction, const RTE_GLOBAL float* albedo,
                           const RTE_GLOBAL float* anisotropy,
                           const RTE_GLOBAL float* opticalDepth,
                           const RTE_GLOBAL float* mediaView, const RTE_GLOBAL RteLight* lights,
                           RTE_GLOBAL float* radiance, RTE_GLOBAL float* opacity)
{
  RteVec3 o, d;
  rteCameraRay(cam, px, py, &o, &d);
  float L, A;
  rteRenderRay(o, d, rp, extinction, albedo, anisotropy, opticalDepth, mediaView, lights, &L, &A);
  RteIndex pix = (RteIndex)py * cam.width + px;
  radiance[pix] = L;
  opacity[pix] = A;
}

#endif /* RTE_PHYSICS_PERPOINT_H */
