/*
 * rte/physics/Marching.h -- the direct term (paper eqs. 5-7): ray marching of the optical depth, the cell-averaged direct fluence, and the initial approximation (eqs. 8-9).
 * Part of rte/Physics.h (the one source of truth for the equations; conventions there), in the
 * same C subset for C++, OpenCL C and CUDA (rte/Portability.h).
 */
#ifndef RTE_PHYSICS_MARCHING_H
#define RTE_PHYSICS_MARCHING_H

#ifndef __OPENCL_VERSION__
#include "rte/physics/Transport.h"
#endif

/* ------------------------------------------------------------------ direct term (eqs. 5-7)
 * The solver domain is the union of the voxels around the lattice points: [-s/2, (n-1/2) s] on
 * each axis. Properties are trilinear between points and constant over the outer half voxel. */
typedef struct
{
  int nx, ny, nz;
  float sx, sy, sz;
} RteVolume;

/* The slab test (one copy, for the ray marcher and the renderer): the parameters [t0, t1] of
 * o + t d inside the box [lo, hi], with t in [0, tMax]. 1 if that interval is not empty. */
RTE_FN int rteSlabTest(RteVec3 o, RteVec3 d, RteVec3 lo, RteVec3 hi, float tMax, float* t0,
                       float* t1)
{
  float a = 0.0f, b = tMax;
  float oo[3] = { o.x, o.y, o.z };
  float dd[3] = { d.x, d.y, d.z };
  float l[3] = { lo.x, lo.y, lo.z };
  float h[3] = { hi.x, hi.y, hi.z };
  for (int c = 0; c < 3; ++c)
  {
    if (RTE_FABS(dd[c]) < 1.0e-30f)
    {
      if (oo[c] < l[c] || oo[c] > h[c])
      {
        return 0;
      }
    }
    else
    {
      float ta = (l[c] - oo[c]) / dd[c];
      float tb = (h[c] - oo[c]) / dd[c];
      if (ta > tb)
      {
        float tmp = ta;
        ta = tb;
        tb = tmp;
      }
      a = RTE_FMAX(a, ta);
      b = RTE_FMIN(b, tb);
    }
  }
  *t0 = a;
  *t1 = b;
  return b > a ? 1 : 0;
}

/* The part [t0, t1] of the segment from -> to (t in [0, 1]) inside the box. */
RTE_FN int rteClipSegmentToBox(RteVec3 from, RteVec3 to, RteVec3 lo, RteVec3 hi, float* t0,
                               float* t1)
{
  return rteSlabTest(from, rteVec3(to.x - from.x, to.y - from.y, to.z - from.z), lo, hi, 1.0f,
                     t0, t1);
}

RTE_FN void rteDomainBox(RteVolume vol, RteVec3* lo, RteVec3* hi)
{
  *lo = rteVec3(-0.5f * vol.sx, -0.5f * vol.sy, -0.5f * vol.sz);
  *hi = rteVec3(((float)vol.nx - 0.5f) * vol.sx, ((float)vol.ny - 0.5f) * vol.sy,
                ((float)vol.nz - 0.5f) * vol.sz);
}

/* Continuous index along one axis; base index and fraction. hold != 0: clamped to the points
 * (the outer value held into the domain box's half spacing beyond them); hold == 0: linear
 * beyond the outer points (the fraction may leave [0, 1] there). */
RTE_FN int rteAxisCellMode(float x, float s, int n, int hold, float* frac)
{
  float u = x / s;
  if (hold)
  {
    u = RTE_FMIN(RTE_FMAX(u, 0.0f), (float)(n - 1));
  }
  int i = (int)RTE_FLOOR(u);
  if (i > n - 2)
  {
    i = n - 2;
  }
  if (i < 0)
  {
    i = 0;
  }
  *frac = (n > 1) ? (u - (float)i) : 0.0f;
  return i;
}

/* Trilinear sample of component c of an interleaved field with `stride` components, the outer
 * values held (hold != 0) or continued linearly (hold == 0) beyond the outer points. The z axis
 * is sampled in storage coordinates: pass z relative to storage layer 0. */
