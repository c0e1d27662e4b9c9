// The CUDA backend: device buffers and kernel launches around the per-point bodies of
// rte/Physics.h (compiled here as __host__ __device__ functions). Nothing here but indexing,
// the residual reduction and memory management.
//
// Device choice: device 0, or RTE_CUDA_DEVICE=N.
#include "rte/Acceleration.h"
#include "rte/Backend.h"
#include "rte/CollidedKernels.h"
#include "rte/DecadeBins.h"
#include "rte/Diffusion.h"
#include "rte/DiffusionKernels.h"
#include "rte/Physics.h"
#include "rte/Stages.h"
#include "rte/SyntheticKernels.h"

#include "../BackendCommon.h"

#include <cuda_runtime.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

namespace rte
{
namespace
{
std::string CudaError(cudaError_t e)
{
  return std::string(cudaGetErrorName(e)) + ": " + cudaGetErrorString(e);
}

#define RTE_CUDA_CHECK(call, what)                                                             \
  do                                                                                           \
  {                                                                                            \
    cudaError_t rteErr = (call);                                                               \
    if (rteErr != cudaSuccess)                                                                 \
    {                                                                                          \
      return Status::Error(rteErr == cudaErrorMemoryAllocation ? ErrorCode::OutOfMemory        \
                                                               : ErrorCode::BackendError,     \
        std::string(what) + ": " + CudaError(rteErr));                                         \
    }                                                                                          \
  } while (0)

// ---------------------------------------------------------------- kernels
constexpr int kBlock = 256;

__global__ void InitialKernel(long long count, long long offset, RteParams prm, const float* extinction,
                              const float* albedo, const float* anisotropy, const float* march,
                              const float* depths, const RteLight* lights,
                              const float* phaseTable, float* direct, float* depth,
                              float* source, float* guess)
{
  const long long gid = static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (gid >= count)
  {
    return;
  }
  rteInitialApproximationAt(gid + offset, prm, extinction, albedo, anisotropy, march, depths,
                            lights, phaseTable, direct, depth, source, guess);
}

// One shell of the propagated optical depths (rtePropagatePointAt): the points
// order[first .. first + count) of the whole grid, for one light (its values at `depths`).
__global__ void PropagateKernel(long long count, long long first, const unsigned* order, RteVolume whole,
                                RteVec3 light, float back, float maxStep, float spread,
                                const float* march, float* depths)
{
  const long long gid = static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (gid >= count)
  {
    return;
  }
  rtePropagatePointAt(static_cast<RteIndex>(order[first + gid]), whole, light, back, maxStep,
                      spread, march, depths);
}

// One thread per point of a row (x), rows of the owned layers in (y, z): no integer division.
// With partials != nullptr each block writes its L1 change and magnitude (summed in a fixed
// order, in double) to partials[2 b], partials[2 b + 1], b its index among all the sweep's
// blocks; ReduceResidualKernel adds them in a fixed order, so the residual has the same bits
// every run (atomics would add the blocks in whatever order they finish).
__global__ void __launch_bounds__(kBlock) IterateKernel(RteParams prm, const float* __restrict__ cur,
                              float* __restrict__ next, const float* __restrict__ source,
                              const float* __restrict__ extinction, const float* __restrict__ albedo,
                              const float* __restrict__ anisotropy,
                              const float* __restrict__ phaseTable, double* partials,
                              int layerOffset)
{
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int j = blockIdx.y * blockDim.y + threadIdx.y;
  const int k = prm.lat.kBegin + layerOffset + blockIdx.z;
  float change = 0.0f, magnitude = 0.0f;
  if (i < prm.lat.nx && j < prm.lat.ny)
  {
    rteIteratePointAt(i, j, k, prm, cur, next, source, extinction, albedo, anisotropy,
                      phaseTable, &change, &magnitude);
  }
  if (partials)
  {
    for (int o = 16; o > 0; o >>= 1)
    {
      change += __shfl_down_sync(0xffffffffu, change, o);
      magnitude += __shfl_down_sync(0xffffffffu, magnitude, o);
    }
    __shared__ float warpChange[kBlock / 32], warpMagnitude[kBlock / 32];
    const int t = threadIdx.y * blockDim.x + threadIdx.x;
    const int lane = t & 31, warp = t >> 5;
    if (lane == 0)
    {
      warpChange[warp] = change;
      warpMagnitude[warp] = magnitude;
    }
    __syncthreads();
    if (t == 0)
    {
      double c = 0.0, m = 0.0;
      for (int w = 0; w < static_cast<int>((blockDim.x * blockDim.y) >> 5); ++w)
      {
        c += warpChange[w];
        m += warpMagnitude[w];
      }
      const long long b = (static_cast<long long>(layerOffset + blockIdx.z) * gridDim.y + blockIdx.y) *
          gridDim.x + blockIdx.x;
      partials[2 * b] = c;
      partials[2 * b + 1] = m;
    }
  }
}

// The sweep's residual from the blocks' partial sums: one block; thread t adds blocks t,
// t + kReduceThreads, ... in that order, then a tree over the threads: a fixed order.
constexpr int kReduceThreads = 1024;
__global__ void __launch_bounds__(kReduceThreads) ReduceResidualKernel(const double* partials,
                                                                       long long blocks, double* out)
{
  __shared__ double change[kReduceThreads], magnitude[kReduceThreads];
  double c = 0.0, m = 0.0;
  for (long long b = threadIdx.x; b < blocks; b += kReduceThreads)
  {
    c += partials[2 * b];
    m += partials[2 * b + 1];
  }
  change[threadIdx.x] = c;
  magnitude[threadIdx.x] = m;
  __syncthreads();
  for (int s = kReduceThreads / 2; s > 0; s >>= 1)
  {
    if (static_cast<int>(threadIdx.x) < s)
    {
      change[threadIdx.x] += change[threadIdx.x + s];
      magnitude[threadIdx.x] += magnitude[threadIdx.x + s];
    }
    __syncthreads();
  }
  if (threadIdx.x == 0)
  {
    out[0] = change[0];
    out[1] = magnitude[0];
  }
}

// The global index of this thread in a 1-D launch (64-bit: grids of more than 2^31 elements)
__device__ inline long long ThreadIndex()
{
  return static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x;
}

// ---------------------------------------------------------------- the per-decade sums
// (IterationSession::AccumulateDecadeSums) over the mean radiance of points [begin, end):
// the largest value (its bin is the top one: max is exact in any order), then |now - before| and
// |now| of the RTE_STOPPING_DECADES bins from the top down, per thread in registers over a fixed
// grid stride, per block in a fixed tree, over the blocks by one block in a fixed order: the same
// bits from run to run. Only those bins come back (13 doubles instead of the mean field).
constexpr int kDecadeThreads = 256;
constexpr int kDecadeValues = 2 * RTE_STOPPING_DECADES;
constexpr long long kDecadeMaxBlocks = 1024;
// the largest of the block's threads' values (every thread gets it)
__device__ inline float DecadeBlockMax(float v)
{
  __shared__ float m[kDecadeThreads];
  m[threadIdx.x] = v;
  __syncthreads();
  for (int s = kDecadeThreads / 2; s > 0; s >>= 1)
  {
    if (static_cast<int>(threadIdx.x) < s)
      m[threadIdx.x] = fmaxf(m[threadIdx.x], m[threadIdx.x + s]);
    __syncthreads();
  }
  return m[0];
}

__global__ void __launch_bounds__(kDecadeThreads) DecadeMaxKernel(long long begin, long long end,
                                                                  const float* now, float* blockMax)
{
  float v = 0.0f;
  for (long long p = begin + blockIdx.x * static_cast<long long>(kDecadeThreads) + threadIdx.x; p < end;
       p += static_cast<long long>(gridDim.x) * kDecadeThreads)
  {
    const float x = now[p];
    if (x > 0.0f && isfinite(x))
      v = fmaxf(v, x);
  }
  const float m = DecadeBlockMax(v);
  if (threadIdx.x == 0)
    blockMax[blockIdx.x] = m;
}

// the top bin (-1: no positive value) from the blocks' maxima
__global__ void __launch_bounds__(kDecadeThreads) DecadeTopKernel(const float* blockMax, long long blocks,
                                                                  const double* powers, int* top)
{
  float v = 0.0f;
  for (long long b = threadIdx.x; b < blocks; b += kDecadeThreads)
    v = fmaxf(v, blockMax[b]);
  const float m = DecadeBlockMax(v);
  if (threadIdx.x == 0)
    *top = m > 0.0f ? rteDecadeBin(static_cast<double>(m), powers) : -1;
}

__global__ void __launch_bounds__(kDecadeThreads) DecadeSumKernel(long long begin, long long end,
                                                                  const float* before, const float* now,
                                                                  const double* powers, const int* top,
                                                                  double* partials)
{
  __shared__ double sums[kDecadeValues][kDecadeThreads];
  double change[RTE_STOPPING_DECADES], magnitude[RTE_STOPPING_DECADES];
#pragma unroll
  for (int q = 0; q < RTE_STOPPING_DECADES; ++q)
    change[q] = magnitude[q] = 0.0;
  const int t = *top;
  for (long long p = begin + blockIdx.x * static_cast<long long>(kDecadeThreads) + threadIdx.x;
       t >= 0 && p < end; p += static_cast<long long>(gridDim.x) * kDecadeThreads)
  {
    const double v = now[p];
    if (!(v > 0.0) || !isfinite(v))
      continue;
    const int w = t - rteDecadeBin(v, powers); // 0: the top bin
#pragma unroll
    for (int q = 0; q < RTE_STOPPING_DECADES; ++q)
      if (q == w)
      {
        change[q] += fabs(v - static_cast<double>(before[p]));
        magnitude[q] += v;
      }
  }
#pragma unroll
  for (int q = 0; q < RTE_STOPPING_DECADES; ++q)
  {
    sums[q][threadIdx.x] = change[q];
    sums[RTE_STOPPING_DECADES + q][threadIdx.x] = magnitude[q];
  }
  __syncthreads();
  for (int s = kDecadeThreads / 2; s > 0; s >>= 1)
  {
    if (static_cast<int>(threadIdx.x) < s)
      for (int q = 0; q < kDecadeValues; ++q)
        sums[q][threadIdx.x] += sums[q][threadIdx.x + s];
    __syncthreads();
  }
  if (static_cast<int>(threadIdx.x) < kDecadeValues)
    partials[blockIdx.x * static_cast<long long>(kDecadeValues) + threadIdx.x] = sums[threadIdx.x][0];
}

// the blocks' partial sums added in block order (one thread per value), and the top bin
__global__ void DecadeFinalKernel(const double* partials, long long blocks, const int* top, double* out)
{
  const int q = threadIdx.x;
  if (q < kDecadeValues)
  {
    double s = 0.0;
    for (long long b = 0; b < blocks; ++b)
      s += partials[b * kDecadeValues + q];
    out[q] = s;
  }
  if (q == 0)
    out[kDecadeValues] = static_cast<double>(*top);
}

// ---------------------------------------------------------------- the diffusion solve
// (Backend::SolveDiffusionSystem, rte/Diffusion.h): one thread per cell around the bodies of
// rte/DiffusionKernels.h; the dot products per thread over a fixed grid stride, per block in a
// fixed tree and over the blocks in a fixed order (the same bits from run to run).
constexpr int kDiffThreads = 256;
constexpr long long kDiffMaxBlocks = 1024;
__device__ inline void DiffCell(RteDiffDims d, long long p, int& i, int& j, int& k)
{
  i = static_cast<int>(p % d.nx);
  j = static_cast<int>((p / d.nx) % d.ny);
  k = static_cast<int>(p / (static_cast<long long>(d.nx) * d.ny));
}
__global__ void DiffJacobiZeroKernel(long long n, double omega, const double* b, const double* diag, double* x)
{
  const long long p = ThreadIndex();
  if (p < n)
    x[p] = rteDiffJacobiFromZero(omega, b[p], diag[p]);
}
__global__ void DiffJacobiKernel(RteDiffDims d, long long n, double omega, const double* diag, const float* G0,
                                 const float* G1, const float* G2, const double* x, const double* b, double* out)
{
  const long long p = ThreadIndex();
  if (p >= n)
    return;
  int i, j, k;
  DiffCell(d, p, i, j, k);
  out[p] = rteDiffJacobiAt(d, i, j, k, p, omega, diag, G0, G1, G2, x, b);
}
__global__ void DiffApplyKernel(RteDiffDims d, long long n, const double* diag, const float* G0, const float* G1,
                                const float* G2, const double* x, double* y)
{
  const long long p = ThreadIndex();
  if (p >= n)
    return;
  int i, j, k;
  DiffCell(d, p, i, j, k);
  y[p] = rteDiffRow(d, i, j, k, p, diag, G0, G1, G2, x);
}
__global__ void DiffRestrictKernel(RteDiffDims c, long long nc, RteDiffDims f, const double* diag, const float* G0,
                                   const float* G1, const float* G2, const double* x, const double* b, double* bc)
{
  const long long C = ThreadIndex();
  if (C >= nc)
    return;
  int ci, cj, ck;
  DiffCell(c, C, ci, cj, ck);
  bc[C] = rteDiffRestrictAt(f, ci, cj, ck, diag, G0, G1, G2, x, b);
}
__global__ void DiffProlongKernel(RteDiffDims f, long long n, RteDiffDims c, const double* xc, double* xf)
{
  const long long p = ThreadIndex();
  if (p >= n)
    return;
  int i, j, k;
  DiffCell(f, p, i, j, k);
  xf[p] += xc[rteDiffParent(c, i, j, k)];
}
__global__ void DiffCoarsestKernel(long long m, const double* inverse, const double* b, double* x)
{
  const long long r = ThreadIndex();
  if (r >= m)
    return;
  double v = 0.0;
  for (long long c = 0; c < m; ++c)
    v += inverse[r * m + c] * b[c];
  x[r] = v;
}
// the block's sum of per-thread values into partials[blockIdx.x]
__device__ inline void DiffBlockSum(double v, double* partials)
{
  __shared__ double s[kDiffThreads];
  s[threadIdx.x] = v;
  __syncthreads();
  for (int h = kDiffThreads / 2; h > 0; h >>= 1)
  {
    if (static_cast<int>(threadIdx.x) < h)
      s[threadIdx.x] += s[threadIdx.x + h];
    __syncthreads();
  }
  if (threadIdx.x == 0)
    partials[blockIdx.x] = s[0];
}
__global__ void __launch_bounds__(kDiffThreads) DiffDotKernel(long long n, const double* a, const double* b,
                                                              double* partials)
{
  double v = 0.0;
  for (long long p = ThreadIndex(); p < n; p += static_cast<long long>(gridDim.x) * kDiffThreads)
    v += a[p] * b[p];
  DiffBlockSum(v, partials);
}
// x += alpha d, r -= alpha Ad, and the blocks' sums of r^2
__global__ void __launch_bounds__(kDiffThreads) DiffUpdateKernel(long long n, double alpha, const double* d,
                                                                 const double* Ad, double* x, double* r,
                                                                 double* partials)
{
  double v = 0.0;
  for (long long p = ThreadIndex(); p < n; p += static_cast<long long>(gridDim.x) * kDiffThreads)
  {
    x[p] += alpha * d[p];
    r[p] -= alpha * Ad[p];
    v += r[p] * r[p];
  }
  DiffBlockSum(v, partials);
}
__global__ void DiffXpayKernel(long long n, const double* z, double beta, double* d)
{
  const long long p = ThreadIndex();
  if (p < n)
    d[p] = z[p] + beta * d[p];
}
// one block: thread t adds blocks t, t + kDiffThreads, ... in that order, then the block's tree
__global__ void __launch_bounds__(kDiffThreads) DiffReduceKernel(const double* partials, long long blocks, double* out)
{
  double v = 0.0;
  for (long long b = threadIdx.x; b < blocks; b += kDiffThreads)
    v += partials[b];
  DiffBlockSum(v, out); // (blockIdx.x is 0: into out[0])
}

// ---------------------------------------------------------------- the collided source's faces
// (Backend::CollidedFaceFluxes, rte/Collided.h): one thread per face of the planes normal to
// axis a, [plane][v][u] as the host lays them out, around rteCollidedFaceFlux.
constexpr int kFaceThreads = 128;
__global__ void __launch_bounds__(kFaceThreads) CollidedFaceFluxKernel(RteCollidedGeometry g, const double* ratio,
                                                                       int a, long long count, double* flux)
{
  const long long t = ThreadIndex();
  if (t >= count)
    return;
  const int b = (a + 1) % 3, c = (a + 2) % 3;
  const long long faces = static_cast<long long>(g.Dims[b]) * g.Dims[c];
  const int f = static_cast<int>(t / faces);
  const long long rest = t % faces;
  const int v = static_cast<int>(rest / g.Dims[b]), u = static_cast<int>(rest % g.Dims[b]);
  const double x = (f - 0.5 + (a == 2 ? g.KOffset : 0)) * g.S[a];
  flux[t] = rteCollidedFaceFlux(&g, ratio, a, b, c, x, u, v);
}

__global__ void MediaViewKernel(long long count, RteParams prm, RteCamera cam, const float* radiance,
                                const float* anisotropy, const float* phaseTable, float* view)
{
  const long long gid = static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (gid >= count)
  {
    return;
  }
  view[gid] = rteMediaViewAt(gid, prm, cam, radiance, anisotropy, phaseTable);
}

__global__ void RenderKernel(RteCamera cam, RteRenderParams rp, const float* extinction,
                             const float* albedo, const float* anisotropy,
                             const float* opticalDepth, const float* view,
                             const RteLight* lights, float* radiance, float* opacity)
{
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  if (px >= cam.width || py >= cam.height)
  {
    return;
  }
  rteRenderPixel(px, py, cam, rp, extinction, albedo, anisotropy, opticalDepth, view, lights,
                 radiance, opacity);
}

// ---------------------------------------------------------------- the synthetic correction
// One thread per element around rte/SyntheticKernels.h (the V-cycle and CG that launch these:
// SyntheticAcceleration::CorrectOn).
__global__ void SynSnapshotKernel(long long n, long long stride, const float* radiance, float* before)
{
  const long long p = ThreadIndex();
  if (p < n)
    before[p] = rteSynMean(p, stride, radiance);
}
__global__ void SynMeanChangeKernel(long long n, long long stride, const float* radiance, const int* aggregate,
                                    float* before, float* change)
{
  const long long p = ThreadIndex();
  if (p < n)
    rteSynMeanChangeAt(p, stride, radiance, aggregate, before, change);
}
__global__ void SynStencilKernel(RteSynStencil st, const float* __restrict__ G,
                                 const float* __restrict__ diag, const float* __restrict__ in,
                                 float* __restrict__ out)
{
  const long long p = ThreadIndex();
  if (p < st.n)
    out[p] = rteSynStencilAt(p, st, G, diag, in);
}
__global__ void SynRowKernel(long long n, const int* rowStart, const int* col, const float* cond,
                             const float* diag, const float* in, float* out)
{
  const long long i = ThreadIndex();
  if (i < n)
    out[i] = rteSynRowAt(i, rowStart, col, cond, diag, in);
}
__global__ void SynJacobiKernel(long long n, float omega, float* x, const float* b, const float* r,
                                const float* diag)
{
  const long long i = ThreadIndex();
  if (i < n)
    rteSynJacobiAt(i, omega, x, b, r, diag);
}
__global__ void SynRestrictKernel(long long n, const int* memberStart, const int* members, const float* b,
                                  const float* r, float* coarse)
{
  const long long a = ThreadIndex();
  if (a < n)
    coarse[a] = rteSynRestrictAt(a, memberStart, members, b, r);
}
__global__ void SynProlongKernel(long long n, const int* aggregate, float* x, const float* coarse)
{
  const long long i = ThreadIndex();
  if (i < n)
    rteSynProlongAt(i, aggregate, x, coarse);
}
__global__ void SynDenseKernel(long long n, const float* inverse, const float* b, float* x)
{
  const long long i = ThreadIndex();
  if (i < n)
    x[i] = rteSynDenseAt(i, n, inverse, b);
}
__global__ void SynAxpyKernel(long long n, float* y, float a, const float* x)
{
  const long long i = ThreadIndex();
  if (i < n)
    y[i] += a * x[i];
}
__global__ void SynXpayKernel(long long n, float* y, const float* x, float b)
{
  const long long i = ThreadIndex();
  if (i < n)
    y[i] = x[i] + b * y[i];
}
// partial dot products: a fixed grid strides over the vectors, each block writes its sum
__global__ void __launch_bounds__(kBlock) SynDotKernel(long long n, const float* a, const float* b, float* partials)
{
  float s = 0.0f;
  for (long long i = ThreadIndex(); i < n; i += static_cast<long long>(gridDim.x) * blockDim.x)
    s += a[i] * b[i];
  for (int o = 16; o > 0; o >>= 1)
    s += __shfl_down_sync(0xffffffffu, s, o);
  __shared__ float warpSum[kBlock / 32];
  if ((threadIdx.x & 31) == 0)
    warpSum[threadIdx.x >> 5] = s;
  __syncthreads();
  if (threadIdx.x == 0)
  {
    float t = 0.0f;
    for (int w = 0; w < kBlock / 32; ++w)
      t += warpSum[w];
    partials[blockIdx.x] = t;
  }
}
__global__ void SynFinishKernel(long long n, long long stride, const int* aggregate, const float* x,
                                const float* change, float* before, float* radiance, int nonNegative)
{
  const long long p = ThreadIndex();
  if (p < n)
    rteSynFinishAt(p, stride, aggregate, x, change, before, radiance, nonNegative);
}

// ---------------------------------------------------------------- memory
struct DeviceBuffer
{
  void* ptr = nullptr;
  std::size_t bytes = 0;
  DeviceBuffer() = default;
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  ~DeviceBuffer() { Release(); }
  void Release()
  {
    if (ptr)
    {
      cudaFree(ptr);
      ptr = nullptr;
    }
  }
  float* f() const { return static_cast<float*>(ptr); }
  double* d() const { return static_cast<double*>(ptr); }
  int* i() const { return static_cast<int*>(ptr); }
};

Status Alloc(DeviceBuffer& b, std::size_t bytes, const void* host, const char* what)
{
  b.Release();
  if (bytes == 0)
  {
    bytes = 4; // an empty slab: a valid pointer, nothing to copy
    host = nullptr;
  }
  cudaError_t e = cudaMalloc(&b.ptr, bytes);
  if (e != cudaSuccess)
  {
    b.ptr = nullptr;
    (void)cudaGetLastError();
    return Status::Error(ErrorCode::OutOfMemory,
      std::string("could not allocate ") + what + " (" + FormatBytes(bytes) + ") on the GPU: " +
        CudaError(e));
  }
  b.bytes = bytes;
  if (host && bytes > 0)
  {
    RTE_CUDA_CHECK(cudaMemcpy(b.ptr, host, bytes, cudaMemcpyHostToDevice), what);
  }
  return Status::Success();
}

Status Download(const DeviceBuffer& b, std::size_t bytes, void* host, const char* what)
{
  if (bytes == 0) // a slab that owns nothing
    return Status::Success();
  RTE_CUDA_CHECK(cudaMemcpy(host, b.ptr, bytes, cudaMemcpyDeviceToHost), what);
  return Status::Success();
}

Status LaunchCheck(const char* what)
{
  RTE_CUDA_CHECK(cudaGetLastError(), what);
  return Status::Success();
}

// The synthetic correction solved on the GPU (rte/Acceleration.h, SyntheticDevice), next to the
// session's radiance; only the dot products' block sums come back to the host.
class CudaSynthetic : public SyntheticDevice, private SyntheticBuffers<DeviceBuffer>
{
public:
  CudaSynthetic(DeviceBuffer& radiance, std::size_t points)
    : Radiance(radiance)
    , Points(points)
  {
  }

