/*
 * rte/Physics.h -- the one source of truth for the equations.
 *
 * Everything here compiles as C++ (CPU backend), OpenCL C 1.2 and CUDA C++ (see
 * rte/Portability.h). A backend adds only the loop or launch around these functions.
 * Equation numbers refer to the paper in shared/seed/paper.txt ("the paper"); derivations
 * and conventions are in docs/Physics.md.
 *
 * Units inside the solver are normalised (see rte/Problem.h): lengths are in units of the
 * smallest grid spacing, powers in units of the strongest light. Every quantity here is
 * therefore O(1) whatever the world units, which keeps float arithmetic safe for spacings
 * from 1e-6 to 1e6 and light powers from 1e-30 to 1e30.
 *
 * Conventions
 *  - Lattice: the points of the (local) grid, index p = (k*ny + j)*nx + i.
 *  - Directions: the 12 FCC neighbour offsets (+-1,+-1,0) and permutations, numbered so that
 *    the opposite of direction d is d^1 (rteDirectionOffset).
 *  - Radiance fields on the lattice are stored direction-major ("SoA"): value(d,p) = f[d*N+p].
 *  - Phase functions P(mu) take mu = dot(incoming propagation dir, outgoing propagation dir).
 */
#ifndef RTE_PHYSICS_H
#define RTE_PHYSICS_H

#ifndef __OPENCL_VERSION__
#include "rte/Portability.h"
#endif

/* Number of discrete directions (FCC neighbours), paper section 3. */
#define RTE_NUM_DIRS 12
#define RTE_PI 3.14159265358979323846f
/* Solid-angle weight of one discrete direction: w = 4*pi/D. */
#define RTE_DIR_WEIGHT (4.0f * RTE_PI / 12.0f)

/* Phase table: for g in [-1,1] at RTE_PHASE_TABLE_SIZE uniform nodes, 5 kernel weights
 * (one per dot-product class 1, 1/2, 0, -1/2, -1) and the Henyey-Greenstein parameter gamma
 * that produced them. Built on the host by rte::BuildPhaseTable (PhaseTable.cpp). */
#define RTE_PHASE_TABLE_SIZE 401
#define RTE_PHASE_TABLE_STRIDE 6

/* Transmittance below which a render ray stops (documented error bound: the light that
 * could still arrive from behind is at most this fraction of the background). */
#define RTE_RENDER_MIN_TRANSMITTANCE 1.0e-6f

typedef struct
{
  float x, y, z;
} RteVec3;

/* Grid geometry as the kernels see it, in solver units. For a distributed run the storage
 * holds the owned z layers plus one ghost layer towards each neighbouring slab. */
typedef struct
{
  int nx, ny, nz;   /* points stored along each axis (nz includes ghost layers)      */
  int kBegin, kEnd; /* owned layers [kBegin, kEnd) of the storage                    */
  int kGlobal;      /* global z index of storage layer 0                             */
  int nzGlobal;     /* number of z layers of the whole grid                          */
  float sx, sy, sz; /* spacing                                                       */
} RteLattice;

/* An isotropic point light: position relative to global grid point (0,0,0), and its radiant
 * intensity Phi0 = P / (4 pi) (normalised). */
typedef struct
{
  float x, y, z;
  float intensity;
} RteLight;

/* A pinhole or parallel camera; all vectors in solver units, relative to grid point 0. */
typedef struct
{
  RteVec3 eye, forward, right, up; /* forward/right/up orthonormal                  */
  float tanHalfAngle;              /* perspective: tan(view angle / 2)              */
  float parallelScale;             /* parallel: half height of the view             */
  int parallel;                    /* 1: parallel projection                        */
  int width, height;               /* image size in pixels                          */
} RteCamera;

/* Scalars every per-point body needs, passed by value to the kernels of each backend. */
typedef struct
{
  RteLattice lat;        /* the stored part of the lattice                                   */
  int uniformAnisotropy; /* 1: anisotropy[0] holds g for every point                         */
  int isotropic;         /* 1: g == 0 everywhere (the isotropic update applies)              */
  int midpoint;          /* 1: midpoint in-scatter quadrature, 0: upstream (the paper's)     */
  int numLights;
  int diffusionGuess;    /* InitialApproximation: 1 start from diffusion, 0 from zero        */
  float marchStep;       /* InitialApproximation: ray-march step (solver units)              */
} RteParams;

