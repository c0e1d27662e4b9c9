/*
 * rte/physics/Render.h -- rendering: eye rays, in-scattering towards the eye, alpha blending front to back.
 * Part of rte/Physics.h (the one source of truth for the equations; conventions there), in the
 * same C subset for C++, OpenCL C and CUDA (rte/Portability.h).
 */
#ifndef RTE_PHYSICS_RENDER_H
#define RTE_PHYSICS_RENDER_H

#ifndef __OPENCL_VERSION__
#include "rte/physics/Marching.h"
#endif

/* ------------------------------------------------------------------ rendering
 * Radiance towards the eye (physics notes, "Rendering"):
 *   L_eye = int T(s) sigma_s(s) [ sum_lights phi_d P(omega_x, -v) + sum_d w L_m(omega_d) P(omega_d,-v) ] ds
 * with T the transmittance from the eye. Each step of length h with constant properties adds
 * T * a * (1 - e^(-sigma_t h)) * S_in (exact for a constant source over the step). */

/* Media radiance scattered towards the eye at one lattice point, for view direction v at that
 * point (from the eye). Computed per point before marching, so rays interpolate a scalar. */
RTE_FN float rteMediaInScatterTowards(const float* radiance, RteVec3 towardsEye, float g,
                                      const RTE_CONSTANT float* phaseTable, float sx, float sy,
                                      float sz)
{
  float kappa[5];
  float gamma = rtePhaseKernel(phaseTable, g, kappa);
  float weight[RTE_NUM_DIRS];
  rtePhaseWeightsToward(towardsEye, gamma, sx, sy, sz, weight);
  float s = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    s += weight[d] * radiance[d];
  }
  return s;
}

/* Direct light of one light scattered towards the eye at x: phi_d(x) P(omega_x, -v), with
 * phi_d from the interpolated optical depth and the exact distance. The inverse square is
 * averaged over a ball of the sampling step's size, so a ray passing next to the light picks
 * up the finite glow the step represents rather than a spike. */
RTE_FN float rteDirectInScatterTowards(RteVec3 x, RteVec3 towardsEye, float g, RteLight light,
                                       float tau, float ballRadius)
{
  RteVec3 rel = rteSub(x, rteVec3(light.x, light.y, light.z));
  float r = rteLength(rel);
  float mu = r > 0.0f ? rteDot(rel, towardsEye) / r : 1.0f;
  return light.intensity * RTE_EXP(-tau) * rteInverseSquareBallAverage(r, ballRadius) *
    rteHenyeyGreenstein(mu, g);
}

/* Camera ray for pixel (px, py); returns origin and unit direction. */
RTE_FN void rteCameraRay(RteCamera cam, int px, int py, RteVec3* origin, RteVec3* dir)
{
  float u = (((float)px + 0.5f) / (float)cam.width) * 2.0f - 1.0f;
  float v = (((float)py + 0.5f) / (float)cam.height) * 2.0f - 1.0f;
  float aspect = (float)cam.width / (float)cam.height;
  if (cam.parallel)
  {
    RteVec3 o = rteAddScaled(cam.eye, cam.right, u * aspect * cam.parallelScale);
    *origin = rteAddScaled(o, cam.up, v * cam.parallelScale);
    *dir = cam.forward;
  }
  else
  {
    RteVec3 d = rteAddScaled(cam.forward, cam.right, u * aspect * cam.tanHalfAngle);
    d = rteAddScaled(d, cam.up, v * cam.tanHalfAngle);
    float l = rteLength(d);
    *origin = cam.eye;
    *dir = rteVec3(d.x / l, d.y / l, d.z / l);
  }
}

/* Ray-box intersection as ray parameters [t0, t1] (t >= 0). */
RTE_FN int rteRayBox(RteVec3 o, RteVec3 d, RteVec3 lo, RteVec3 hi, float* t0, float* t1)
{
  return rteSlabTest(o, d, lo, hi, 3.0e38f, t0, t1);
}

/* Inputs of the render kernel, all in storage coordinates of the (local) lattice. */
typedef struct
{
  RteVolume vol;        /* stored points (z includes ghost layers)                          */
  float zOffset;        /* solver z of storage layer 0 (kGlobal * sz)                       */
  RteVec3 globalLo;     /* domain box of the whole volume (solver units)                    */
  RteVec3 globalHi;
  float zOwnedLo;       /* samples whose midpoint z lies in [zOwnedLo, zOwnedHi) are ours   */
  float zOwnedHi;
  float step;           /* sampling step along the ray                                       */
  float ballRadius;     /* regularisation radius for the direct glow                          */
  int numLights;
  int uniformAnisotropy;/* 1: anisotropy[0] holds the value for every point                  */
} RteRenderParams;