  Status Upload(const SyntheticOperator& op) override
  {
    this->Op = &op;
    return this->Allocate(op, this->Points, kDotBlocks,
      [](DeviceBuffer& b, std::size_t bytes, const void* host, const char* what)
      { return Alloc(b, bytes, host, what); });
  }

  Status Snapshot() override
  {
    const long long n = static_cast<long long>(this->N(0));
    SynSnapshotKernel<<<Blocks(n), kBlock>>>(n, n, this->Radiance.f(), this->Before.f());
    return LaunchCheck("the acceleration's mean radiance");
  }

  Status MeanChange() override
  {
    const long long n = static_cast<long long>(this->N(0));
    SynMeanChangeKernel<<<Blocks(n), kBlock>>>(n, n, this->Radiance.f(), this->Active.i(),
      this->Before.f(), this->Vec(0, SynVec::Change));
    return LaunchCheck("the acceleration's mean change");
  }

  Status Apply(int level, SynVec in, SynVec out) override
  {
    const long long n = static_cast<long long>(this->N(level));
    if (level == 0)
    {
      SynStencilKernel<<<Blocks(n), kBlock>>>(this->Op->stencil, this->G.f(), this->Diag.f(),
        this->Vec(0, in), this->Vec(0, out));
      return LaunchCheck("the acceleration's operator");
    }
    const Level& L = *this->Levels[level];
    SynRowKernel<<<Blocks(n), kBlock>>>(n, L.RowStart.i(), L.Col.i(), L.Cond.f(), L.Diag.f(),
      this->Vec(level, in), this->Vec(level, out));
    return LaunchCheck("the acceleration's coarse operator");
  }