RTE_FN float rteSampleTrilinearMode(const RTE_GLOBAL float* field, int stride, int c, RteVolume vol,
                                    RteVec3 x, int hold, float* range)
{
  float fx, fy, fz;
  int i = rteAxisCellMode(x.x, vol.sx, vol.nx, hold, &fx);
  int j = rteAxisCellMode(x.y, vol.sy, vol.ny, hold, &fy);
  int k = rteAxisCellMode(x.z, vol.sz, vol.nz, hold, &fz);
  int di = vol.nx > 1 ? 1 : 0;
  int dj = vol.ny > 1 ? vol.nx : 0;
  RteIndex dk = vol.nz > 1 ? (RteIndex)vol.nx * vol.ny : 0;
  RteIndex p = ((RteIndex)k * vol.ny + j) * vol.nx + i;
  const RTE_GLOBAL float* f = field + c;
  const float a0 = f[p * stride], a1 = f[(p + di) * stride];
  const float a2 = f[(p + dj) * stride], a3 = f[(p + dj + di) * stride];
  const float a4 = f[(p + dk) * stride], a5 = f[(p + dk + di) * stride];
  const float a6 = f[(p + dk + dj) * stride], a7 = f[(p + dk + dj + di) * stride];
  float c00 = a0 + fx * (a1 - a0);
  float c10 = a2 + fx * (a3 - a2);
  float c01 = a4 + fx * (a5 - a4);
  float c11 = a6 + fx * (a7 - a6);
  float c0 = c00 + fy * (c10 - c00);
  float c1 = c01 + fy * (c11 - c01);
  float v = c0 + fz * (c1 - c0);
  if (range)
  {
    /* the smallest and largest of the 8 points (comparisons: fminf is a library call on the CPU) */
    float lo = a0, hi = a0;
    lo = a1 < lo ? a1 : lo; hi = a1 > hi ? a1 : hi;
    lo = a2 < lo ? a2 : lo; hi = a2 > hi ? a2 : hi;
    lo = a3 < lo ? a3 : lo; hi = a3 > hi ? a3 : hi;
    lo = a4 < lo ? a4 : lo; hi = a4 > hi ? a4 : hi;
    lo = a5 < lo ? a5 : lo; hi = a5 > hi ? a5 : hi;
    lo = a6 < lo ? a6 : lo; hi = a6 > hi ? a6 : hi;
    lo = a7 < lo ? a7 : lo; hi = a7 > hi ? a7 : hi;
    range[0] = lo;
    range[1] = hi;
  }
  return v;
}

/* Trilinear sample, the outer values held beyond the outer points (the medium's properties). */
RTE_FN float rteSampleTrilinear(const RTE_GLOBAL float* field, int stride, int c, RteVolume vol,
                                RteVec3 x)
{
  return rteSampleTrilinearMode(field, stride, c, vol, x, 1, 0);
}

/* Trilinear sample continued linearly beyond the outer points. For a field that varies linearly
 * across the boundary, as the optical depth from a light outside a face does (0 at the face,
 * sigma_t h/2 at the first points), holding it would darken the first half cell by up to
 * e^(-sigma_t h/2) (measured against Mitsuba: 5 % of a lit cube's single scattering). */
RTE_FN float rteSampleTrilinearExtrapolated(const RTE_GLOBAL float* field, int stride, int c,
                                            RteVolume vol, RteVec3 x)
{
  return rteSampleTrilinearMode(field, stride, c, vol, x, 0, 0);
}

/* 1 when the cell of the 8 lattice points around a sample holds a medium boundary: some of them
 * have field <= 0, the largest above `thick` (range: their smallest and largest,
 * rteSampleTrilinearMode). */
RTE_FN int rteRangeHasBoundary(const float* range, float thick)
{
  return range[0] <= 0.0f && range[1] > thick;
}

/* Ray march from `from` to `to` (paper eq. 6): optical depth tau = int sigma_t ds and the
 * diffusion depth tauE = int sigma_e ds, sigma_e = sqrt(3 sigma_a sigma_t'), over the part of
 * the segment inside the domain. `extinction2` interleaves (sigma_t, sigma_e) per point. The
 * step is at most maxStep; the segment is split into equal steps sampled at their midpoints. */