/* ------------------------------------------------------------------ small vector helpers */
RTE_FN RteVec3 rteVec3(float x, float y, float z)
{
  RteVec3 v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}
RTE_FN float rteDot(RteVec3 a, RteVec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
RTE_FN RteVec3 rteSub(RteVec3 a, RteVec3 b) { return rteVec3(a.x - b.x, a.y - b.y, a.z - b.z); }
RTE_FN RteVec3 rteAddScaled(RteVec3 a, RteVec3 b, float s)
{
  return rteVec3(a.x + s * b.x, a.y + s * b.y, a.z + s * b.z);
}
RTE_FN float rteLength(RteVec3 a) { return RTE_SQRT(rteDot(a, a)); }

/* ------------------------------------------------------------------ the FCC neighbour table
 * Direction d (0..11): pair = d/2 selects the plane (xy, xz, yz) and whether the two non-zero
 * components have equal (variant 0) or opposite (variant 1) signs; d%2 flips the whole offset,
 * so the opposite direction of d is d^1. All 12 offsets have integer length^2 = 2 (paper Fig. 2,
 * physics notes "The FCC lattice"). */
RTE_FN void rteDirectionOffset(int d, int* ox, int* oy, int* oz)
{
  int pair = d >> 1;
  int plane = pair >> 1;
  int sign = (d & 1) ? -1 : 1;
  int second = (pair & 1) ? -sign : sign;
  *ox = 0;
  *oy = 0;
  *oz = 0;
  if (plane == 0)
  {
    *ox = sign;
    *oy = second;
  }
  else if (plane == 1)
  {
    *ox = sign;
    *oz = second;
  }
  else
  {
    *oy = sign;
    *oz = second;
  }
}

/* Which coordinate plane direction d lies in: 0 = xy, 1 = xz, 2 = yz. */
RTE_FN int rteDirectionPlane(int d) { return d >> 2; }

/* Dot-product class of two lattice directions: the nominal unit directions have dot products
 * 1, 1/2, 0, -1/2, -1 (class 0..4; multiplicities 1, 4, 2, 4, 1). */
RTE_FN int rteDotClass(int d, int e)
{
  int ax, ay, az, bx, by, bz;
  rteDirectionOffset(d, &ax, &ay, &az);
  rteDirectionOffset(e, &bx, &by, &bz);
  return 2 - (ax * bx + ay * by + az * bz);
}

/* Physical unit vector and length of lattice step d for spacing (sx,sy,sz). For a cubic grid
 * every step has length sqrt(2)*s; for non-cubic spacing the steps of the three planes differ. */
RTE_FN RteVec3 rteDirectionVector(int d, float sx, float sy, float sz, float* length)
{
  int ox, oy, oz;
  rteDirectionOffset(d, &ox, &oy, &oz);
  RteVec3 v = rteVec3((float)ox * sx, (float)oy * sy, (float)oz * sz);
  float len = rteLength(v);
  *length = len;
  return rteVec3(v.x / len, v.y / len, v.z / len);
}

/* Length of a lattice step in each plane (xy, xz, yz). */
RTE_FN void rtePlaneStepLengths(float sx, float sy, float sz, float* stepLength)
{
  stepLength[0] = RTE_SQRT(sx * sx + sy * sy);
  stepLength[1] = RTE_SQRT(sx * sx + sz * sz);
  stepLength[2] = RTE_SQRT(sy * sy + sz * sz);
}

/* ------------------------------------------------------------------ opacity (paper eq. 2)
 * alpha = 1 - exp(-sigma_t * Delta), evaluated without cancellation for tiny optical depths
 * (a series below 1e-3) so that alpha -> sigma_t*Delta as it should. */
RTE_FN float rteOpacity(float sigmaT, float length)
{
  float x = sigmaT * length;
  if (x < 1.0e-3f)
  {
    return x * (1.0f - x * (0.5f - x * (1.0f / 6.0f)));
  }
  return 1.0f - RTE_EXP(-x);
}

/* Opacities of the three plane step lengths at one point. */
RTE_FN void rtePlaneOpacities(float sigmaT, const float* stepLength, float* alpha)
{
  alpha[0] = rteOpacity(sigmaT, stepLength[0]);
  alpha[1] = rteOpacity(sigmaT, stepLength[1]);
  alpha[2] = rteOpacity(sigmaT, stepLength[2]);
}

/* ------------------------------------------------------------------ phase function
 * Henyey-Greenstein, normalised over the sphere: int P dOmega = 1. */
RTE_FN float rteHenyeyGreenstein(float mu, float g)
{
  float denom = 1.0f + g * g - 2.0f * g * mu;
  denom = RTE_FMAX(denom, 1.0e-12f);
  return (1.0f - g * g) / (4.0f * RTE_PI * denom * RTE_SQRT(denom));
}

/* Look up the discretised kernel for anisotropy g: kappa[k] for dot class k, normalised so that
 * sum_k mult_k*kappa_k = 1 (energy conservation, sum_e w P_de = 1) and sum_k mult_k*mu_k*kappa_k
 * = g (the mean cosine is kept); see rte::BuildPhaseTable. Both moments are linear in kappa, so
 * linear interpolation between table nodes keeps them exactly. Returns the HG parameter gamma
 * whose samples gave this kernel (used where directions are continuous). */
RTE_HOT_FN float rtePhaseKernel(const RTE_CONSTANT float* table, float g, float* kappa)
{
  float t = (g + 1.0f) * 0.5f * (float)(RTE_PHASE_TABLE_SIZE - 1);
  t = RTE_FMIN(RTE_FMAX(t, 0.0f), (float)(RTE_PHASE_TABLE_SIZE - 1));
  int i = (int)RTE_FLOOR(t);
  if (i > RTE_PHASE_TABLE_SIZE - 2)
  {
    i = RTE_PHASE_TABLE_SIZE - 2;
  }
  float f = t - (float)i;
  const RTE_CONSTANT float* a = table + i * RTE_PHASE_TABLE_STRIDE;
  const RTE_CONSTANT float* b = a + RTE_PHASE_TABLE_STRIDE;
  for (int k = 0; k < 5; ++k)
  {
    kappa[k] = a[k] + f * (b[k] - a[k]);
  }
  return a[5] + f * (b[5] - a[5]);
}

/* Normalised weights for scattering between the continuous direction u and the 12 lattice
 * directions: weight_d = HG(dot(u, omega_d); gamma) / sum_e HG(dot(u, omega_e); gamma), so
 * sum_d weight_d = 1. With u the incoming direction these distribute light scattered out of a
 * beam along u over the 12 directions (the source Q); with u = -view they gather the media
 * radiance scattered towards the eye (rendering). */
RTE_FN void rtePhaseWeightsToward(RteVec3 u, float gamma, float sx, float sy, float sz,
                                  float* weight)
{
  float sum = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    float len;
    RteVec3 w = rteDirectionVector(d, sx, sy, sz, &len);
    weight[d] = rteHenyeyGreenstein(rteDot(u, w), gamma);
    sum += weight[d];
  }
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    weight[d] /= sum;
  }
}