  Status Jacobi(int level, float omega) override
  {
    const long long n = static_cast<long long>(this->N(level));
    const float* diag = level == 0 ? this->Diag.f() : this->Levels[level]->Diag.f();
    SynJacobiKernel<<<Blocks(n), kBlock>>>(n, omega, this->Vec(level, SynVec::X),
      this->Vec(level, SynVec::B), this->Vec(level, SynVec::R), diag);
    return LaunchCheck("the acceleration's smoother");
  }

  Status Restrict(int level) override
  {
    const Level& C = *this->Levels[level + 1];
    const long long n = static_cast<long long>(C.n);
    SynRestrictKernel<<<Blocks(n), kBlock>>>(n, C.MemberStart.i(), C.Members.i(),
      this->Vec(level, SynVec::B), this->Vec(level, SynVec::R), this->Vec(level + 1, SynVec::B));
    return LaunchCheck("the acceleration's restriction");
  }

  Status Prolong(int level) override
  {
    const Level& C = *this->Levels[level + 1];
    const long long n = static_cast<long long>(this->N(level));
    SynProlongKernel<<<Blocks(n), kBlock>>>(n, C.ParentAggregate.i(), this->Vec(level, SynVec::X),
      this->Vec(level + 1, SynVec::X));
    return LaunchCheck("the acceleration's prolongation");
  }