RTE_FN void rteMarchOpticalDepth(const RTE_GLOBAL float* extinction2, RteVolume vol,
                                 RteVec3 from, RteVec3 to, float maxStep, float* tau,
                                 float* tauE)
{
  RteVec3 lo, hi;
  float t0, t1;
  *tau = 0.0f;
  *tauE = 0.0f;
  rteDomainBox(vol, &lo, &hi);
  if (!rteClipSegmentToBox(from, to, lo, hi, &t0, &t1))
  {
    return;
  }
  RteVec3 dir = rteSub(to, from);
  float len = rteLength(dir) * (t1 - t0);
  if (!(len > 0.0f))
  {
    return;
  }
  int steps = (int)RTE_CEIL(len / maxStep);
  if (steps < 1)
  {
    steps = 1;
  }
  float dt = (t1 - t0) / (float)steps;
  float ds = len / (float)steps;
  float sumT = 0.0f, sumE = 0.0f;
  for (int s = 0; s < steps; ++s)
  {
    RteVec3 x = rteAddScaled(from, dir, t0 + ((float)s + 0.5f) * dt);
    sumT += rteSampleTrilinear(extinction2, 2, 0, vol, x);
    sumE += rteSampleTrilinear(extinction2, 2, 1, vol, x);
  }
  *tau = sumT * ds;
  *tauE = sumE * ds;
}

/* How far the propagation steps back (cell diagonals), and the difference in optical depth
 * across the 8 points around x' above which it marches exactly instead (a shadow's edge, which
 * the interpolation would smear). Chosen against the exact march on the 64x64x32 cloud
 * (Kernels.OpticalDepth, docs/Accuracy.md): without the spread test the direct fluence's error
 * was 1.9 %, 1.3 % and 0.85 % stepping back 1.5, 3 and 5 diagonals, and the 128x128x64 cloud's
 * propagation took 1.4x as long at 5 as at 3; a spread of 0.05-1 sent 20-73 % of the cloud's
 * points to the exact march, 3 about 6 %. */
#define RTE_PROPAGATE_BACK 5.0f
#define RTE_PROPAGATE_SPREAD 3.0f

/* Optical depths propagated outward from the light (short characteristics; InitialApproximation's
 * OpticalDepthMethod = Propagated): from the lattice point x step back a length `back` towards
 * the light to x', and take tau(x) = tau(x') + the march from x' to x (the same midpoint rule as
 * rteMarchOpticalDepth, steps of at most maxStep), the same for tauE, where tau(x') and tauE(x')
 * are trilinear in `depths` ((tau, tauE) interleaved per point of the grid `vol`). The caller
 * orders the points so that the 8 points around x' are done before x: by distance from the
 * light, in shells of width w, with back >= the cell diagonal + w. Returns 0, and leaves tau and
 * tauE alone, where x is within `back` + 2 cell diagonals of the light (the corners' distances
 * divide) or x' lies outside the lattice points' box:
 * there the caller marches exactly (a short march: the segment leaves the box within `back`). */