/* ------------------------------------------------------------------ the iteration (eq. 10)
 * In-scattered radiance S_e = sum_d w I_d P(omega_d, omega_e) = sum_d kappa[class(d,e)] I_d.
 * Written as the total plus corrections so that it costs about 10 operations a direction. */
RTE_HOT_FN void rteInScatter(const float* kappa, const float* incoming, float* inScattered)
{
  float total = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    total += incoming[d];
  }
  /* near[e]: sum of the 4 directions at dot 1/2 from e. */
  float nearSum[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    float s = 0.0f;
    RTE_UNROLL
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      if (rteDotClass(d, e) == 1)
      {
        s += incoming[d];
      }
    }
    nearSum[e] = s;
  }
  float c0 = kappa[0] - kappa[2];
  float c1 = kappa[1] - kappa[2];
  float c3 = kappa[3] - kappa[2];
  float c4 = kappa[4] - kappa[2];
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    int o = e ^ 1;
    /* the directions at dot -1/2 from e are those at dot +1/2 from its opposite */
    inScattered[e] = kappa[2] * total + c0 * incoming[e] + c4 * incoming[o] + c1 * nearSum[e] +
      c3 * nearSum[o];
  }
}

/* Opacity of the half step between the domain boundary and a boundary point: the lattice
 * points sit half a cell inside the domain, so light entering from the vacuum crosses only
 * half a step of medium before reaching them: 1 - e^(-tau/2) = 1 - sqrt(1 - alpha). */