  Status SolveCoarsest(int level) override
  {
    const long long n = static_cast<long long>(this->N(level));
    SynDenseKernel<<<Blocks(n), kBlock>>>(n, this->Inverse.f(), this->Vec(level, SynVec::B),
      this->Vec(level, SynVec::X));
    return LaunchCheck("the acceleration's coarsest solve");
  }

  Status Zero(int level, SynVec v) override
  {
    RTE_CUDA_CHECK(cudaMemsetAsync(this->Vec(level, v), 0, this->N(level) * 4), "the acceleration");
    return Status::Success();
  }

  Status Copy(int level, SynVec to, SynVec from) override
  {
    RTE_CUDA_CHECK(cudaMemcpyAsync(this->Vec(level, to), this->Vec(level, from), this->N(level) * 4,
      cudaMemcpyDeviceToDevice), "the acceleration");
    return Status::Success();
  }

  Status Axpy(int level, SynVec y, float a, SynVec x) override
  {
    const long long n = static_cast<long long>(this->N(level));
    SynAxpyKernel<<<Blocks(n), kBlock>>>(n, this->Vec(level, y), a, this->Vec(level, x));
    return LaunchCheck("the acceleration's axpy");
  }

  Status Xpay(int level, SynVec y, SynVec x, float b) override
  {
    const long long n = static_cast<long long>(this->N(level));
    SynXpayKernel<<<Blocks(n), kBlock>>>(n, this->Vec(level, y), this->Vec(level, x), b);
    return LaunchCheck("the acceleration's xpay");
  }

  Status Dot(int level, SynVec a, SynVec b, double& out) override
  {
    const long long n = static_cast<long long>(this->N(level));
    SynDotKernel<<<kDotBlocks, kBlock>>>(n, this->Vec(level, a), this->Vec(level, b), this->Partials.f());
    Status st = LaunchCheck("the acceleration's dot product");
    if (!st)
      return st;
    float partials[kDotBlocks];
    RTE_CUDA_CHECK(cudaMemcpy(partials, this->Partials.ptr, sizeof(partials), cudaMemcpyDeviceToHost),
      "the acceleration's dot product");
    out = 0.0;
    for (float v : partials)
      out += v;
    return Status::Success();
  }

  Status Finish(bool nonNegative) override
  {
    const long long n = static_cast<long long>(this->N(0));
    SynFinishKernel<<<Blocks(n), kBlock>>>(n, n, this->Active.i(), this->Vec(0, SynVec::Solution),
      this->Vec(0, SynVec::Change), this->Before.f(), this->Radiance.f(), nonNegative ? 1 : 0);
    return LaunchCheck("the acceleration's correction");
  }

private:
  static constexpr int kDotBlocks = 264;  // 2 blocks per SM of an H100
  static unsigned Blocks(long long n) { return static_cast<unsigned>((std::max(n, 1LL) + kBlock - 1) / kBlock); }
  float* Vec(int level, SynVec v)
  {
    const int i = static_cast<int>(v);
    return level == 0 ? this->Grid[i].f() : this->Levels[level]->V[i].f();
  }

  DeviceBuffer& Radiance;
  std::size_t Points;
  const SyntheticOperator* Op = nullptr;
};

// ---------------------------------------------------------------- the iteration
class CudaIteration : public IterationSession
{
public:
  CudaIteration(const Problem& problem, int inScatterRule)
    : Params(MakeParams(problem, inScatterRule, true, 0.0f))
    , Points(problem.StoredPoints())
    , Layer(problem.LayerPoints())
  {
  }
  ~CudaIteration() override
  {
    if (this->HostResidual)
      cudaFreeHost(this->HostResidual);
    if (this->HostDecade)
      cudaFreeHost(this->HostDecade);
  }

  Status Setup(const Problem& problem, const RadianceField& source, const RadianceField& initial)
  {
    const std::size_t field = this->Points * RTE_NUM_DIRS * sizeof(float);
    Status st = Alloc(this->Cur, field, initial.data.data(), "the media radiance");
    // the second buffer (its ghost layers are read after the first swap) copied on the device,
    // not uploaded a second time
    if (st)
      st = Alloc(this->Next, field, nullptr, "the media radiance");
    if (st && field > 0)
      RTE_CUDA_CHECK(cudaMemcpy(this->Next.ptr, this->Cur.ptr, field, cudaMemcpyDeviceToDevice),
                     "the media radiance");
    if (st)
      st = Alloc(this->Source, field, source.data.data(), "the source");
    if (st)
      st = Alloc(this->Extinction, this->Points * 4, problem.extinction.data(), "the extinction");
    if (st)
      st = Alloc(this->Albedo, this->Points * 4, problem.albedo.data(), "the albedo");
    if (st)
      st = Alloc(this->Anisotropy, problem.anisotropy.size() * 4, problem.anisotropy.data(), "the anisotropy");
    if (st)
      st = Alloc(this->Phase, problem.phaseTable.size() * 4, problem.phaseTable.data(), "the phase table");
    if (st)
      st = Alloc(this->Residual, 2 * sizeof(double), nullptr, "the residual");
    if (st)
      st = Alloc(this->Partials, std::max<std::size_t>(1, this->SweepBlocks()) * 2 * sizeof(double),
                 nullptr, "the residual's block sums");
    if (st && cudaMallocHost(reinterpret_cast<void**>(&this->HostResidual), 2 * sizeof(double)) != cudaSuccess)
    {
      (void)cudaGetLastError(); // pageable memory then (PageableResidual)
      this->HostResidual = nullptr;
    }
    return st;
  }

  // the sweep's thread blocks: rows of whole warps along x, several rows per block when the
  // rows are short, one layer per grid z
  void SweepShape(int& bx, int& by) const
  {
    bx = std::min(kBlock, (this->Params.lat.nx + 31) / 32 * 32);
    by = kBlock / bx;
  }
  std::size_t SweepBlocks() const
  {
    const RteLattice& lat = this->Params.lat;
    int bx = 0, by = 0;
    this->SweepShape(bx, by);
    return static_cast<std::size_t>((lat.nx + bx - 1) / bx) * ((lat.ny + by - 1) / by) *
      static_cast<std::size_t>(std::max(0, lat.kEnd - lat.kBegin));
  }

  Status Iterate(int count, ResidualNorms* residual) override
  {
    const RteLattice& lat = this->Params.lat;
    const int owned = lat.kEnd - lat.kBegin;
    int bx = 0, by = 0;
    this->SweepShape(bx, by);
    const dim3 block(bx, by);
    // grid z is one layer per block, at most 65535 per launch: more layers take several launches
    constexpr int kMaxGridZ = 65535;
    for (int c = 0; c < count; ++c)
    {
      const bool want = residual && c == count - 1;
      for (int z0 = 0; owned > 0 && lat.nx > 0 && lat.ny > 0 && z0 < owned; z0 += kMaxGridZ)
      {
        const dim3 grid((lat.nx + bx - 1) / bx, (lat.ny + by - 1) / by,
          static_cast<unsigned>(std::min(kMaxGridZ, owned - z0)));
        IterateKernel<<<grid, block>>>(this->Params, this->Cur.f(), this->Next.f(),
          this->Source.f(), this->Extinction.f(), this->Albedo.f(), this->Anisotropy.f(),
          this->Phase.f(), want ? static_cast<double*>(this->Partials.ptr) : nullptr, z0);
        Status st = LaunchCheck("the iteration kernel");
        if (!st)
          return st;
      }
      std::swap(this->Cur.ptr, this->Next.ptr);
      if (want)
      {
        const long long blocks =
          owned > 0 && lat.nx > 0 && lat.ny > 0 ? static_cast<long long>(this->SweepBlocks()) : 0;
        ReduceResidualKernel<<<1, kReduceThreads>>>(
          static_cast<const double*>(this->Partials.ptr), blocks, static_cast<double*>(this->Residual.ptr));
        Status rst = LaunchCheck("the residual reduction");
        if (!rst)
          return rst;
        // into pinned memory: a 16-byte read without the pageable staging copy
        double* r = this->HostResidual ? this->HostResidual : this->PageableResidual;
        RTE_CUDA_CHECK(cudaMemcpyAsync(r, this->Residual.ptr, 2 * sizeof(double), cudaMemcpyDeviceToHost),
                       "the iteration kernel");
        RTE_CUDA_CHECK(cudaStreamSynchronize(0), "the iteration kernel");
        residual->change = r[0];
        residual->magnitude = r[1];
      }
    }
    // Without a residual nothing waits here: the launches queue on the stream, and the next
    // read (a residual, a halo layer, the download) waits for them. The loop of
    // rte::RunFCCIteration then keeps the GPU busy between residuals.
    return Status::Success();
  }

