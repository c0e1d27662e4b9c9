// The CUDA backend: device buffers and kernel launches around the per-point bodies of
// rte/Physics.h (compiled here as __host__ __device__ functions). Nothing here but indexing,
// the residual reduction and memory management.
//
// Device choice: device 0, or RTE_CUDA_DEVICE=N.
#include "rte/Backend.h"
#include "rte/Physics.h"

#include "../BackendCommon.h"

#include <cuda_runtime.h>

#include <algorithm>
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

__global__ void InitialKernel(long count, long offset, RteParams prm, const float* extinction,
                              const float* albedo, const float* anisotropy, const float* march,
                              const RteLight* lights, const float* phaseTable, float* direct,
                              float* depth, float* source, float* guess)
{
  const long gid = static_cast<long>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (gid >= count)
  {
    return;
  }
  rteInitialApproximationAt(gid + offset, prm, extinction, albedo, anisotropy, march, lights,
                            phaseTable, direct, depth, source, guess);
}

// One thread per point of a row (x), rows of the owned layers in (y, z): no integer division.
// With residual != nullptr the block sums its L1 change and magnitude into residual[0..1].
__global__ void __launch_bounds__(kBlock) IterateKernel(RteParams prm, const float* __restrict__ cur,
                              float* __restrict__ next, const float* __restrict__ source,
                              const float* __restrict__ extinction, const float* __restrict__ albedo,
                              const float* __restrict__ anisotropy,
                              const float* __restrict__ phaseTable, double* residual)
{
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  const int j = blockIdx.y * blockDim.y + threadIdx.y;
  const int k = prm.lat.kBegin + blockIdx.z;
  float change = 0.0f, magnitude = 0.0f;
  if (i < prm.lat.nx && j < prm.lat.ny)
  {
    rteIteratePointAt(i, j, k, prm, cur, next, source, extinction, albedo, anisotropy,
                      phaseTable, &change, &magnitude);
  }
  if (residual)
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
      atomicAdd(&residual[0], c);
      atomicAdd(&residual[1], m);
    }
  }
}