RTE_HOT_FN float rteHalfStepOpacity(float alpha) { return 1.0f - RTE_SQRT(1.0f - alpha); }

/* The half step's opacity and the factor on the source gathered along it (h / alpha; 0 where
 * alpha = 0, where there is no source either), per plane of directions. Written without
 * branches: a point's inflow directions then only select among these values, which keeps the
 * update one straight-line body for SIMD across points (CPU backend). */
RTE_HOT_FN void rteHalfStepTerms(const float* alpha, float* halfAlpha, float* halfScale)
{
  RTE_UNROLL
  for (int c = 0; c < 3; ++c)
  {
    float h = rteHalfStepOpacity(alpha[c]);
    float positive = alpha[c] > 0.0f ? 1.0f : 0.0f;
    float safe = alpha[c] > 0.0f ? alpha[c] : 1.0f;
    halfAlpha[c] = h;
    halfScale[c] = positive * (h / safe);
  }
}

/* One Jacobi update of the media radiance at a point, the paper's eq. 10:
 *   L_e = (1 - alpha_e) I_e + alpha_e a S_e + Q_e,
 * with alpha_e the opacity over the step of direction e, a the albedo, S_e the in-scattered
 * radiance and Q_e the single-scattered direct light (the volumetric source).
 * The in-scattering happens along the whole step, so S is evaluated from the radiance at the
 * step's midpoint, M_d = (I_d + L_d)/2, with L_d the point's own radiance of the previous
 * iterate ("midpoint quadrature", second order). midpoint == 0 gives M = I, the paper's
 * literal form ("upstream quadrature", first order). docs/Physics.md compares both
 * with Monte Carlo. For the directions in `inflowMask` (upstream neighbour outside: vacuum,
 * I = 0) the step inside the medium is half as long (rteHalfStepOpacity), and so are the
 * in-scattering and the source gathered along it. */
RTE_HOT_FN void rteTransportUpdate(const float* incoming, const float* previous, int midpoint,
                               const float* source, const float* alpha, float albedo,
                               const float* kappa, int inflowMask, float* outgoing)
{
  float mid[RTE_NUM_DIRS], inScattered[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    mid[d] = midpoint ? 0.5f * (incoming[d] + previous[d]) : incoming[d];
  }
  rteInScatter(kappa, mid, inScattered);
  float halfAlpha[3], halfScale[3];
  rteHalfStepTerms(alpha, halfAlpha, halfScale);
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    int plane = rteDirectionPlane(e);
    int halfStep = (inflowMask >> e) & 1;
    float a = halfStep ? halfAlpha[plane] : alpha[plane];
    float q = halfStep ? source[e] * halfScale[plane] : source[e];
    outgoing[e] = (1.0f - a) * incoming[e] + a * albedo * inScattered[e] + q;
  }
}

/* The same for isotropic scattering (kappa = 1/12 for every class): S_e is the mean of M. */
RTE_HOT_FN void rteTransportUpdateIsotropic(const float* incoming, const float* previous,
                                        int midpoint, const float* source, const float* alpha,
                                        float albedo, int inflowMask, float* outgoing)
{
  float total = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    total += midpoint ? 0.5f * (incoming[d] + previous[d]) : incoming[d];
  }
  float mean = total * (1.0f / 12.0f);
  float halfAlpha[3], halfScale[3];
  rteHalfStepTerms(alpha, halfAlpha, halfScale);
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    int plane = rteDirectionPlane(e);
    int halfStep = (inflowMask >> e) & 1;
    float a = halfStep ? halfAlpha[plane] : alpha[plane];
    float q = halfStep ? source[e] * halfScale[plane] : source[e];
    outgoing[e] = (1.0f - a) * incoming[e] + a * albedo * mean + q;
  }
}

