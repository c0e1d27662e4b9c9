/*
 * rte/physics/Phase.h -- the phase function: Henyey-Greenstein and its kernel on the 12 directions.
 * Part of rte/Physics.h (the one source of truth for the equations; conventions there), in the
 * same C subset for C++, OpenCL C and CUDA (rte/Portability.h).
 */
#ifndef RTE_PHYSICS_PHASE_H
#define RTE_PHYSICS_PHASE_H

#ifndef __OPENCL_VERSION__
#include "rte/physics/Lattice.h"
#endif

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

#endif /* RTE_PHYSICS_PHASE_H */
