/*
 * Portability layer for the shared physics header (rte/Physics.h).
 *
 * The equations are written once, in a C subset that compiles as
 *   - C++ (CPU backend, host-side helpers),
 *   - OpenCL C 1.2 (the host concatenates this file, Physics.h and the kernel file),
 *   - CUDA C++ (device functions).
 * This file is the only place that knows which of the three is compiling.
 */
#ifndef RTE_PORTABILITY_H
#define RTE_PORTABILITY_H

/* A signed 64-bit index on every platform: OpenCL C's long is 64 bits, C++'s long only on
 * LP64 systems (32 bits on Windows), long long everywhere. */
#if defined(__OPENCL_VERSION__)
typedef long RteIndex;
#else
typedef long long RteIndex;
#endif

#if defined(__OPENCL_VERSION__)
/* ------------------------------------------------------------ OpenCL C */
#define RTE_FN
#define RTE_HOT_FN
#define RTE_GLOBAL __global
#define RTE_CONSTANT __constant
#define RTE_EXP(x) exp(x)
#define RTE_LOG(x) log(x)
#define RTE_SQRT(x) sqrt(x)
#define RTE_POW(x, y) pow(x, y)
#define RTE_FABS(x) fabs(x)
#define RTE_FMIN(x, y) fmin(x, y)
#define RTE_FMAX(x, y) fmax(x, y)
#define RTE_FLOOR(x) floor(x)
#define RTE_CEIL(x) ceil(x)
#define RTE_ISFINITE(x) isfinite(x)
#define RTE_UNROLL _Pragma("unroll")
#elif defined(__CUDACC__)
/* ------------------------------------------------------------ CUDA */
#define RTE_FN __host__ __device__ inline
#define RTE_HOT_FN __host__ __device__ __forceinline__
#define RTE_GLOBAL
#define RTE_CONSTANT
#define RTE_EXP(x) expf(x)
#define RTE_LOG(x) logf(x)
#define RTE_SQRT(x) sqrtf(x)
#define RTE_POW(x, y) powf(x, y)
#define RTE_FABS(x) fabsf(x)
#define RTE_FMIN(x, y) fminf(x, y)
#define RTE_FMAX(x, y) fmaxf(x, y)
#define RTE_FLOOR(x) floorf(x)
#define RTE_CEIL(x) ceilf(x)
#define RTE_ISFINITE(x) isfinite(x)
#if defined(__CUDA_ARCH__)
#define RTE_UNROLL _Pragma("unroll")
#else /* the host pass of a .cu file: these functions are not hot there */
#define RTE_UNROLL
#endif
#else
/* ------------------------------------------------------------ C++ (CPU) */
#include <math.h>
#define RTE_FN inline
#if defined(__GNUC__)
#define RTE_HOT_FN inline __attribute__((always_inline))
#else
#define RTE_HOT_FN inline
#endif
#define RTE_GLOBAL
#define RTE_CONSTANT
#define RTE_EXP(x) expf(x)
#define RTE_LOG(x) logf(x)
#define RTE_SQRT(x) sqrtf(x)
#define RTE_POW(x, y) powf(x, y)
#define RTE_FABS(x) fabsf(x)
#define RTE_FMIN(x, y) fminf(x, y)
#define RTE_FMAX(x, y) fmaxf(x, y)
#define RTE_FLOOR(x) floorf(x)
#define RTE_CEIL(x) ceilf(x)
#define RTE_ISFINITE(x) isfinite(x)
#if defined(__clang__)
#define RTE_UNROLL _Pragma("unroll")
#elif defined(__GNUC__)
#define RTE_UNROLL _Pragma("GCC unroll 16")
#else
#define RTE_UNROLL
#endif
#endif
/* RTE_HOT_FN marks the per-point functions of the iteration, which must be inlined into the
 * CPU backend's vectorised loop (a call per point there keeps the loop scalar).
 * RTE_UNROLL before a loop over the 12 directions lets the compiler fold the direction
 * tables (rteDirectionOffset, rteDotClass) into constants. */

#endif /* RTE_PORTABILITY_H */
