/*
 * rte/physics/Transport.h -- the iteration (paper eq. 10): in-scattering, the transport update, the media fluence and the discrete energy balance.
 * Part of rte/Physics.h (the one source of truth for the equations; conventions there), in the
 * same C subset for C++, OpenCL C and CUDA (rte/Portability.h).
 */
#ifndef RTE_PHYSICS_TRANSPORT_H
#define RTE_PHYSICS_TRANSPORT_H

#ifndef __OPENCL_VERSION__
#include "rte/physics/Phase.h"
#endif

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

/* Eq. 10 for one direction e once its in-scattered radiance S_e is known:
 *   L_e = (1 - alpha_e) I_e + alpha_e a S_e + Q_e,
 * with the half step (rteHalfStepTerms) where e is an inflow direction of the point. The one
 * place this sum is written: rteTransportUpdate and rteTransportUpdateIsotropic differ only in
 * how they get S. */
RTE_HOT_FN float rteTransportOutgoing(int e, const float* incoming, const float* source,
                                      const float* alpha, const float* halfAlpha,
                                      const float* halfScale, float albedo, int inflowMask,
                                      float scattered)
{
  int plane = rteDirectionPlane(e);
  int halfStep = (inflowMask >> e) & 1;
  float a = halfStep ? halfAlpha[plane] : alpha[plane];
  float q = halfStep ? source[e] * halfScale[plane] : source[e];
  return (1.0f - a) * incoming[e] + a * albedo * scattered + q;
}

/* In-scatter rules (RteParams.inScatterRule): how the radiance the in-scattering gathers along
 * a step is weighted, M_d = w I_d + (1 - w) L_d (I_d upstream, L_d the point's own previous
 * radiance). */
#define RTE_INSCATTER_UPSTREAM 0 /* w = 1: M = I, the paper's literal eq. 10 (first order)       */
#define RTE_INSCATTER_MIDPOINT 1 /* w = 1/2: the step's midpoint (second order)                 */
#define RTE_INSCATTER_THICK 2    /* w from rteThickStepWeight: the midpoint rule where a step is
                                  * thin, less of the upstream radiance where it is thick       */

/* The weight w(tau) of the upstream radiance for a step of optical depth tau = -ln(1 - alpha),
 * chosen so that the update's diffusion limit does not depend on tau. A plane wave
 * L_e ~ exp(-kappa n.x) solves the update when
 *     (alpha a / 12) sum_e (w u_e + 1 - w) / (1 - (1 - alpha) u_e) = 1,   u_e = exp(kappa l n.omega_e);
 * to second order in kappa l this gives kappa^2 l^2 = 3 (1 - a) / (a [w/2 + b/2 + b^2 + w b]),
 * b = (1 - alpha) / alpha. With w = 1/2 (midpoint) the bracket tends to 1/tau^2 for thin steps
 * (kappa^2 = 3 (1 - a) sigma^2 / a, the lattice's own thin-step limit) but to 1/4 for thick
 * ones: a step of 7 mean free paths then decays at 0.3x the exact rate (docs/accuracy/
 * planewave.txt), because light crosses at least one lattice step per scattering. Solving the
 * bracket = 1/tau^2 for w,
 *     w = (1/tau^2 - b/2 - b^2) / (1/2 + b),
 * keeps the thin-step limit for every tau: w = 1/2 - tau/6 + O(tau^3) for thin steps (the series
 * below tau = 0.1, where the closed form cancels), 0.29 at tau = 1.41, 2/tau^2 for thick steps.
 * The exact dispersion relation (Examples/analysis/thick_step_planewave.py) then gives
 * 1.00-1.02x the thin lattice's decay constant up to tau = 2.8 at albedo 0.5-0.99, 0.88-0.98x
 * at 7.07 (the midpoint rule: 0.63-0.88x and 0.28-0.43x). w is kept at or above
 * RTE_THICK_STEP_MIN_WEIGHT (reached at tau = 10): with w -> 0 the point's radiance is set by
 * a part w of its in-scattering, and float rounding, amplified by up to 1 / w, stalled the
 * iteration at albedo 1, tau 42. */
#define RTE_THICK_STEP_MIN_WEIGHT 0.02f
RTE_HOT_FN float rteThickStepWeight(float alpha)
{
  if (!(alpha > 0.0f))
  {
    return 0.5f;
  }
  if (alpha >= 1.0f)
  {
    return RTE_THICK_STEP_MIN_WEIGHT;
  }
  float tau = -RTE_LOG(1.0f - alpha);
  if (tau < 0.1f)
  {
    return 0.5f - tau * (1.0f / 6.0f) + tau * tau * tau * (1.0f / 103.0f);
  }
  float b = (1.0f - alpha) / alpha;
  float w = (1.0f / (tau * tau) - 0.5f * b - b * b) / (0.5f + b);
  return RTE_FMIN(0.5f, RTE_FMAX(RTE_THICK_STEP_MIN_WEIGHT, w));
}