  Status Download(RadianceField& radiance) override
  {
    radiance.Resize(this->Points);
    return rte::Download(this->Cur, radiance.data.size() * 4, radiance.data.data(), "the media radiance");
  }

  // On the device (rteSynMean, the default's sum): one value per point comes back instead of
  // the 12-direction field (the per-decade stopping test reads it at every check)
  Status MeanRadiance(std::vector<float>& mean) override
  {
    const long long n = static_cast<long long>(this->Points);
    mean.resize(this->Points);
    if (n == 0)
      return Status::Success();
    if (!this->Mean.ptr)
    {
      const Status st = Alloc(this->Mean, this->Points * 4, nullptr, "the mean radiance");
      if (!st)
        return st;
    }
    SynSnapshotKernel<<<static_cast<unsigned>((n + kBlock - 1) / kBlock), kBlock>>>(n, n, this->Cur.f(),
                                                                                  this->Mean.f());
    const Status st = LaunchCheck("the mean-radiance kernel");
    if (!st)
      return st;
    return rte::Download(this->Mean, this->Points * 4, mean.data(), "the mean radiance");
  }

  // The per-decade sums on the device (the kernels above): the mean radiance kept on the
  // device as the next check's snapshot, 13 doubles read back per check
  Status AccumulateDecadeSums(std::size_t begin, std::size_t end, bool measure, DecadeSums& sums) override
  {
    if (begin > end || end > this->Points)
      return Status::Error(ErrorCode::InvalidState, "the per-decade sums of points [" + std::to_string(begin) +
        ", " + std::to_string(end) + ") of " + std::to_string(this->Points));
    if (this->HostDecadeSums) // the device's buffers could not be had at the first call
      return this->IterationSession::AccumulateDecadeSums(begin, end, measure, sums);
    if (measure && !this->HaveDecadeSnapshot)
      return Status::Error(ErrorCode::InvalidState, "the per-decade sums were asked for before a snapshot");
    const long long n = static_cast<long long>(this->Points);
    const long long blocks = std::max<long long>(1, std::min<long long>(kDecadeMaxBlocks,
      (static_cast<long long>(end - begin) + kDecadeThreads - 1) / kDecadeThreads));
    Status st = Status::Success();
    if (!this->DecadeNow.ptr)
    {
      st = Alloc(this->DecadeNow, this->Points * 4, nullptr, "the per-decade test's mean radiance");
      if (st)
        st = Alloc(this->DecadeBefore, this->Points * 4, nullptr, "the per-decade test's mean radiance");
      if (st)
        st = Alloc(this->DecadePowers, (DecadeSums::kBins + 1) * sizeof(double), rte::DecadePowers(),
                   "the per-decade test's table");
      if (st)
        st = Alloc(this->DecadeScratch, kDecadeMaxBlocks * (kDecadeValues + 1) * sizeof(double) + 16 + 
                   (kDecadeValues + 1) * sizeof(double), nullptr, "the per-decade sums");
      if (st && cudaMallocHost(reinterpret_cast<void**>(&this->HostDecade), (kDecadeValues + 1) * sizeof(double)) != cudaSuccess)
      {
        (void)cudaGetLastError(); // pageable then
        this->HostDecade = nullptr;
      }
      if (!st && st.code == ErrorCode::OutOfMemory && !measure)
      {
        // the first call (the snapshot): the host's sums from here on (MeanRadiance read back)
        this->DecadeNow.Release();
        this->DecadeBefore.Release();
        this->DecadeScratch.Release();
        this->HostDecadeSums = true;
        return this->IterationSession::AccumulateDecadeSums(begin, end, measure, sums);
      }
      if (!st)
      {
        this->DecadeNow.Release(); // tried again at the next check
        return st;
      }
    }
    if (n > 0)
    {
      SynSnapshotKernel<<<static_cast<unsigned>((n + kBlock - 1) / kBlock), kBlock>>>(n, n, this->Cur.f(),
                                                                                    this->DecadeNow.f());
      st = LaunchCheck("the per-decade test's mean radiance");
      if (!st)
        return st;
    }
    if (measure)
    {
      // scratch: the blocks' partial sums, their maxima, the top bin, the result
      double* partials = static_cast<double*>(this->DecadeScratch.ptr);
      float* blockMax = reinterpret_cast<float*>(partials + kDecadeMaxBlocks * kDecadeValues);
      int* top = reinterpret_cast<int*>(partials + kDecadeMaxBlocks * (kDecadeValues + 1));
      double* result = partials + kDecadeMaxBlocks * (kDecadeValues + 1) + 2;
      const double* powers = static_cast<const double*>(this->DecadePowers.ptr);
      DecadeMaxKernel<<<static_cast<unsigned>(blocks), kDecadeThreads>>>(
        static_cast<long long>(begin), static_cast<long long>(end), this->DecadeNow.f(), blockMax);
      DecadeTopKernel<<<1, kDecadeThreads>>>(blockMax, blocks, powers, top);
      DecadeSumKernel<<<static_cast<unsigned>(blocks), kDecadeThreads>>>(static_cast<long long>(begin),
        static_cast<long long>(end), this->DecadeBefore.f(), this->DecadeNow.f(), powers, top, partials);
      DecadeFinalKernel<<<1, 32>>>(partials, blocks, top, result);
      st = LaunchCheck("the per-decade sums");
      if (!st)
        return st;
      double pageable[kDecadeValues + 1];
      double* host = this->HostDecade ? this->HostDecade : pageable;
      RTE_CUDA_CHECK(cudaMemcpyAsync(host, result, (kDecadeValues + 1) * sizeof(double), cudaMemcpyDeviceToHost),
                     "the per-decade sums");
      RTE_CUDA_CHECK(cudaStreamSynchronize(0), "the per-decade sums");
      const int t = static_cast<int>(host[kDecadeValues]);
      for (int q = 0; t >= 0 && q < RTE_STOPPING_DECADES && t - q >= 0; ++q)
      {
        sums.change[t - q] += host[q];
        sums.magnitude[t - q] += host[RTE_STOPPING_DECADES + q];
      }
    }
    std::swap(this->DecadeNow.ptr, this->DecadeBefore.ptr); // now is the next check's snapshot
    this->HaveDecadeSnapshot = true;
    return Status::Success();
  }

  Status ReadLayer(int storageLayer, std::vector<float>& values) override
  {
    values.resize(RTE_NUM_DIRS * this->Layer);
    RTE_CUDA_CHECK(cudaMemcpy2D(values.data(), this->Layer * 4,
      this->Cur.f() + storageLayer * this->Layer, this->Points * 4, this->Layer * 4, RTE_NUM_DIRS,
      cudaMemcpyDeviceToHost), "reading a halo layer");
    return Status::Success();
  }

  Status WriteLayer(int storageLayer, const std::vector<float>& values) override
  {
    if (values.size() != RTE_NUM_DIRS * this->Layer)
      return Status::Error(ErrorCode::InvalidState, "halo layer has the wrong size");
    for (DeviceBuffer* b : { &this->Cur, &this->Next })
    {
      RTE_CUDA_CHECK(cudaMemcpy2D(b->f() + storageLayer * this->Layer, this->Points * 4,
        values.data(), this->Layer * 4, this->Layer * 4, RTE_NUM_DIRS, cudaMemcpyHostToDevice),
        "writing a halo layer");
    }
    return Status::Success();
  }