RTE_FN int rtePropagateOpticalDepth(const RTE_GLOBAL float* extinction2, RteVolume vol,
                                    RteVec3 lightPos, RteVec3 x, float back, float maxStep,
                                    float spread, const RTE_GLOBAL float* depths, float* tau,
                                    float* tauE)
{
  RteVec3 d = rteSub(x, lightPos);
  float r = rteLength(d);
  float diagonal = RTE_SQRT(vol.sx * vol.sx + vol.sy * vol.sy + vol.sz * vol.sz);
  if (!(r > back + 2.0f * diagonal))
  {
    return 0;
  }
  RteVec3 xp = rteAddScaled(x, d, -back / r);
  if (xp.x < 0.0f || xp.y < 0.0f || xp.z < 0.0f || xp.x > (float)(vol.nx - 1) * vol.sx ||
      xp.y > (float)(vol.ny - 1) * vol.sy || xp.z > (float)(vol.nz - 1) * vol.sz)
  {
    return 0;
  }
  /* interpolate tau / r (the mean extinction along the ray from the light, smooth: exact for a
   * homogeneous medium) rather than tau, whose growth with r the interpolation overestimates
   * (tau = sigma r is convex across the ray), an error that accumulates step after step */
  float fx, fy, fz;
  int i = rteAxisCellMode(xp.x, vol.sx, vol.nx, 1, &fx);
  int j = rteAxisCellMode(xp.y, vol.sy, vol.ny, 1, &fy);
  int k = rteAxisCellMode(xp.z, vol.sz, vol.nz, 1, &fz);
  float rp = r - back;
  float sumT = 0.0f, sumE = 0.0f, lo = 3.0e38f, hi = -3.0e38f;
  for (int c = 0; c < 8; ++c)
  {
    int ci = i + ((c & 1) && vol.nx > 1 ? 1 : 0);
    int cj = j + ((c & 2) && vol.ny > 1 ? 1 : 0);
    int ck = k + ((c & 4) && vol.nz > 1 ? 1 : 0);
    float w = ((c & 1) ? fx : 1.0f - fx) * ((c & 2) ? fy : 1.0f - fy) * ((c & 4) ? fz : 1.0f - fz);
    RteIndex q = ((RteIndex)ck * vol.ny + cj) * vol.nx + ci;
    float rc = rteLength(rteSub(rteVec3((float)ci * vol.sx, (float)cj * vol.sy, (float)ck * vol.sz),
                                lightPos));
    float ratio = depths[2 * q] / rc;
    sumT += w * ratio;
    sumE += w * depths[2 * q + 1] / rc;
    lo = ratio < lo ? ratio : lo;
    hi = ratio > hi ? ratio : hi;
  }
  /* across a shadow's edge the interpolation would smear it: march exactly there */
  if ((hi - lo) * rp > spread)
  {
    return 0;
  }
  float segT, segE;
  rteMarchOpticalDepth(extinction2, vol, xp, x, maxStep, &segT, &segE);
  *tau = sumT * rp + segT;
  *tauE = sumE * rp + segE;
  return 1;
}

/* Effective transport coefficient sigma_e = sqrt(3 sigma_a sigma_t'), sigma_t' = sigma_t(1-a g)
 * (paper eq. 9 and the reduced extinction after eq. 4). */
RTE_FN float rteEffectiveTransport(float sigmaT, float albedo, float g)
{
  float sigmaA = sigmaT * (1.0f - albedo);
  float sigmaTr = sigmaT * (1.0f - albedo * g);
  return RTE_SQRT(RTE_FMAX(3.0f * sigmaA * sigmaTr, 0.0f));
}

/* Mean of 1/|x|^2 over a ball of radius b whose centre is at distance r from the light:
 * (3 / (2 r b^3)) [ (b^2 - r^2)/2 ln((r+b)/|r-b|) + r b ]. It is 3/b^2 at r = 0 and
 * (1/r^2)(1 + b^2/(5 r^2) + ...) far away. Used for what a voxel collects of the direct light,
 * which stays finite when the light sits on a lattice point. */
RTE_FN float rteInverseSquareBallAverage(float r, float b)
{
  float x = r / b;
  if (x > 4.0f)
  {
    float y2 = 1.0f / (x * x);
    return (1.0f / (r * r)) * (1.0f + y2 * (0.2f + y2 * (3.0f / 35.0f + y2 * (1.0f / 21.0f))));
  }
  if (x < 1.0e-3f)
  {
    return (3.0f / (b * b)) * (1.0f - x * x / 3.0f);
  }
  if (RTE_FABS(x - 1.0f) < 1.0e-5f)
  {
    return 1.5f / (b * b);
  }
  float y = x < 1.0f ? x : 1.0f / x;
  float atanhY = 0.5f * RTE_LOG((1.0f + y) / (1.0f - y));
  return (1.5f / (x * b * b)) * ((1.0f - x * x) * atanhY + x);
}