/* Gather the incoming radiance I_d = L^(p - step_d)(omega_d) for point (i,j,k) of the storage;
 * 0 from outside the stored lattice (vacuum boundary; at slab boundaries the storage holds a
 * ghost layer, so "outside" is the outside of the whole volume). Returns the mask of the
 * directions whose upstream neighbour is outside (bit d). */
RTE_FN int rteGatherIncoming(const RTE_GLOBAL float* radiance, RteLattice lat, int i, int j,
                             int k, float* incoming)
{
  long n = (long)lat.nx * (long)lat.ny * (long)lat.nz;
  int inflow = 0;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    int ox, oy, oz;
    rteDirectionOffset(d, &ox, &oy, &oz);
    int qi = i - ox, qj = j - oy, qk = k - oz;
    float v = 0.0f;
    if (qi >= 0 && qi < lat.nx && qj >= 0 && qj < lat.ny && qk >= 0 && qk < lat.nz)
    {
      v = radiance[(long)d * n + ((long)qk * lat.ny + qj) * lat.nx + qi];
    }
    else
    {
      inflow |= 1 << d;
    }
    incoming[d] = v;
  }
  return inflow;
}

/* ------------------------------------------------------------------ outputs and bookkeeping
 * Media fluence at p: phi_m = w sum_d (I_d + L_d) / 2. I_d is the radiance one step upstream
 * of p and L_d the radiance at p; their mean is the radiance at the step's midpoint, and the 12
 * midpoints are symmetric about p, so this is a second-order estimate of the fluence at p
 * (and its absorption sigma_a phi_m V matches the discrete absorption to second order). */
RTE_FN float rteMediaFluencePoint(const float* incoming, const float* outgoing)
{
  float s = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    s += incoming[d] + outgoing[d];
  }
  return 0.5f * RTE_DIR_WEIGHT * s;
}

/* Discrete energy bookkeeping of eq. 10 at one point. A beam of direction e at a point of
 * cell volume V carries the power B_e L_e with B_e = w V sigma_t / alpha_e (-> w V / Delta_e in
 * a void): in an infinite medium the radiance of eq. 10 is the exact L, whose collision rate
 * density is sigma_t L. Per point:
 *   absorbed = sum_e B_e alpha_e (I_e - a S_e)        (removed from the beams minus re-emitted)
 *   escaped  = sum_e B_e L_e  over e whose downstream neighbour is outside
 *   source   = sum_e B_e Q_e
 * (with the half-step opacity and source for the directions in inflowMask, as in the update)
 * In a homogeneous medium the B_e are the same everywhere, the transport terms telescope, and
 * at convergence sum(source) = sum(absorbed) + sum(escaped) exactly. `outsideMask` has bit e
 * set when p + step_e is outside the stored lattice. */
/* The power one unit of source Q_e injects per sweep into direction e at a point: B_e times
 * the share of the step inside the medium (the half step for a direction entering from the
 * vacuum, as in rteTransportUpdate); B_e = w V sigma_t / alpha_e (w V / Delta_e in a void) is
 * the beam factor of rteMediaBalancePoint. */
RTE_FN float rteSourceBeamPower(float sigmaT, float stepLength, float cellVolume, int halfStep)
{
  float alpha = rteOpacity(sigmaT, stepLength);
  float beam = RTE_DIR_WEIGHT * cellVolume * (alpha > 0.0f ? sigmaT / alpha : 1.0f / stepLength);
  if (halfStep)
  {
    beam *= alpha > 0.0f ? rteHalfStepOpacity(alpha) / alpha : 0.0f;
  }
  return beam;
}