  SyntheticDevice* SyntheticSolver() override
  {
    if (!this->Synthetic)
      this->Synthetic.reset(new CudaSynthetic(this->Cur, this->Points));
    return this->Synthetic.get();
  }

private:
  RteParams Params;
  std::size_t Points, Layer;
  DeviceBuffer Cur, Next, Source, Extinction, Albedo, Anisotropy, Phase, Residual;
  DeviceBuffer Partials; // the sweep's block sums of the residual (2 doubles per block)
  DeviceBuffer Mean;     // MeanRadiance's values (allocated on its first call)
  // AccumulateDecadeSums: the mean now and at the previous check, the bin table, the sums'
  // scratch (allocated on its first call), and the result's pinned copy
  DeviceBuffer DecadeNow, DecadeBefore, DecadePowers, DecadeScratch;
  double* HostDecade = nullptr;
  bool HaveDecadeSnapshot = false;
  bool HostDecadeSums = false; // out of device memory at the first call: the default's sums
  std::unique_ptr<CudaSynthetic> Synthetic;
  double* HostResidual = nullptr; // pinned
  double PageableResidual[2] = { 0.0, 0.0 };
};

// Device-to-device copy bandwidth (bytes read + written per second) of the current device:
// best of several copies of a 2 GiB buffer, timed with events.
double CudaCopyBandwidth();


// The diffusion solve's conjugate gradients and V-cycle on the GPU (Backend::SolveDiffusionSystem):
// the algorithm of the host's SolveConjugateGradient and Multigrid (Diffusion.cpp: the same
// smoothing, restriction and prolongation) over the levels the host assembled, down to a
// smaller coarsest level (kDeviceDiffusionCoarsest cells and its dense inverse, where the host
// stops at 512 with a Cholesky factor), so the two may take an iteration more or less and agree
// to the tolerance, not to the bit; 3 doubles come back per iteration (the dot products).
class CudaDiffusion
{
public:
  Status Solve(const DiffusionSystem& sys, std::vector<double>& xOut, int& iterations, double& rel)
  {
    iterations = 0;
    rel = 0.0;
    const std::size_t levels = sys.Levels();
    this->L.reset(new Level[levels]);
    this->Count = levels;
    Status st = Status::Success();
    for (std::size_t l = 0; l < levels && st; ++l)
    {
      const DiffusionLevel& h = sys.Level(l);
      Level& d = this->L[l];
      d.dims = h.Dims();
      d.n = static_cast<long long>(h.Cells());
      const std::size_t n = h.Cells();
      st = Alloc(d.diag, n * 8, h.diag.data(), "the diffusion operator");
      for (int a = 0; a < 3 && st; ++a)
        st = Alloc(d.G[a], n * 4, h.G[a].data(), "the diffusion operator");
      if (st) st = Alloc(d.X, n * 8, nullptr, "the diffusion multigrid");
      if (st) st = Alloc(d.S, n * 8, nullptr, "the diffusion multigrid");
      if (st && l > 0) st = Alloc(d.B, n * 8, nullptr, "the diffusion multigrid");
      d.x = static_cast<double*>(d.X.ptr);
      d.s = static_cast<double*>(d.S.ptr);
    }
    const std::size_t n = sys.grid->Cells();
    const long long nn = static_cast<long long>(n);
    if (st) st = Alloc(this->Inverse, sys.coarsestInverse.size() * 8, sys.coarsestInverse.data(), "the diffusion multigrid");
    if (st) st = Alloc(this->R, n * 8, sys.rhs->data(), "the diffusion solve");
    if (st) st = Alloc(this->D, n * 8, nullptr, "the diffusion solve");
    if (st) st = Alloc(this->AD, n * 8, nullptr, "the diffusion solve");
    if (st) st = Alloc(this->XS, n * 8, nullptr, "the diffusion solve");
    if (st) st = Alloc(this->Partials, kDiffMaxBlocks * 8 + 8, nullptr, "the diffusion solve");
    if (!st)
      return st;
    double* r = static_cast<double*>(this->R.ptr);
    double* dvec = static_cast<double*>(this->D.ptr);
    double* ad = static_cast<double*>(this->AD.ptr);
    double* x = static_cast<double*>(this->XS.ptr);
    RTE_CUDA_CHECK(cudaMemset(x, 0, n * 8), "the diffusion solve");
    double bb = 0.0;
    if (!(st = this->Dot(nn, r, r, bb)))
      return st;
    const double bNorm = std::sqrt(bb);
    if (!(bNorm > 0.0))
      return this->Download(x, n, xOut);
    if (!(st = this->Cycle(sys, 0, r)))
      return st;
    const double* z = this->L[0].x;
    RTE_CUDA_CHECK(cudaMemcpy(dvec, z, n * 8, cudaMemcpyDeviceToDevice), "the diffusion solve");
    double rz = 0.0;
    if (!(st = this->Dot(nn, r, z, rz)))
      return st;
    rel = 1.0;
    int it = 0;
    const Level& g = this->L[0];
    for (; it < sys.maxIterations; ++it)
    {
      DiffApplyKernel<<<Grid(nn), kDiffThreads>>>(g.dims, nn, g.diag.d(), g.G[0].f(), g.G[1].f(), g.G[2].f(), dvec, ad);
      double dad = 0.0;
      if (!(st = LaunchCheck("the diffusion operator")) || !(st = this->Dot(nn, dvec, ad, dad)))
        return st;
      const double alpha = rz / dad;
      DiffUpdateKernel<<<DotBlocks(nn), kDiffThreads>>>(nn, alpha, dvec, ad, x, r, this->Part());
      double rr = 0.0;
      if (!(st = LaunchCheck("the diffusion update")) || !(st = this->Reduce(DotBlocks(nn), rr)))
        return st;
      rel = std::sqrt(rr) / bNorm;
      if (rel <= sys.tolerance)
      {
        ++it;
        break;
      }
      if (!(st = this->Cycle(sys, 0, r)))
        return st;
      z = this->L[0].x;
      double rzNew = 0.0;
      if (!(st = this->Dot(nn, r, z, rzNew)))
        return st;
      const double beta = rzNew / rz;
      rz = rzNew;
      DiffXpayKernel<<<Grid(nn), kDiffThreads>>>(nn, z, beta, dvec);
      if (!(st = LaunchCheck("the diffusion update")))
        return st;
    }
    iterations = it;
    if (!(st = this->Download(x, n, xOut)))
      return st;
    if (rel > sys.tolerance)
    {
      std::ostringstream m;
      m << "the diffusion solve did not converge: relative residual " << rel << " after " << it
        << " conjugate-gradient iterations (tolerance " << sys.tolerance << ", on the GPU)";
      return Status::Error(ErrorCode::NotConverged, m.str());
    }
    return Status::Success();
  }

private:
  struct Level
  {
    RteDiffDims dims{ 0, 0, 0 };
    long long n = 0;
    DeviceBuffer diag, G[3], X, S, B;
    double* x = nullptr; // the iterate (X or S: Jacobi swaps them)
    double* s = nullptr;
  };
  static unsigned Grid(long long n) { return static_cast<unsigned>(std::max<long long>(1, (n + kDiffThreads - 1) / kDiffThreads)); }
  static long long DotBlocks(long long n)
  {
    return std::max<long long>(1, std::min<long long>(kDiffMaxBlocks, (n + kDiffThreads - 1) / kDiffThreads));
  }
  double* Part() const { return static_cast<double*>(this->Partials.ptr); }

  Status Reduce(long long blocks, double& out)
  {
    double* result = this->Part() + kDiffMaxBlocks;
    DiffReduceKernel<<<1, kDiffThreads>>>(this->Part(), blocks, result);
    Status st = LaunchCheck("the diffusion solve's sums");
    if (!st)
      return st;
    RTE_CUDA_CHECK(cudaMemcpy(&out, result, 8, cudaMemcpyDeviceToHost), "the diffusion solve's sums");
    return Status::Success();
  }
  Status Dot(long long n, const double* a, const double* b, double& out)
  {
    DiffDotKernel<<<static_cast<unsigned>(DotBlocks(n)), kDiffThreads>>>(n, a, b, this->Part());
    const Status st = LaunchCheck("the diffusion solve's dot product");
    return st ? this->Reduce(DotBlocks(n), out) : st;
  }
  Status Download(const double* x, std::size_t n, std::vector<double>& out)
  {
    out.resize(n);
    RTE_CUDA_CHECK(cudaMemcpy(out.data(), x, n * 8, cudaMemcpyDeviceToHost), "the diffusion solution");
    return Status::Success();
  }
  // one Jacobi sweep of level l: s = x + omega (rhs - A x) / diag, then x and s swap
  void Sweep(Level& d, double omega, const double* rhs)
  {
    DiffJacobiKernel<<<Grid(d.n), kDiffThreads>>>(d.dims, d.n, omega, d.diag.d(), d.G[0].f(), d.G[1].f(),
                                                  d.G[2].f(), d.x, rhs, d.s);
    std::swap(d.x, d.s);
  }
  // the V-cycle from level l with right-hand side `rhs`: the result in L[l].x
  Status Cycle(const DiffusionSystem& sys, std::size_t l, const double* rhs)
  {
    Level& d = this->L[l];
    if (l + 1 == this->Count)
    {
      DiffCoarsestKernel<<<Grid(d.n), kDiffThreads>>>(d.n, static_cast<const double*>(this->Inverse.ptr), rhs, d.x);
      return LaunchCheck("the diffusion multigrid's coarsest level");
    }
    const double omega = sys.omega;
    DiffJacobiZeroKernel<<<Grid(d.n), kDiffThreads>>>(d.n, omega, rhs, d.diag.d(), d.x);
    this->Sweep(d, omega, rhs);
    Level& c = this->L[l + 1];
    DiffRestrictKernel<<<Grid(c.n), kDiffThreads>>>(c.dims, c.n, d.dims, d.diag.d(), d.G[0].f(), d.G[1].f(),
                                                    d.G[2].f(), d.x, rhs, static_cast<double*>(c.B.ptr));
    Status st = LaunchCheck("the diffusion multigrid");
    if (!st || !(st = this->Cycle(sys, l + 1, static_cast<const double*>(c.B.ptr))))
      return st;
    DiffProlongKernel<<<Grid(d.n), kDiffThreads>>>(d.dims, d.n, c.dims, c.x, d.x);
    this->Sweep(d, omega, rhs);
    this->Sweep(d, omega, rhs);
    return LaunchCheck("the diffusion multigrid");
  }