/* The lattice's optical depth of light l at y (storage coordinates), continued linearly into
 * the half spacing beyond the outer points: the optical depth from a light outside a face falls
 * to 0 at the face (rteSampleTrilinearExtrapolated). */
RTE_FN float rteLatticeOpticalDepth(RteRenderParams rp, const RTE_GLOBAL float* opticalDepth, int l,
                                    RteVec3 y)
{
  const int margin = y.x < 0.0f || y.y < 0.0f || y.z < 0.0f ||
    y.x > (float)(rp.vol.nx - 1) * rp.vol.sx || y.y > (float)(rp.vol.ny - 1) * rp.vol.sy ||
    y.z > (float)(rp.vol.nz - 1) * rp.vol.sz;
  return margin ? RTE_FMAX(rteSampleTrilinearExtrapolated(opticalDepth, rp.numLights, l, rp.vol, y), 0.0f)
                : rteSampleTrilinear(opticalDepth, rp.numLights, l, rp.vol, y);
}

/* How far (lattice spacings) a sample in a cell with a medium boundary marches towards a light,
 * and from which optical thickness of a spacing on a boundary counts (below it the kink's
 * error, at most half of it, is small: rteOpticalDepthAcrossBoundary). */
#define RTE_RENDER_BOUNDARY_REACH 3.0f
#define RTE_RENDER_BOUNDARY_THICK 0.25f

/* Optical depth from light l to the sample x (solver coordinates; xs the same in storage
 * coordinates). Where the cell around x holds a medium boundary, the lattice's optical depth
 * has a kink in it (0 in front of a lit surface, growing behind it) that the trilinear
 * interpolation overestimates, by up to sigma_t h / 2 (against Mitsuba: a sphere lit from
 * outside rendered 2.6 % too dark in single scattering at sigma_t h = 0.5, 16 % at 2). There the
 * sample marches exactly (midpoint rule through the trilinear sigma_t) towards the light until
 * it reaches a cell with no boundary in it (or leaves the volume, or has gone
 * RTE_RENDER_BOUNDARY_REACH spacings) and takes the lattice's value there. Only boundaries of a
 * medium with sigma_t h above RTE_RENDER_BOUNDARY_THICK count. Along z it goes at
 * most half a spacing, so it stays inside the layers a slab stores (one ghost layer): the image
 * is the same on any number of slabs. */
RTE_FN float rteOpticalDepthAcrossBoundary(RteRenderParams rp, const RTE_GLOBAL float* sigmaT,
                                           const RTE_GLOBAL float* opticalDepth, int l,
                                           RteLight light, RteVec3 x, RteVec3 xs)
{
  float spacing = RTE_FMAX(rp.vol.sx, RTE_FMAX(rp.vol.sy, rp.vol.sz));
  float thick = RTE_RENDER_BOUNDARY_THICK / spacing;
  RteVec3 d = rteSub(rteVec3(light.x, light.y, light.z), x);
  float dist = rteLength(d);
  if (!(dist > 0.0f))
  {
    return rteLatticeOpticalDepth(rp, opticalDepth, l, xs);
  }
  RteVec3 u = rteVec3(d.x / dist, d.y / dist, d.z / dist);
  float reach = RTE_FMIN(RTE_RENDER_BOUNDARY_REACH * spacing, dist);
  if (RTE_FABS(u.z) * reach > 0.5f * rp.vol.sz)
  {
    reach = 0.5f * rp.vol.sz / RTE_FABS(u.z);
  }
  /* where the march leaves the domain box, nothing lies between it and the light */
  float b0, b1;
  const int leaves = rteSlabTest(x, u, rp.globalLo, rp.globalHi, reach, &b0, &b1) && b1 < reach;
  const float end = leaves ? b1 : reach;
  float t = 0.0f, sum = 0.0f;
  while (t < end)
  {
    float dt = RTE_FMIN(rp.step, end - t);
    sum += dt * rteSampleTrilinear(sigmaT, 1, 0, rp.vol, rteAddScaled(xs, u, t + 0.5f * dt));
    t += dt;
    if (leaves && t >= end)
    {
      return sum;
    }
    float range[2];
    rteSampleTrilinearMode(sigmaT, 1, 0, rp.vol, rteAddScaled(xs, u, t), 1, range);
    if (!rteRangeHasBoundary(range, thick))
    {
      break;
    }
  }
  return sum + rteLatticeOpticalDepth(rp, opticalDepth, l, rteAddScaled(xs, u, t));
}