RTE_FN void rteMediaBalancePoint(const float* incoming, const float* outgoing, int midpoint,
                                 const float* source, int inflowMask, int outsideMask,
                                 float sigmaT, float albedo, const float* kappa,
                                 const float* stepLength, float cellVolume, float* absorbed,
                                 float* escaped, float* sourcePower)
{
  float mid[RTE_NUM_DIRS], inScattered[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    mid[d] = midpoint ? 0.5f * (incoming[d] + outgoing[d]) : incoming[d];
  }
  rteInScatter(kappa, mid, inScattered);
  float ab = 0.0f, es = 0.0f, sp = 0.0f;
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    int plane = rteDirectionPlane(e);
    float alpha = rteOpacity(sigmaT, stepLength[plane]);
    float beam = rteSourceBeamPower(sigmaT, stepLength[plane], cellVolume, 0);
    float a = alpha;
    if (inflowMask & (1 << e))
    {
      /* the half step from the domain boundary (as in rteTransportUpdate) */
      a = rteHalfStepOpacity(alpha);
    }
    ab += beam * a * (incoming[e] - albedo * inScattered[e]);
    sp += rteSourceBeamPower(sigmaT, stepLength[plane], cellVolume, (inflowMask >> e) & 1) *
      source[e];
    if (outsideMask & (1 << e))
    {
      es += beam * outgoing[e];
    }
  }
  *absorbed = ab;
  *escaped = es;
  *sourcePower = sp;
}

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