/* The direct fluence a cell effectively sees: the rate at which the direct light collides in
 * the cell, divided by sigma_t (so sigma_t times it is the collision density). The beam
 * crosses the cell along its central chord, entering at optical depth tau_in = tau - sigma_t h
 * and leaving at tau_out = tau + sigma_t h (h: half the chord through the centre in the
 * light's direction; tau_in >= 0, so a light on the cell's boundary or inside it is seen at
 * once); of the light entering, e^-tau_in - e^-tau_out collides:
 *   phi_cell = Phi0 <1/r^2> (e^-tau_in - e^-tau_out) / (tau_out - tau_in).
 * In an optically thin cell this is Phi0 e^-tau <1/r^2> with the cell-averaged inverse
 * square; it stays finite for optical thicknesses per cell from 0 to 1e3 and for the light
 * inside the cell. */
RTE_FN float rteDirectCellFluence(float intensity, float tau, float sigmaT, float invR2,
                                  RteVec3 omega, float sx, float sy, float sz)
{
  float inv = RTE_FMAX(RTE_FMAX(RTE_FABS(omega.x) / sx, RTE_FABS(omega.y) / sy),
                       RTE_FABS(omega.z) / sz);
  float h = 0.5f / RTE_FMAX(inv, 1.0e-30f);
  float tauIn = RTE_FMAX(0.0f, tau - sigmaT * h);
  float tauOut = tau + sigmaT * h;
  float x = tauOut - tauIn;
  if (x < 1.0e-2f)
  {
    /* thin: the mean of e^-t over [tau_in, tau_out], by its series */
    return intensity * invR2 * RTE_EXP(-tauIn) * (1.0f - x * (0.5f - x * (1.0f / 6.0f)));
  }
  return intensity * invR2 * RTE_EXP(-tauIn) * (1.0f - RTE_EXP(-x)) / x;
}

/* Radius of the ball with the volume of one lattice cell. */
RTE_FN float rteCellBallRadius(float sx, float sy, float sz)
{
  return RTE_POW(3.0f * sx * sy * sz / (4.0f * RTE_PI), 1.0f / 3.0f);
}

/* The direct fluence at the lattice point p: light.intensity e^-tau / r^2, at the light itself
 * the mean of 1/r^2 over the cell's ball (finite). */
RTE_FN float rteDirectFluencePoint(RteVec3 p, RteLight light, float tau, float sx, float sy,
                                   float sz)
{
  float r = rteLength(rteSub(p, rteVec3(light.x, light.y, light.z)));
  float ballRadius = rteCellBallRadius(sx, sy, sz);
  float invR2 = r > 1.0e-6f * ballRadius ? 1.0f / (r * r)
                                         : rteInverseSquareBallAverage(r, ballRadius);
  return light.intensity * RTE_EXP(-tau) * invR2;
}

/* ------------------------------------------------------------------ initial approximation
 * Contribution of one light to one lattice point p (section 2 of the paper):
 *  - direct fluence phi_d = Phi0 e^-tau / r^2 (eq. 7; the point value);
 *  - the volumetric source Q_e = alpha_e a phi_cell Ptilde(omega_x, omega_e) / w: the direct
 *    light scattered once along the step of direction e that ends at p, with the exact
 *    step-characteristic weight alpha_e/sigma_t (as in eq. 10), evaluated at the step's
 *    midpoint m_e = p - step_e/2 (second order; the light's 1/r^2 varies fast near it);
 *    phi_cell is the effective cell fluence (rteDirectCellFluence), finite at the light;
 *  - the media-term guess from diffusion theory (eqs. 8-9), L ~ phi/(4pi) + 3/(4pi) E.omega,
 *    with sigma_e r replaced by the diffusion depth along the ray and the local sigma_t'; minus
 *    the direct part, weighted by the albedo; never below the single-scattered source, which
 *    the exact media radiance always exceeds (the fallback where diffusion fails).
 * `source` and `guess` are accumulated (superposition of lights); the direct fluence is
 * returned. */