/* The weight of the upstream radiance per plane of directions for an in-scatter rule. */
RTE_HOT_FN void rteInScatterWeights(int rule, const float* alpha, float* weight)
{
  RTE_UNROLL
  for (int c = 0; c < 3; ++c)
  {
    weight[c] = rule == RTE_INSCATTER_UPSTREAM ? 1.0f
      : (rule == RTE_INSCATTER_THICK ? rteThickStepWeight(alpha[c]) : 0.5f);
  }
}

/* ThickStep's implicit isotropic step. With w small (thick steps) the point's own radiance L
 * feeds its in-scattering with weight (1 - w) alpha a ~ a, so a Jacobi sweep would relax it by
 * that factor per sweep (0.98 at tau = 14, albedo 0.99: hundreds of sweeps, and not a smooth
 * mode the diffusion correction could remove). This solves the isotropic part of that
 * self-coupling at the point exactly: an isotropic change D of L changes every M_d by
 * (1 - w_d) D, every S_e by about cw D (cw = mean (1 - w_d); the kernel's rows sum to 1) and so
 * L_e by alpha_e a cw D. With d the mean change of the Jacobi sweep, the consistent change is
 * D = d / (1 - a cw mean_e alpha_e), added as alpha_e a cw D to each direction. At the fixed
 * point d = 0: the iteration converges to the same solution, only faster. */
RTE_HOT_FN void rteImplicitMeanStep(const float* previous, const float* weight,
                                    const float* alpha, const float* halfAlpha, float albedo,
                                    int inflowMask, float* outgoing)
{
  /* written without branches or guarded divisions (selects and plain comparisons only), so
   * that the CPU backend's loop over points stays one SIMD body */
  float change = 0.0f, alphaSum = 0.0f, total = 0.0f, lowest = outgoing[0], alphaMax = 0.0f;
  float a[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    change += outgoing[e] - previous[e];
    total += outgoing[e];
    lowest = outgoing[e] < lowest ? outgoing[e] : lowest;
    int plane = rteDirectionPlane(e);
    a[e] = ((inflowMask >> e) & 1) ? halfAlpha[plane] : alpha[plane];
    alphaSum += a[e];
    alphaMax = a[e] > alphaMax ? a[e] : alphaMax;
  }
  float cw = 1.0f - (weight[0] + weight[1] + weight[2]) * (1.0f / 3.0f);
  float gain = albedo * cw;
  /* >= 1 - (1 - RTE_THICK_STEP_MIN_WEIGHT) = 0.02 for w from rteThickStepWeight */
  float denominator = 1.0f - gain * alphaSum * (1.0f / 12.0f);
  denominator = denominator > 1e-3f ? denominator : 1e-3f;
  /* A change within float rounding of the radiance (below 2^-18 of it) is left to the plain
   * sweep: amplified by 1 / denominator every sweep, rounding would otherwise keep the iterate
   * moving at a relative residual of about 5e-8 (measured at albedo 0.99, 64^3), where the
   * plain sweep comes to rest. */
  float active = RTE_FABS(change) > total * 3.8e-6f ? 1.0f : 0.0f;
  float step = active * change * (1.0f / 12.0f) / denominator;
  /* A decrease is limited so that no direction goes below 0: every direction moves by at most
   * gain alphaMax |step|, so |step| <= lowest / (gain alphaMax) keeps them all non-negative (the
   * sweep itself keeps every direction non-negative; the fixed point, where step = 0, is not
   * affected). */
  float reach = gain * alphaMax;
  reach = reach > 1e-30f ? reach : 1e-30f;
  float floorStep = -(lowest > 0.0f ? lowest : 0.0f) / reach;
  step = step > floorStep ? step : floorStep;
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    float v = outgoing[e] + a[e] * gain * step;
    outgoing[e] = v > 0.0f ? v : 0.0f;
  }
}

/* One Jacobi update of the media radiance at a point, the paper's eq. 10:
 *   L_e = (1 - alpha_e) I_e + alpha_e a S_e + Q_e,
 * with alpha_e the opacity over the step of direction e, a the albedo, S_e the in-scattered
 * radiance and Q_e the single-scattered direct light (the volumetric source).
 * The in-scattering happens along the whole step, so S is evaluated from the radiance at the
 * step's midpoint, M_d = (I_d + L_d)/2, with L_d the point's own radiance of the previous
 * iterate ("midpoint quadrature", second order); in general M_d = w I_d + (1 - w) L_d with
 * w = weight[plane of d] (rteInScatterWeights: 1 gives M = I, the paper's literal form,
 * "upstream quadrature", first order; rteThickStepWeight for thick steps). docs/Physics.md
 * compares them with Monte Carlo. For the directions in `inflowMask` (upstream neighbour outside: vacuum,
 * I = 0) the step inside the medium is half as long (rteHalfStepOpacity), and so are the
 * in-scattering and the source gathered along it. implicitMean: rteImplicitMeanStep after the
 * update (ThickStep). */