/* March one eye ray front to back. Fields are per stored point: sigmaT, albedo, anisotropy
 * (one value if uniform), opticalDepth (numLights interleaved), mediaView (the media radiance
 * scattered towards the eye, rteMediaInScatterTowards). Writes premultiplied radiance and
 * the opacity 1 - T of the part of the ray this slab owns. */
RTE_FN void rteRenderRay(RteVec3 origin, RteVec3 dir, RteRenderParams rp,
                         const RTE_GLOBAL float* sigmaT, const RTE_GLOBAL float* albedo,
                         const RTE_GLOBAL float* anisotropy,
                         const RTE_GLOBAL float* opticalDepth,
                         const RTE_GLOBAL float* mediaView, const RTE_GLOBAL RteLight* lights,
                         float* radianceOut, float* opacityOut)
{
  float t0, t1;
  *radianceOut = 0.0f;
  *opacityOut = 0.0f;
  if (!rteRayBox(origin, dir, rp.globalLo, rp.globalHi, &t0, &t1))
  {
    return;
  }
  /* global sample grid: the same for every slab, so slabs partition the samples exactly */
  float len = t1 - t0;
  int steps = (int)RTE_CEIL(len / rp.step);
  if (steps < 1)
  {
    steps = 1;
  }
  float h = len / (float)steps;
  /* restrict to samples whose midpoint z is owned */
  int sBegin = 0, sEnd = steps;
  if (RTE_FABS(dir.z) > 1.0e-30f)
  {
    float ta = (rp.zOwnedLo - origin.z) / dir.z;
    float tb = (rp.zOwnedHi - origin.z) / dir.z;
    float lo = RTE_FMIN(ta, tb), hi = RTE_FMAX(ta, tb);
    /* clamp in float before converting: the owned range may be unbounded */
    float fa = RTE_FMIN(RTE_FMAX((lo - t0) / h - 0.5f, -1.0f), (float)steps);
    float fb = RTE_FMIN(RTE_FMAX((hi - t0) / h - 0.5f, -1.0f), (float)steps);
    int a = (int)RTE_FLOOR(fa) - 1;
    int b = (int)RTE_CEIL(fb) + 1;
    sBegin = a > 0 ? a : 0;
    sEnd = b < steps ? b : steps;
  }
  else if (!(origin.z >= rp.zOwnedLo && origin.z < rp.zOwnedHi))
  {
    return;
  }
  RteVec3 towardsEye = rteVec3(-dir.x, -dir.y, -dir.z);
  const float boundaryThick =
    RTE_RENDER_BOUNDARY_THICK / RTE_FMAX(rp.vol.sx, RTE_FMAX(rp.vol.sy, rp.vol.sz));
  float T = 1.0f;
  float L = 0.0f;
  for (int s = sBegin; s < sEnd; ++s)
  {
    float t = t0 + ((float)s + 0.5f) * h;
    RteVec3 x = rteAddScaled(origin, dir, t);
    if (!(x.z >= rp.zOwnedLo && x.z < rp.zOwnedHi))
    {
      continue;
    }
    RteVec3 xs = rteVec3(x.x, x.y, x.z - rp.zOffset);
    float range[2]; /* sigma_t's smallest and largest around x: a medium boundary? */
    float st = rteSampleTrilinearMode(sigmaT, 1, 0, rp.vol, xs, 1, range);
    if (!(st > 0.0f))
    {
      continue;
    }
    const int boundary = rteRangeHasBoundary(range, boundaryThick);
    float a = rteSampleTrilinear(albedo, 1, 0, rp.vol, xs);
    float g = rp.uniformAnisotropy ? anisotropy[0] : rteSampleTrilinear(anisotropy, 1, 0, rp.vol, xs);
    float sIn = rteSampleTrilinear(mediaView, 1, 0, rp.vol, xs);
    for (int l = 0; l < rp.numLights; ++l)
    {
      float tau = boundary ? rteOpticalDepthAcrossBoundary(rp, sigmaT, opticalDepth, l, lights[l], x, xs)
                           : rteLatticeOpticalDepth(rp, opticalDepth, l, xs);
      sIn += rteDirectInScatterTowards(x, towardsEye, g, lights[l], tau, rp.ballRadius);
    }
    float stepOpacity = rteOpacity(st, h);
    L += T * a * stepOpacity * sIn;
    T *= 1.0f - stepOpacity;
    if (T < RTE_RENDER_MIN_TRANSMITTANCE)
    {
      break;
    }
  }
  *radianceOut = L;
  *opacityOut = 1.0f - T;
}

#endif /* RTE_PHYSICS_RENDER_H */