  std::unique_ptr<Level[]> L; // (DeviceBuffer does not move)
  std::size_t Count = 0;
  DeviceBuffer Inverse, R, D, AD, XS, Partials;
};

// ---------------------------------------------------------------- the backend
class CudaBackend : public Backend
{
public:
  CudaBackend(int device, const std::string& name)
    : Device(device)
    , Name(name)
  {
  }

  BackendKind Kind() const override { return BackendKind::CUDA; }
  std::string Description() const override { return "CUDA, " + this->Name; }

  std::size_t AvailableMemory() const override
  {
    std::size_t freeBytes = 0, total = 0;
    cudaSetDevice(this->Device);
    if (cudaMemGetInfo(&freeBytes, &total) != cudaSuccess)
    {
      (void)cudaGetLastError();
      return 0;
    }
    return freeBytes;
  }

  double MeasureCopyBandwidth() override
  {
    cudaSetDevice(this->Device);
    return CudaCopyBandwidth();
  }

  // (tau, tauE) of every light over the whole grid on the device (RunPropagation: one
  // PropagateKernel launch per shell; launches on one stream run in order); light l's at
  // depths[(l * whole points + q) * 2 + {0, 1}]
  Status PropagatedDepths(const Problem& problem, const DeviceBuffer& march, float maxStep,
                          DeviceBuffer& depths, const ProgressFunction& progress)
  {
    const RteLattice& lat = problem.lattice;
    const std::size_t points = static_cast<std::size_t>(lat.nx) * lat.ny * lat.nzGlobal;
    Status st = Alloc(depths, 2 * points * problem.lights.size() * 4, nullptr,
                      "the propagated optical depths");
    if (!st)
      return st;
    DeviceBuffer order;
    auto upload = [&](int l, const PropagationOrder& po) -> Status {
      if (l == 0)
        return Alloc(order, points * 4, po.order.data(), "the propagation order");
      RTE_CUDA_CHECK(cudaMemcpy(order.ptr, po.order.data(), points * 4, cudaMemcpyHostToDevice),
                     "the propagation order");
      return Status::Success();
    };
    auto shell = [&](int l, const PropagationOrder& po, std::size_t first, std::size_t count) {
      const RteLight light = problem.lights[l];
      float* d = depths.f() + 2 * points * static_cast<std::size_t>(l);
      PropagateKernel<<<static_cast<unsigned>((count + kBlock - 1) / kBlock), kBlock>>>(
        static_cast<long long>(count), static_cast<long long>(first), static_cast<const unsigned*>(order.ptr),
        po.whole, rteVec3(light.x, light.y, light.z), po.back, maxStep, po.spread, march.f(), d);
      return LaunchCheck("the propagation kernel");
    };
    auto wait = [&]() -> Status {
      RTE_CUDA_CHECK(cudaDeviceSynchronize(), "the propagation kernel");
      return Status::Success();
    };
    return RunPropagation(problem, progress, upload, shell, wait);
  }

  Status InitialApproximation(const Problem& problem, const std::vector<float>& marchField,
                              const InitialApproximationOptions& options,
                              InitialApproximationResult& result,
                              const ProgressFunction& progress) override
  {
    RTE_CUDA_CHECK(cudaSetDevice(this->Device), "cudaSetDevice");
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    RteParams prm = MakeParams(problem, RTE_INSCATTER_MIDPOINT, options.diffusionGuess,
      static_cast<float>(options.rayMarchStep));
    prm.directOnly = options.directTermOnly ? 1 : 0;
    DeviceBuffer ext, alb, ani, march, lights, phase, direct, depth, source, guess, depths;
    Status st = Alloc(ext, n * 4, problem.extinction.data(), "the extinction");
    if (st) st = Alloc(alb, n * 4, problem.albedo.data(), "the albedo");
    if (st) st = Alloc(ani, problem.anisotropy.size() * 4, problem.anisotropy.data(), "the anisotropy");
    if (st) st = Alloc(march, marchField.size() * 4, marchField.data(), "the ray-march field");
    if (st) st = Alloc(lights, problem.lights.size() * sizeof(RteLight), problem.lights.data(), "the lights");
    if (st) st = Alloc(phase, problem.phaseTable.size() * 4, problem.phaseTable.data(), "the phase table");
    if (st) st = Alloc(direct, n * 4, nullptr, "the direct fluence");
    if (st) st = Alloc(depth, n * numLights * 4, nullptr, "the optical depth");
    // (the direct term only: no source and guess on the device, nothing to download of them)
    const std::size_t field = options.directTermOnly ? 0 : n * RTE_NUM_DIRS * 4;
    if (st && field) st = Alloc(source, field, nullptr, "the source");
    if (st && field) st = Alloc(guess, field, nullptr, "the media radiance");
    if (!st)
      return st;
    // Propagated: every light's (tau, tauE) over the whole grid first, shell by shell, in the
    // first 80 % of the progress; then the per-point bodies read them instead of marching
    const bool propagated = options.opticalDepth == OpticalDepthMethod::Propagated;
    const double bodyStart = propagated ? 0.8 : 0.0;
    if (propagated)
    {
      st = this->PropagatedDepths(problem, march, prm.marchStep, depths, progress);
      if (!st)
        return st;
    }
    const std::size_t layer = problem.LayerPoints();
    const int batch = std::max(1, problem.lattice.nz / 10);
    for (int k0 = 0; k0 < problem.lattice.nz; k0 += batch)
    {
      const int k1 = std::min(problem.lattice.nz, k0 + batch);
      const long long count = static_cast<long long>((k1 - k0) * layer);
      if (count == 0)
        continue;
      InitialKernel<<<static_cast<unsigned>((count + kBlock - 1) / kBlock), kBlock>>>(count,
        static_cast<long long>(k0 * layer), prm, ext.f(), alb.f(), ani.f(), march.f(),
        propagated ? depths.f() : nullptr, static_cast<const RteLight*>(lights.ptr), phase.f(),
        direct.f(), depth.f(), source.f(), guess.f());
      st = LaunchCheck("the initial-approximation kernel");
      if (!st)
        return st;
      RTE_CUDA_CHECK(cudaDeviceSynchronize(), "the initial-approximation kernel");
      if (progress && !progress(bodyStart + (1.0 - bodyStart) * static_cast<double>(k1) / problem.lattice.nz))
        return Status::Error(ErrorCode::Aborted, "InitialApproximation aborted");
    }
    result.directFluence.resize(n);
    result.opticalDepth.resize(n * numLights);
    result.source.Resize(field ? n : 0);
    result.mediaRadiance.Resize(field ? n : 0);
    st = rte::Download(direct, n * 4, result.directFluence.data(), "the direct fluence");
    if (st) st = rte::Download(depth, n * numLights * 4, result.opticalDepth.data(), "the optical depth");
    if (st && field) st = rte::Download(source, field, result.source.data.data(), "the source");
    if (st && field) st = rte::Download(guess, field, result.mediaRadiance.data.data(), "the guess");
    return st;
  }

  Status CreateIteration(const Problem& problem, const RadianceField& source,
                         const RadianceField& initial, InScatterQuadrature quadrature,
                         std::unique_ptr<IterationSession>& session) override
  {
    RTE_CUDA_CHECK(cudaSetDevice(this->Device), "cudaSetDevice");
    const std::size_t n = problem.StoredPoints();
    if (source.points != n || initial.points != n)
      return Status::Error(ErrorCode::InvalidState, "source and media radiance do not match the lattice");
    std::unique_ptr<CudaIteration> it(
      new CudaIteration(problem, InScatterRule(quadrature)));
    Status st = it->Setup(problem, source, initial);
    if (!st)
      return st;
    session = std::move(it);
    return Status::Success();
  }

