/*
 * rte/DecadeBins.h -- the decade bin of a value for the per-decade stopping test
 * (rte/Stages.h, StoppingTest::Decades), written once for the host's sums (AccumulateDecades)
 * and a device's (the CUDA backend's IterationSession::AccumulateDecadeSums).
 *
 * Compiled as C++ and CUDA C++ (rte/Portability.h). It works in double, so an OpenCL device
 * would need cl_khr_fp64 to use it; the OpenCL backend keeps the host's sums.
 */
#ifndef RTE_DECADE_BINS_H
#define RTE_DECADE_BINS_H

#include "rte/Portability.h"

/* Bins of floor(log10 v) for v in 1e-45 .. 1e38 (every positive finite float). */
#define RTE_DECADE_BINS 84
#define RTE_DECADE_LOWEST_EXPONENT (-45)
/* The decades below the brightest that the test converges (rte::kStoppingDecades). */
#define RTE_STOPPING_DECADES 6

/* The bin of v > 0 (finite): floor(log10 v) - RTE_DECADE_LOWEST_EXPONENT, clamped to the bins.
 * Without a logarithm per point: the binary exponent gives the decade to within one, the table
 * `powers` (powers[b] = 10^(b + RTE_DECADE_LOWEST_EXPONENT), b = 0 .. RTE_DECADE_BINS, computed
 * once on the host, so that every platform compares against the same doubles) settles it. */
RTE_FN int rteDecadeBin(double v, const double* powers)
{
  int e = 0;
  (void)frexp(v, &e); /* v in [2^(e-1), 2^e) */
  int bin = (int)floor((e - 1) * 0.30102999566398120) - RTE_DECADE_LOWEST_EXPONENT;
  bin = bin < 0 ? 0 : (bin > RTE_DECADE_BINS - 1 ? RTE_DECADE_BINS - 1 : bin);
  if (bin + 1 < RTE_DECADE_BINS && v >= powers[bin + 1])
    ++bin;
  else if (bin > 0 && v < powers[bin])
    --bin;
  return bin;
}

#endif /* RTE_DECADE_BINS_H */