RTE_HOT_FN void rteTransportUpdate(const float* incoming, const float* previous,
                               const float* weight, int implicitMean, const float* source,
                               const float* alpha, float albedo, const float* kappa,
                               int inflowMask, float* outgoing)
{
  float mid[RTE_NUM_DIRS], inScattered[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    float w = weight[rteDirectionPlane(d)];
    mid[d] = w * incoming[d] + (1.0f - w) * previous[d];
  }
  rteInScatter(kappa, mid, inScattered);
  float halfAlpha[3], halfScale[3];
  rteHalfStepTerms(alpha, halfAlpha, halfScale);
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    outgoing[e] = rteTransportOutgoing(e, incoming, source, alpha, halfAlpha, halfScale, albedo,
                                       inflowMask, inScattered[e]);
  }
  if (implicitMean)
  {
    rteImplicitMeanStep(previous, weight, alpha, halfAlpha, albedo, inflowMask, outgoing);
  }
}

/* The same for isotropic scattering (kappa = 1/12 for every class): S_e is the mean of M. */
RTE_HOT_FN void rteTransportUpdateIsotropic(const float* incoming, const float* previous,
                                        const float* weight, int implicitMean,
                                        const float* source, const float* alpha, float albedo,
                                        int inflowMask, float* outgoing)
{
  float total = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    float w = weight[rteDirectionPlane(d)];
    total += w * incoming[d] + (1.0f - w) * previous[d];
  }
  float mean = total * (1.0f / 12.0f);
  float halfAlpha[3], halfScale[3];
  rteHalfStepTerms(alpha, halfAlpha, halfScale);
  RTE_UNROLL
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
  {
    outgoing[e] = rteTransportOutgoing(e, incoming, source, alpha, halfAlpha, halfScale, albedo,
                                       inflowMask, mean);
  }
  if (implicitMean)
  {
    rteImplicitMeanStep(previous, weight, alpha, halfAlpha, albedo, inflowMask, outgoing);
  }
}

/* Gather the incoming radiance I_d = L^(p - step_d)(omega_d) for point (i,j,k) of the storage;
 * 0 from outside the stored lattice (vacuum boundary; at slab boundaries the storage holds a
 * ghost layer, so "outside" is the outside of the whole volume). Returns the mask of the
 * directions whose upstream neighbour is outside (bit d). */
RTE_FN int rteGatherIncoming(const RTE_GLOBAL float* radiance, RteLattice lat, int i, int j,
                             int k, float* incoming)
{
  RteIndex n = (RteIndex)lat.nx * (RteIndex)lat.ny * (RteIndex)lat.nz;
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
      v = radiance[(RteIndex)d * n + ((RteIndex)qk * lat.ny + qj) * lat.nx + qi];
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
 * Media fluence at p: phi_m = w sum_d M_d with M_d = w_d I_d + (1 - w_d) L_d, the radiance the
 * in-scattering gathers (rteTransportUpdate; `weight` per plane from rteInScatterWeights). I_d
 * is the radiance one step upstream of p and L_d the radiance at p. For the midpoint rule
 * (w = 1/2) M is the radiance at the step's midpoint, and the 12 midpoints are symmetric about
 * p, so this is a second-order estimate of the fluence at p (and its absorption
 * sigma_a phi_m V matches the discrete absorption to second order). For the thick-step rule it
 * is the fluence the update scatters (measured against MCX, 2026-12-18: on the light-outside
 * scene L2 6.1 % against 9.9 % for the midpoint mean, absorbed power -2.6 % against -5.1 %). */
RTE_FN float rteMediaFluencePoint(const float* incoming, const float* outgoing,
                                  const float* weight)
{
  float s = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    float w = weight[rteDirectionPlane(d)];
    s += w * incoming[d] + (1.0f - w) * outgoing[d];
  }
  return RTE_DIR_WEIGHT * s;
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

RTE_FN void rteMediaBalancePoint(const float* incoming, const float* outgoing, const float* weight,
                                 const float* source, int inflowMask, int outsideMask,
                                 float sigmaT, float albedo, const float* kappa,
                                 const float* stepLength, float cellVolume, float* absorbed,
                                 float* escaped, float* sourcePower)
{
  float mid[RTE_NUM_DIRS], inScattered[RTE_NUM_DIRS];
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    float w = weight[rteDirectionPlane(d)];
    mid[d] = w * incoming[d] + (1.0f - w) * outgoing[d];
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

#endif /* RTE_PHYSICS_TRANSPORT_H */