  Status SolveDiffusionSystem(const DiffusionSystem& system, std::vector<double>& x, int& iterations,
                              double& relativeResidual) override
  {
    RTE_CUDA_CHECK(cudaSetDevice(this->Device), "cudaSetDevice");
    if (!system.grid || !system.rhs || system.rhs->size() != system.grid->Cells())
      return Status::Error(ErrorCode::InvalidState, "the diffusion system has no grid level or a right-hand side of the wrong size");
    // 76 bytes per cell of the grid level (its operator 20, the multigrid's two vectors 16, the
    // conjugate gradients' five 40), about 1/7 more with the coarse levels
    const std::size_t need = system.grid->Cells() * 88 + system.coarsestInverse.size() * 8;
    const Status mem = CheckMemory(*this, "the diffusion solve on the GPU", need);
    if (!mem)
      return mem;
    CudaDiffusion solver;
    return solver.Solve(system, x, iterations, relativeResidual);
  }

  Status CollidedFaceFluxes(const RteCollidedGeometry& g, const std::vector<double>& ratio,
                            std::vector<double> flux[3]) override
  {
    RTE_CUDA_CHECK(cudaSetDevice(this->Device), "cudaSetDevice");
    const std::size_t n = static_cast<std::size_t>(g.Dims[0]) * g.Dims[1] * g.Dims[2];
    if (ratio.size() != n || n == 0)
      return Status::Error(ErrorCode::InvalidState, "the face fluxes' tau / l field has " + std::to_string(ratio.size()) +
        " values for " + std::to_string(n) + " stored points");
    std::size_t most = 0;
    for (int a = 0; a < 3; ++a)
      most = std::max(most, static_cast<std::size_t>(g.Dims[a] + 1) * g.Dims[(a + 1) % 3] * g.Dims[(a + 2) % 3]);
    const Status mem = CheckMemory(*this, "the collided source's face fluxes on the GPU", (n + most) * 8);
    if (!mem)
      return mem;
    DeviceBuffer r, out;
    Status st = Alloc(r, n * 8, ratio.data(), "the face fluxes' optical depths");
    if (st)
      st = Alloc(out, most * 8, nullptr, "the face fluxes");
    for (int a = 0; a < 3 && st; ++a)
    {
      const long long count = static_cast<long long>(g.Dims[a] + 1) * g.Dims[(a + 1) % 3] * g.Dims[(a + 2) % 3];
      CollidedFaceFluxKernel<<<static_cast<unsigned>((count + kFaceThreads - 1) / kFaceThreads), kFaceThreads>>>(
        g, static_cast<const double*>(r.ptr), a, count, static_cast<double*>(out.ptr));
      st = LaunchCheck("the face fluxes");
      if (st)
      {
        flux[a].resize(static_cast<std::size_t>(count));
        st = rte::Download(out, static_cast<std::size_t>(count) * 8, flux[a].data(), "the face fluxes");
      }
    }
    return st;
  }

  Status Render(const Problem& problem, const RenderInputs& inputs, const RteCamera& camera,
                RenderImage& image, const ProgressFunction& progress) override
  {
    RTE_CUDA_CHECK(cudaSetDevice(this->Device), "cudaSetDevice");
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    if (!inputs.opticalDepth || inputs.opticalDepth->size() != n * numLights)
      return Status::Error(ErrorCode::InvalidState, "the optical depth of the lights is missing");
    const RteParams prm = MakeParams(problem, RTE_INSCATTER_MIDPOINT, true, 0.0f);
    const std::size_t pixels = static_cast<std::size_t>(camera.width) * camera.height;
    DeviceBuffer ext, alb, ani, depth, lights, phase, view, rad, radiance, opacity;
    Status st = Alloc(ext, n * 4, problem.extinction.data(), "the extinction");
    if (st) st = Alloc(alb, n * 4, problem.albedo.data(), "the albedo");
    if (st) st = Alloc(ani, problem.anisotropy.size() * 4, problem.anisotropy.data(), "the anisotropy");
    if (st) st = Alloc(depth, n * numLights * 4, inputs.opticalDepth->data(), "the optical depth");
    if (st) st = Alloc(lights, problem.lights.size() * sizeof(RteLight), problem.lights.data(), "the lights");
    if (st) st = Alloc(phase, problem.phaseTable.size() * 4, problem.phaseTable.data(), "the phase table");
    if (st) st = Alloc(view, n * 4, nullptr, "the media view");
    if (st) st = Alloc(radiance, pixels * 4, nullptr, "the image");
    if (st) st = Alloc(opacity, pixels * 4, nullptr, "the image");
    if (!st)
      return st;
    if (inputs.mediaRadiance)
    {
      st = Alloc(rad, n * RTE_NUM_DIRS * 4, inputs.mediaRadiance->data.data(), "the media radiance");
      if (!st)
        return st;
      if (n > 0)
      MediaViewKernel<<<static_cast<unsigned>((n + kBlock - 1) / kBlock), kBlock>>>(
        static_cast<long long>(n), prm, camera, rad.f(), ani.f(), phase.f(), view.f());
      st = LaunchCheck("the media-view kernel");
      if (!st)
        return st;
    }
    else
    {
      RTE_CUDA_CHECK(cudaMemset(view.ptr, 0, n * 4), "the media view");
    }
    const RteRenderParams rp = rteMakeRenderParams(prm, inputs.step, inputs.zOwnedLo, inputs.zOwnedHi);
    const dim3 block(16, 8);
    const dim3 grid((camera.width + 15) / 16, (camera.height + 7) / 8);
    RenderKernel<<<grid, block>>>(camera, rp, ext.f(), alb.f(), ani.f(), depth.f(), view.f(),
      static_cast<const RteLight*>(lights.ptr), radiance.f(), opacity.f());
    st = LaunchCheck("the render kernel");
    if (!st)
      return st;
    RTE_CUDA_CHECK(cudaDeviceSynchronize(), "the render kernel");
    if (progress && !progress(1.0))
      return Status::Error(ErrorCode::Aborted, "VolumeRender aborted");
    image.width = camera.width;
    image.height = camera.height;
    image.radiance.resize(pixels);
    image.opacity.resize(pixels);
    st = rte::Download(radiance, pixels * 4, image.radiance.data(), "the image");
    if (st)
      st = rte::Download(opacity, pixels * 4, image.opacity.data(), "the image");
    return st;
  }

private:
  int Device;
  std::string Name;
};

double CudaCopyBandwidth()
{
  const std::size_t bytes = static_cast<std::size_t>(1) << 31;
  void *a = nullptr, *b = nullptr;
  if (cudaMalloc(&a, bytes) != cudaSuccess || cudaMalloc(&b, bytes) != cudaSuccess)
  {
    (void)cudaGetLastError();
    cudaFree(a);
    return 0.0;
  }
  cudaMemset(a, 1, bytes);
  cudaEvent_t e0, e1;
  cudaEventCreate(&e0);
  cudaEventCreate(&e1);
  float best = 1e30f;
  for (int rep = 0; rep < 10; ++rep)
  {
    cudaEventRecord(e0);
    cudaMemcpy(b, a, bytes, cudaMemcpyDeviceToDevice);
    cudaEventRecord(e1);
    cudaEventSynchronize(e1);
    float ms = 0.0f;
    cudaEventElapsedTime(&ms, e0, e1);
    if (rep > 0)
      best = std::min(best, ms);
  }
  cudaEventDestroy(e0);
  cudaEventDestroy(e1);
  cudaFree(a);
  cudaFree(b);
  return 2.0 * bytes / (best * 1e-3);
}

} // namespace

int CountCudaDevices()
{
  int count = 0;
  if (cudaGetDeviceCount(&count) != cudaSuccess)
  {
    (void)cudaGetLastError();
    return 0;
  }
  return count;
}

// device < 0: RTE_CUDA_DEVICE, or 0
std::unique_ptr<Backend> CreateCudaBackend(std::string* why, int requestedDevice)
{
  int count = 0;
  cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess || count == 0)
  {
    (void)cudaGetLastError();
    if (why)
      *why = e != cudaSuccess ? "no usable CUDA device (" + CudaError(e) + ")" : "no CUDA device";
    return nullptr;
  }
  int device = requestedDevice;
  const char* env = std::getenv("RTE_CUDA_DEVICE");
  if (device < 0)
  {
    device = env ? std::atoi(env) : 0;
  }
  if (device < 0 || device >= count)
  {
    if (why)
      *why = std::string(requestedDevice < 0 ? "RTE_CUDA_DEVICE=" : "CUDA device ") +
        std::to_string(device) + " but there are " + std::to_string(count) + " CUDA devices";
    return nullptr;
  }
  cudaDeviceProp prop;
  e = cudaGetDeviceProperties(&prop, device);
  if (e != cudaSuccess)
  {
    if (why)
      *why = "cudaGetDeviceProperties: " + CudaError(e);
    return nullptr;
  }
  return std::unique_ptr<Backend>(new CudaBackend(device, prop.name));
}

} // namespace rte