/* Continuous index along one axis, clamped to the points; base index and fraction. */
RTE_FN int rteAxisCell(float x, float s, int n, float* frac)
{
  float u = x / s;
  u = RTE_FMIN(RTE_FMAX(u, 0.0f), (float)(n - 1));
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

/* Trilinear sample of component c of an interleaved field with `stride` components. The z
 * axis is sampled in storage coordinates: pass z relative to storage layer 0. */
RTE_FN float rteSampleTrilinear(const RTE_GLOBAL float* field, int stride, int c, RteVolume vol,
                                RteVec3 x)
{
  float fx, fy, fz;
  int i = rteAxisCell(x.x, vol.sx, vol.nx, &fx);
  int j = rteAxisCell(x.y, vol.sy, vol.ny, &fy);
  int k = rteAxisCell(x.z, vol.sz, vol.nz, &fz);
  int di = vol.nx > 1 ? 1 : 0;
  int dj = vol.ny > 1 ? vol.nx : 0;
  long dk = vol.nz > 1 ? (long)vol.nx * vol.ny : 0;
  long p = ((long)k * vol.ny + j) * vol.nx + i;
  const RTE_GLOBAL float* f = field + c;
  float c00 = f[p * stride] + fx * (f[(p + di) * stride] - f[p * stride]);
  float c10 = f[(p + dj) * stride] + fx * (f[(p + dj + di) * stride] - f[(p + dj) * stride]);
  float c01 = f[(p + dk) * stride] + fx * (f[(p + dk + di) * stride] - f[(p + dk) * stride]);
  float c11 = f[(p + dk + dj) * stride] +
    fx * (f[(p + dk + dj + di) * stride] - f[(p + dk + dj) * stride]);
  float c0 = c00 + fy * (c10 - c00);
  float c1 = c01 + fy * (c11 - c01);
  return c0 + fz * (c1 - c0);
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
  /* point value of the direct fluence; at the light itself the cell average (finite) */
  float invR2 = r > 1.0e-6f * ballRadius ? 1.0f / (r * r)
                                         : rteInverseSquareBallAverage(r, ballRadius);
  float directFluence = light.intensity * RTE_EXP(-tau) * invR2;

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
    float st = rteSampleTrilinear(sigmaT, 1, 0, rp.vol, xs);
    if (!(st > 0.0f))
    {
      continue;
    }
    float a = rteSampleTrilinear(albedo, 1, 0, rp.vol, xs);
    float g = rp.uniformAnisotropy ? anisotropy[0] : rteSampleTrilinear(anisotropy, 1, 0, rp.vol, xs);
    float sIn = rteSampleTrilinear(mediaView, 1, 0, rp.vol, xs);
    for (int l = 0; l < rp.numLights; ++l)
    {
      float tau = rteSampleTrilinear(opticalDepth, rp.numLights, l, rp.vol, xs);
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

/* ------------------------------------------------------------------ per-point bodies
 * What every backend runs for one lattice point or pixel: the CPU backend loops over them, the
 * OpenCL and CUDA kernels call them once per work item / thread. Indices are storage indices
 * p = (k*ny + j)*nx + i of the stored (local) lattice. */

RTE_FN void rteStorageIndex(long p, RteLattice lat, int* i, int* j, int* k)
{
  long layer = (long)lat.nx * (long)lat.ny;
  *k = (int)(p / layer);
  long r = p - (long)(*k) * layer;
  *j = (int)(r / lat.nx);
  *i = (int)(r - (long)(*j) * lat.nx);
}

/* InitialApproximation at point p: ray march every light through the whole grid's march field
 * ((sigma_t, sigma_e) interleaved), then the direct fluence, optical depths, source and guess. */
RTE_FN void rteInitialApproximationAt(long p, RteParams prm, const RTE_GLOBAL float* extinction,
                                      const RTE_GLOBAL float* albedo,
                                      const RTE_GLOBAL float* anisotropy,
                                      const RTE_GLOBAL float* march,
                                      const RTE_GLOBAL RteLight* lights,
                                      const RTE_CONSTANT float* phaseTable,
                                      RTE_GLOBAL float* direct, RTE_GLOBAL float* depth,
                                      RTE_GLOBAL float* source, RTE_GLOBAL float* guess)
{
  RteLattice lat = prm.lat;
  long n = (long)lat.nx * (long)lat.ny * (long)lat.nz;
  int i, j, k;
  rteStorageIndex(p, lat, &i, &j, &k);
  RteVolume whole;
  whole.nx = lat.nx;
  whole.ny = lat.ny;
  whole.nz = lat.nzGlobal;
  whole.sx = lat.sx;
  whole.sy = lat.sy;
  whole.sz = lat.sz;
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
    rteMarchOpticalDepth(march, whole, rteVec3(light.x, light.y, light.z), x, prm.marchStep,
                         &tau, &tauE);
    fluence += rteInitialApproximationPoint(x, extinction[p], albedo[p], g, light, tau, tauE,
                                            lat.sx, lat.sy, lat.sz, phaseTable, q, guessHere);
    depth[p * prm.numLights + l] = tau;
  }
  direct[p] = fluence;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    source[(long)d * n + p] = q[d];
    guess[(long)d * n + p] = prm.diffusionGuess ? guessHere[d] : 0.0f;
  }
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
  long n = (long)lat.nx * (long)lat.ny * (long)lat.nz;
  long p = ((long)k * lat.ny + j) * lat.nx + i;
  float incoming[RTE_NUM_DIRS], previous[RTE_NUM_DIRS], q[RTE_NUM_DIRS], out[RTE_NUM_DIRS];
  int inflow = rteGatherIncoming(cur, lat, i, j, k, incoming);
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    previous[d] = cur[(long)d * n + p];
    q[d] = source[(long)d * n + p];
  }
  float stepLength[3], alpha[3];
  rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
  rtePlaneOpacities(extinction[p], stepLength, alpha);
  if (prm.isotropic)
  {
    rteTransportUpdateIsotropic(incoming, previous, prm.midpoint, q, alpha, albedo[p], inflow,
                                out);
  }
  else
  {
    float kappa[5];
    rtePhaseKernel(phaseTable, prm.uniformAnisotropy ? anisotropy[0] : anisotropy[p], kappa);
    rteTransportUpdate(incoming, previous, prm.midpoint, q, alpha, albedo[p], kappa, inflow, out);
  }
  float ch = 0.0f, mag = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    next[(long)d * n + p] = out[d];
    ch += RTE_FABS(out[d] - previous[d]);
    mag += out[d];
  }
  *change = ch;
  *magnitude = mag;
}

/* The same by storage index (for backends that enumerate points linearly). */
RTE_FN void rteIteratePoint(long p, RteParams prm, const RTE_GLOBAL float* cur,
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
RTE_FN float rteMediaViewAt(long p, RteParams prm, RteCamera cam,
                            const RTE_GLOBAL float* radiance, const RTE_GLOBAL float* anisotropy,
                            const RTE_CONSTANT float* phaseTable)
{
  RteLattice lat = prm.lat;
  long n = (long)lat.nx * (long)lat.ny * (long)lat.nz;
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
    rad[d] = radiance[(long)d * n + p];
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
  RteVolume whole = rp.vol;
  whole.nz = lat.nzGlobal;
  rteDomainBox(whole, &rp.globalLo, &rp.globalHi);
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
  long pix = (long)py * cam.width + px;
  radiance[pix] = L;
  opacity[pix] = A;
}

#endif /* RTE_PHYSICS_H */