RTE_FN float rteInitialApproximationPoint(RteVec3 p, float sigmaT, float albedo, float g,
                                          RteLight light, float tau, float tauE,
                                          float sx, float sy, float sz,
                                          const RTE_CONSTANT float* phaseTable,
                                          float* source, float* guess)
{
  RteVec3 lightPos = rteVec3(light.x, light.y, light.z);
  RteVec3 rel = rteSub(p, lightPos);
  float r = rteLength(rel);
  float ballRadius = rteCellBallRadius(sx, sy, sz);
  float directFluence = rteDirectFluencePoint(p, light, tau, sx, sy, sz);

  float kappa[5];
  float gamma = rtePhaseKernel(phaseTable, g, kappa);
  int isotropic = RTE_FABS(gamma) < 1.0e-6f;
  RteVec3 omegaX = r > 0.0f ? rteVec3(rel.x / r, rel.y / r, rel.z / r) : rteVec3(0.0f, 0.0f, 1.0f);

  /* diffusion guess (infinite medium, eq. 9, modulated by the local properties) */
  float sigmaTr = sigmaT * (1.0f - albedo * g);
  float rr = RTE_FMAX(r, ballRadius);
  float decay = light.intensity * RTE_EXP(-tauE);
  float phiDiffusion = 3.0f * sigmaTr * decay / rr;
  float eDiffusion = decay * (tauE + 1.0f) / (rr * rr);
  /* Diffusion describes the total radiance; subtracting the direct part leaves the media term.
   * It is trustworthy only where scattering dominates, so the guess is weighted by the local
   * albedo (exact at a = 0, where there is no media term, and at a -> 1). */
  float isotropicPart = albedo * (phiDiffusion - directFluence) / (4.0f * RTE_PI);
  float vectorPart = albedo * 3.0f * (eDiffusion - directFluence) / (4.0f * RTE_PI);

  float q[RTE_NUM_DIRS];
  float midpointSum = 0.0f;
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    float len;
    RteVec3 w = rteDirectionVector(e, sx, sy, sz, &len);
    /* the direct light at the step's midpoint */
    RteVec3 m = rteAddScaled(p, w, -0.5f * len);
    RteVec3 relM = rteSub(m, lightPos);
    float rM = rteLength(relM);
    RteVec3 omegaM = rM > 0.0f ? rteVec3(relM.x / rM, relM.y / rM, relM.z / rM) : omegaX;
    float tauM = RTE_FMAX(0.0f, tau - sigmaT * 0.5f * len * rteDot(omegaX, w));
    float phiCell = rteDirectCellFluence(light.intensity, tauM, sigmaT,
      rteInverseSquareBallAverage(rM, ballRadius), omegaM, sx, sy, sz);
    float weight;
    if (isotropic)
    {
      weight = 1.0f / 12.0f;
    }
    else
    {
      float weights[RTE_NUM_DIRS];
      rtePhaseWeightsToward(omegaM, gamma, sx, sy, sz, weights);
      weight = weights[e];
    }
    q[e] = rteOpacity(sigmaT, len) * albedo * phiCell * weight / RTE_DIR_WEIGHT;
    midpointSum += phiCell * weight;
  }
  /* The midpoints give each direction its share; the total is what the direct light loses in
   * this point's cell, sigma_s phi_cell V (rteMediaBalancePoint's beam power of Q), so the
   * power handed from the direct to the media term is exactly the scattered part of the
   * direct light's collisions, near the light and in thick cells too. */
  float phiHere = rteDirectCellFluence(light.intensity, tau, sigmaT,
    rteInverseSquareBallAverage(r, ballRadius), omegaX, sx, sy, sz);
  float scale = midpointSum > 0.0f ? phiHere / midpointSum : 0.0f;
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    float len;
    RteVec3 w = rteDirectionVector(e, sx, sy, sz, &len);
    float qe = q[e] * scale;
    float lm = isotropicPart + vectorPart * rteDot(omegaX, w);
    source[e] += qe;
    guess[e] += RTE_FMAX(lm, qe);
  }
  return directFluence;
}

#endif /* RTE_PHYSICS_MARCHING_H */