__global__ void MediaViewKernel(long count, RteParams prm, RteCamera cam, const float* radiance,
                                const float* anisotropy, const float* phaseTable, float* view)
{
  const long gid = static_cast<long>(blockIdx.x) * blockDim.x + threadIdx.x;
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

// ---------------------------------------------------------------- the iteration
class CudaIteration : public IterationSession
{
public:
  CudaIteration(const Problem& problem, bool midpoint)
    : Params(MakeParams(problem, midpoint, true, 0.0f))
    , Points(problem.StoredPoints())
    , Layer(problem.LayerPoints())
  {
  }

  Status Setup(const Problem& problem, const RadianceField& source, const RadianceField& initial)
  {
    const std::size_t field = this->Points * RTE_NUM_DIRS * sizeof(float);
    Status st = Alloc(this->Cur, field, initial.data.data(), "the media radiance");
    if (st)
      st = Alloc(this->Next, field, initial.data.data(), "the media radiance");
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
    return st;
  }

  Status Iterate(int count, ResidualNorms* residual) override
  {
    const RteLattice& lat = this->Params.lat;
    const int owned = lat.kEnd - lat.kBegin;
    // rows of whole warps along x, several rows per block when the rows are short
    const int bx = std::min(kBlock, (lat.nx + 31) / 32 * 32);
    const int by = kBlock / bx;
    const dim3 block(bx, by);
    const dim3 grid((lat.nx + bx - 1) / bx, (lat.ny + by - 1) / by, owned);
    for (int c = 0; c < count; ++c)
    {
      const bool want = residual && c == count - 1;
      if (want)
      {
        RTE_CUDA_CHECK(cudaMemsetAsync(this->Residual.ptr, 0, 2 * sizeof(double)), "residual");
      }
      if (owned > 0 && lat.nx > 0 && lat.ny > 0)
      {
        IterateKernel<<<grid, block>>>(this->Params, this->Cur.f(), this->Next.f(),
          this->Source.f(), this->Extinction.f(), this->Albedo.f(), this->Anisotropy.f(),
          this->Phase.f(), want ? static_cast<double*>(this->Residual.ptr) : nullptr);
        Status st = LaunchCheck("the iteration kernel");
        if (!st)
          return st;
      }
      std::swap(this->Cur.ptr, this->Next.ptr);
      if (want)
      {
        double r[2] = { 0.0, 0.0 };
        RTE_CUDA_CHECK(cudaMemcpy(r, this->Residual.ptr, sizeof(r), cudaMemcpyDeviceToHost),
                       "the iteration kernel");
        residual->change = r[0];
        residual->magnitude = r[1];
      }
    }
    if (!residual)
    {
      RTE_CUDA_CHECK(cudaDeviceSynchronize(), "the iteration kernel");
    }
    return Status::Success();
  }

  Status Download(RadianceField& radiance) override
  {
    radiance.Resize(this->Points);
    return rte::Download(this->Cur, radiance.data.size() * 4, radiance.data.data(), "the media radiance");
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

private:
  RteParams Params;
  std::size_t Points, Layer;
  DeviceBuffer Cur, Next, Source, Extinction, Albedo, Anisotropy, Phase, Residual;
};

// Device-to-device copy bandwidth (bytes read + written per second) of the current device:
// best of several copies of a 2 GiB buffer, timed with events.
double CudaCopyBandwidth();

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

  Status InitialApproximation(const Problem& problem, const std::vector<float>& marchField,
                              const InitialApproximationOptions& options,
                              InitialApproximationResult& result,
                              const ProgressFunction& progress) override
  {
    RTE_CUDA_CHECK(cudaSetDevice(this->Device), "cudaSetDevice");
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    const RteParams prm = MakeParams(problem, true, options.diffusionGuess,
      static_cast<float>(options.rayMarchStep));
    DeviceBuffer ext, alb, ani, march, lights, phase, direct, depth, source, guess;
    Status st = Alloc(ext, n * 4, problem.extinction.data(), "the extinction");
    if (st) st = Alloc(alb, n * 4, problem.albedo.data(), "the albedo");
    if (st) st = Alloc(ani, problem.anisotropy.size() * 4, problem.anisotropy.data(), "the anisotropy");
    if (st) st = Alloc(march, marchField.size() * 4, marchField.data(), "the ray-march field");
    if (st) st = Alloc(lights, problem.lights.size() * sizeof(RteLight), problem.lights.data(), "the lights");
    if (st) st = Alloc(phase, problem.phaseTable.size() * 4, problem.phaseTable.data(), "the phase table");
    if (st) st = Alloc(direct, n * 4, nullptr, "the direct fluence");
    if (st) st = Alloc(depth, n * numLights * 4, nullptr, "the optical depth");
    if (st) st = Alloc(source, n * RTE_NUM_DIRS * 4, nullptr, "the source");
    if (st) st = Alloc(guess, n * RTE_NUM_DIRS * 4, nullptr, "the media radiance");
    if (!st)
      return st;
    const std::size_t layer = problem.LayerPoints();
    const int batch = std::max(1, problem.lattice.nz / 10);
    for (int k0 = 0; k0 < problem.lattice.nz; k0 += batch)
    {
      const int k1 = std::min(problem.lattice.nz, k0 + batch);
      const long count = static_cast<long>((k1 - k0) * layer);
      if (count == 0)
        continue;
      InitialKernel<<<static_cast<unsigned>((count + kBlock - 1) / kBlock), kBlock>>>(count,
        static_cast<long>(k0 * layer), prm, ext.f(), alb.f(), ani.f(), march.f(),
        static_cast<const RteLight*>(lights.ptr), phase.f(), direct.f(), depth.f(), source.f(),
        guess.f());
      st = LaunchCheck("the initial-approximation kernel");
      if (!st)
        return st;
      RTE_CUDA_CHECK(cudaDeviceSynchronize(), "the initial-approximation kernel");
      if (progress && !progress(static_cast<double>(k1) / problem.lattice.nz))
        return Status::Error(ErrorCode::Aborted, "InitialApproximation aborted");
    }
    result.directFluence.resize(n);
    result.opticalDepth.resize(n * numLights);
    result.source.Resize(n);
    result.mediaRadiance.Resize(n);
    st = rte::Download(direct, n * 4, result.directFluence.data(), "the direct fluence");
    if (st) st = rte::Download(depth, n * numLights * 4, result.opticalDepth.data(), "the optical depth");
    if (st) st = rte::Download(source, n * RTE_NUM_DIRS * 4, result.source.data.data(), "the source");
    if (st) st = rte::Download(guess, n * RTE_NUM_DIRS * 4, result.mediaRadiance.data.data(), "the guess");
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
      new CudaIteration(problem, quadrature == InScatterQuadrature::Midpoint));
    Status st = it->Setup(problem, source, initial);
    if (!st)
      return st;
    session = std::move(it);
    return Status::Success();
  }

  Status Render(const Problem& problem, const RenderInputs& inputs, const RteCamera& camera,
                RenderImage& image, const ProgressFunction& progress) override
  {
    RTE_CUDA_CHECK(cudaSetDevice(this->Device), "cudaSetDevice");
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    if (!inputs.opticalDepth || inputs.opticalDepth->size() != n * numLights)
      return Status::Error(ErrorCode::InvalidState, "the optical depth of the lights is missing");
    const RteParams prm = MakeParams(problem, true, true, 0.0f);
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
        static_cast<long>(n), prm, camera, rad.f(), ani.f(), phase.f(), view.f());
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
