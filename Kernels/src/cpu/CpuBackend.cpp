// The CPU backend: multithreaded loops around the per-point bodies of rte/Physics.h.
#include "rte/Backend.h"
#include "rte/Physics.h"

#include "../BackendCommon.h"
#include "ThreadPool.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace rte
{
namespace
{

std::size_t HostAvailableMemory()
{
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  std::size_t value = 0;
  std::string unit;
  while (meminfo >> key >> value >> unit)
  {
    if (key == "MemAvailable:")
    {
      return value * 1024;
    }
  }
  return static_cast<std::size_t>(1) << 40;
}

int DefaultThreads(int requested)
{
  if (requested > 0)
  {
    return requested;
  }
  if (const char* env = std::getenv("RTE_NUM_THREADS"))
  {
    int n = std::atoi(env);
    if (n > 0)
    {
      return n;
    }
  }
  unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

// Rows of points (k, j) of the given layer range, so that threads take whole rows.
std::size_t RowCount(const RteLattice& lat, int kBegin, int kEnd)
{
  return static_cast<std::size_t>(kEnd - kBegin) * static_cast<std::size_t>(lat.ny);
}

// ---------------------------------------------------------------- the iteration
// A sweep goes row by row (fixed j, k). A row is split into segments of points with the same
// inflow mask (the directions whose upstream neighbour lies outside the stored lattice: vacuum,
// I = 0): its two end points and everything between them. Each segment runs through one loop
// that the compiler vectorises across points (SIMD over i; clones for AVX-512, AVX2 and
// baseline x86-64 chosen at run time). The physics is rteTransportUpdate; only the gathering is
// specific to this loop: one stream per direction for the upstream values, the own values, the
// source and the output, with the upstream stream of an inflow direction reading a row of
// zeros. Opacities come from a per-point cache (three exponentials a point per sweep would cost
// more than their 12 bytes of memory traffic).
//
// A segment is swept in blocks of a fixed kSweepBlock points, so that each block is whole SIMD
// vectors with no scalar remainder: the last, partial block is shifted back to end at the
// segment's end and recomputes a few points (Jacobi: the same inputs give the same values),
// whose residual is counted once. (A scalar remainder of up to 15 points a row took more time
// than the vectorised points before it.) `#pragma GCC ivdep` rather than `omp simd`: the
// streams never overlap the output, and GCC's `omp simd` lowering of the per-point arrays kept
// the body scalar.
struct RowStreams
{
  // all relative to the start of the row: index i
  const float* in[RTE_NUM_DIRS];  // upstream neighbour, per direction
  const float* own[RTE_NUM_DIRS]; // the point's own previous value (midpoint quadrature)
  const float* src[RTE_NUM_DIRS]; // volumetric source
  float* dst[RTE_NUM_DIRS];       // output
  const float* alpha[3];
  const float* albedo;
  const float* anisotropy; // per point (ScatterVarying only)
  const float* phaseTable;
  float kappa[5]; // uniform anisotropy
  int midpoint;
  int inflow; // inflow mask of the segment
};

constexpr long kSweepBlock = 16;

enum ScatteringMode
{
  ScatterIsotropic = 0,
  ScatterUniform = 1,
  ScatterVarying = 2
};

// One point: rteTransportUpdate on the gathered values; adds |change| and the sum to ch, mag.
template <int Mode, bool Inflow, bool Residual>
__attribute__((always_inline)) inline void SweepPoint(const RowStreams& s, long i, float weight,
                                                      float& ch, float& mag)
{
  float incoming[RTE_NUM_DIRS], previous[RTE_NUM_DIRS], q[RTE_NUM_DIRS], out[RTE_NUM_DIRS];
  float alpha[3], kappa[5];
  const int inflow = Inflow ? s.inflow : 0;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    incoming[d] = s.in[d][i];
    previous[d] = s.own[d][i];
    q[d] = s.src[d][i];
  }
  alpha[0] = s.alpha[0][i];
  alpha[1] = s.alpha[1][i];
  alpha[2] = s.alpha[2][i];
  if (Mode == ScatterIsotropic)
  {
    rteTransportUpdateIsotropic(incoming, previous, s.midpoint, q, alpha, s.albedo[i], inflow,
                                out);
  }
  else
  {
    if (Mode == ScatterUniform)
    {
      for (int c = 0; c < 5; ++c)
        kappa[c] = s.kappa[c];
    }
    else
    {
      rtePhaseKernel(s.phaseTable, s.anisotropy[i], kappa);
    }
    rteTransportUpdate(incoming, previous, s.midpoint, q, alpha, s.albedo[i], kappa, inflow, out);
  }
  float c = 0.0f, m = 0.0f;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    s.dst[d][i] = out[d];
    if (Residual)
    {
      c += fabsf(out[d] - previous[d]);
      m += out[d];
    }
  }
  if (Residual)
  {
    ch += weight * c;
    mag += weight * m;
  }
}

template <int Mode, bool Inflow, bool Residual>
__attribute__((always_inline)) inline void SweepSegment(const RowStreams& s, long i0, long i1,
                                                        float& change, float& magnitude)
{
  float ch = 0.0f, mag = 0.0f;
  if (i1 - i0 < kSweepBlock)
  {
#pragma GCC ivdep
    for (long i = i0; i < i1; ++i)
    {
      SweepPoint<Mode, Inflow, Residual>(s, i, 1.0f, ch, mag);
    }
  }
  else
  {
    long ib = i0;
    for (; ib + kSweepBlock <= i1; ib += kSweepBlock)
    {
      float c = 0.0f, m = 0.0f;
#pragma GCC ivdep
      for (long q = 0; q < kSweepBlock; ++q)
      {
        SweepPoint<Mode, Inflow, Residual>(s, ib + q, 1.0f, c, m);
      }
      ch += c;
      mag += m;
    }
    if (ib < i1)
    {
      // the last block, shifted back: points before ib were done (and counted) already
      const long first = i1 - kSweepBlock;
      float c = 0.0f, m = 0.0f;
#pragma GCC ivdep
      for (long q = 0; q < kSweepBlock; ++q)
      {
        SweepPoint<Mode, Inflow, Residual>(s, first + q, first + q >= ib ? 1.0f : 0.0f, c, m);
      }
      ch += c;
      mag += m;
    }
  }
  change = ch;
  magnitude = mag;
}

template <bool Inflow, bool Residual>
__attribute__((always_inline)) inline void SweepSegmentMode(const RowStreams& s, int mode,
                                                            long i0, long i1, float& change,
                                                            float& magnitude)
{
  switch (mode)
  {
    case ScatterIsotropic:
      SweepSegment<ScatterIsotropic, Inflow, Residual>(s, i0, i1, change, magnitude);
      break;
    case ScatterUniform:
      SweepSegment<ScatterUniform, Inflow, Residual>(s, i0, i1, change, magnitude);
      break;
    default:
      SweepSegment<ScatterVarying, Inflow, Residual>(s, i0, i1, change, magnitude);
      break;
  }
}

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void SweepRowSegment(const RowStreams& s, int mode, bool residual, long i0, long i1,
                     float* change, float* magnitude)
{
  *change = 0.0f;
  *magnitude = 0.0f;
  if (s.inflow)
  {
    if (residual)
      SweepSegmentMode<true, true>(s, mode, i0, i1, *change, *magnitude);
    else
      SweepSegmentMode<true, false>(s, mode, i0, i1, *change, *magnitude);
  }
  else
  {
    if (residual)
      SweepSegmentMode<false, true>(s, mode, i0, i1, *change, *magnitude);
    else
      SweepSegmentMode<false, false>(s, mode, i0, i1, *change, *magnitude);
  }
}

class CpuIteration : public IterationSession
{
public:
  CpuIteration(ThreadPool& pool, const Problem& problem, const RadianceField& source,
               const RadianceField& initial, InScatterQuadrature quadrature)
    : Pool(pool)
    , Params(MakeParams(problem, quadrature == InScatterQuadrature::Midpoint, true, 0.0f))
    , Points(problem.StoredPoints())
    , Layer(problem.LayerPoints())
    , Current(initial.data)
    , Next(initial.data)
    , Source(source.data)
    , Extinction(problem.extinction)
    , Albedo(problem.albedo)
    , Anisotropy(problem.anisotropy)
    , PhaseTable(problem.phaseTable)
  {
    const RteLattice& lat = this->Params.lat;
    float stepLength[3];
    rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
    for (int c = 0; c < 3; ++c)
    {
      this->Alpha[c].resize(this->Points);
    }
    for (std::size_t p = 0; p < this->Points; ++p)
    {
      float a[3];
      rtePlaneOpacities(this->Extinction[p], stepLength, a);
      for (int c = 0; c < 3; ++c)
      {
        this->Alpha[c][p] = a[c];
      }
    }
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      int ox, oy, oz;
      rteDirectionOffset(d, &ox, &oy, &oz);
      this->Upstream[d] = ox + static_cast<long>(oy) * lat.nx + static_cast<long>(oz) * lat.nx * lat.ny;
      this->Offset[d][0] = ox;
      this->Offset[d][1] = oy;
      this->Offset[d][2] = oz;
    }
    rtePhaseKernel(this->PhaseTable.data(), this->Anisotropy[0], this->UniformKappa);
    this->Zeros.assign(static_cast<std::size_t>(lat.nx), 0.0f);
    this->Mode = this->Params.isotropic ? ScatterIsotropic
                                        : (this->Params.uniformAnisotropy ? ScatterUniform : ScatterVarying);
  }

  Status Iterate(int count, ResidualNorms* residual) override
  {
    for (int c = 0; c < count; ++c)
    {
      this->Sweep(c == count - 1 ? residual : nullptr);
      std::swap(this->Current, this->Next);
    }
    return Status::Success();
  }

  Status Download(RadianceField& radiance) override
  {
    radiance.points = this->Points;
    radiance.data = this->Current;
    return Status::Success();
  }

  Status ReadLayer(int storageLayer, std::vector<float>& values) override
  {
    values.resize(RTE_NUM_DIRS * this->Layer);
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      const float* src = this->Current.data() + d * this->Points + storageLayer * this->Layer;
      std::copy(src, src + this->Layer, values.data() + d * this->Layer);
    }
    return Status::Success();
  }

  Status WriteLayer(int storageLayer, const std::vector<float>& values) override
  {
    if (values.size() != RTE_NUM_DIRS * this->Layer)
    {
      return Status::Error(ErrorCode::InvalidState, "halo layer has the wrong size");
    }
    // into both buffers: ghost layers stay as exchanged until the next exchange
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      const float* src = values.data() + d * this->Layer;
      const std::size_t at = d * this->Points + storageLayer * this->Layer;
      std::copy(src, src + this->Layer, this->Current.data() + at);
      std::copy(src, src + this->Layer, this->Next.data() + at);
    }
    return Status::Success();
  }

private:
  void Sweep(ResidualNorms* residual)
  {
    const RteLattice& lat = this->Params.lat;
    const int workers = this->Pool.Size();
    std::vector<double> change(workers, 0.0), magnitude(workers, 0.0);
    const float* cur = this->Current.data();
    float* next = this->Next.data();
    const bool wantResidual = residual != nullptr;
    this->Pool.ParallelFor(RowCount(lat, lat.kBegin, lat.kEnd), 4,
      [&](std::size_t begin, std::size_t end, int worker) {
        double ch = 0.0, mag = 0.0;
        const long n = static_cast<long>(this->Points);
        RowStreams st;
        st.phaseTable = this->PhaseTable.data();
        for (int c = 0; c < 5; ++c)
        {
          st.kappa[c] = this->UniformKappa[c];
        }
        st.midpoint = this->Params.midpoint;
        for (std::size_t row = begin; row < end; ++row)
        {
          const long r = static_cast<long>(row);
          const int k = lat.kBegin + static_cast<int>(r / lat.ny);
          const int j = static_cast<int>(r % lat.ny);
          const long base = (static_cast<long>(k) * lat.ny + j) * lat.nx;
          for (int d = 0; d < RTE_NUM_DIRS; ++d)
          {
            st.own[d] = cur + d * n + base;
            st.src[d] = this->Source.data() + d * n + base;
            st.dst[d] = next + d * n + base;
          }
          for (int c = 0; c < 3; ++c)
          {
            st.alpha[c] = this->Alpha[c].data() + base;
          }
          st.albedo = this->Albedo.data() + base;
          st.anisotropy = this->Mode == ScatterVarying ? this->Anisotropy.data() + base : nullptr;
          // segments of one inflow mask: the end points and the points between them
          int bounds[4] = { 0, 1, lat.nx - 1, lat.nx };
          int segments = 3;
          if (lat.nx < 3)
          {
            bounds[1] = 1;
            bounds[2] = lat.nx;
            segments = lat.nx;
          }
          for (int sgm = 0; sgm < segments; ++sgm)
          {
            const int i0 = bounds[sgm], i1 = bounds[sgm + 1];
            if (i1 <= i0)
            {
              continue;
            }
            st.inflow = 0;
            for (int d = 0; d < RTE_NUM_DIRS; ++d)
            {
              const int qi = i0 - this->Offset[d][0], qj = j - this->Offset[d][1],
                        qk = k - this->Offset[d][2];
              // i - ox is inside for every point of a segment or for none
              if (qi < 0 || qi >= lat.nx || (i1 - 1 - this->Offset[d][0]) >= lat.nx || qj < 0 ||
                qj >= lat.ny || qk < 0 || qk >= lat.nz)
              {
                st.inflow |= 1 << d;
                st.in[d] = this->Zeros.data();
              }
              else
              {
                st.in[d] = cur + d * n + base - this->Upstream[d];
              }
            }
            float c, m;
            SweepRowSegment(st, this->Mode, wantResidual, i0, i1, &c, &m);
            ch += c;
            mag += m;
          }
        }
        change[worker] += ch;
        magnitude[worker] += mag;
      });
    if (residual)
    {
      residual->change = 0.0;
      residual->magnitude = 0.0;
      for (int w = 0; w < workers; ++w)
      {
        residual->change += change[w];
        residual->magnitude += magnitude[w];
      }
    }
  }

  ThreadPool& Pool;
  RteParams Params;
  std::size_t Points;
  std::size_t Layer;
  std::vector<float> Current, Next;
  const std::vector<float> Source, Extinction, Albedo, Anisotropy;
  const std::vector<float>& PhaseTable;
  std::vector<float> Alpha[3];
  long Upstream[RTE_NUM_DIRS];
  float UniformKappa[5];
  int Mode;
  int Offset[RTE_NUM_DIRS][3];
  std::vector<float> Zeros; // the upstream row of an inflow direction
};

// ---------------------------------------------------------------- the backend
class CpuBackend : public Backend
{
public:
  explicit CpuBackend(int threads)
    : Pool(DefaultThreads(threads))
  {
  }

  BackendKind Kind() const override { return BackendKind::CPU; }

  std::string Description() const override
  {
    return "CPU, " + std::to_string(this->Pool.Size()) + " thread" +
      (this->Pool.Size() == 1 ? "" : "s");
  }

  std::size_t AvailableMemory() const override { return HostAvailableMemory(); }

  double MeasureCopyBandwidth() override
  {
    const std::size_t n = static_cast<std::size_t>(1) << 27; // 512 MiB per buffer
    std::vector<float> a(n, 1.0f), b(n, 0.0f);
    double best = 0.0;
    for (int rep = 0; rep < 5; ++rep)
    {
      const auto t0 = std::chrono::steady_clock::now();
      const std::size_t chunk = (n + this->Pool.Size() - 1) / this->Pool.Size();
      this->Pool.ParallelFor(n, chunk, [&](std::size_t begin, std::size_t end, int) {
        std::memcpy(b.data() + begin, a.data() + begin, (end - begin) * sizeof(float));
      });
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      best = std::max(best, 2.0 * n * sizeof(float) / s);
    }
    return best;
  }

  Status InitialApproximation(const Problem& problem, const std::vector<float>& marchField,
                              const InitialApproximationOptions& options,
                              InitialApproximationResult& result,
                              const ProgressFunction& progress) override
  {
    const RteLattice lat = problem.lattice;
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    if (marchField.size() != 2 * static_cast<std::size_t>(lat.nx) * lat.ny * lat.nzGlobal)
    {
      return Status::Error(ErrorCode::InvalidState, "the ray-march field does not cover the grid");
    }
    try
    {
      result.directFluence.assign(n, 0.0f);
      result.opticalDepth.assign(n * numLights, 0.0f);
      result.source.Resize(n);
      result.mediaRadiance.Resize(n);
    }
    catch (const std::bad_alloc&)
    {
      return Status::Error(ErrorCode::OutOfMemory, "could not allocate the initial approximation");
    }
    const RteParams prm = MakeParams(problem, true, options.diffusionGuess,
      static_cast<float>(options.rayMarchStep));
    // layers in batches so that progress is reported and abort is honoured between them
    const int batch = std::max(1, lat.nz / 20);
    for (int k0 = 0; k0 < lat.nz; k0 += batch)
    {
      const int k1 = std::min(lat.nz, k0 + batch);
      this->Pool.ParallelFor(RowCount(lat, k0, k1), 1, [&](std::size_t begin, std::size_t end, int) {
        for (std::size_t row = begin; row < end; ++row)
        {
          const long base = (static_cast<long>(k0) * lat.ny + static_cast<long>(row)) * lat.nx;
          for (int i = 0; i < lat.nx; ++i)
          {
            rteInitialApproximationAt(base + i, prm, problem.extinction.data(),
              problem.albedo.data(), problem.anisotropy.data(), marchField.data(),
              problem.lights.data(), problem.phaseTable.data(), result.directFluence.data(),
              result.opticalDepth.data(), result.source.data.data(),
              result.mediaRadiance.data.data());
          }
        }
      });
      if (progress && !progress(static_cast<double>(k1) / lat.nz))
      {
        return Status::Error(ErrorCode::Aborted, "InitialApproximation aborted");
      }
    }
    return Status::Success();
  }

  Status CreateIteration(const Problem& problem, const RadianceField& source,
                         const RadianceField& initial, InScatterQuadrature quadrature,
                         std::unique_ptr<IterationSession>& session) override
  {
    const std::size_t n = problem.StoredPoints();
    if (source.points != n || initial.points != n || source.data.size() != n * RTE_NUM_DIRS ||
      initial.data.size() != n * RTE_NUM_DIRS)
    {
      return Status::Error(ErrorCode::InvalidState,
        "source and media radiance must have 12 values for each of the " + std::to_string(n) +
          " lattice points");
    }
    try
    {
      session.reset(new CpuIteration(this->Pool, problem, source, initial, quadrature));
    }
    catch (const std::bad_alloc&)
    {
      return Status::Error(ErrorCode::OutOfMemory, "could not allocate the iteration buffers");
    }
    return Status::Success();
  }

  Status Render(const Problem& problem, const RenderInputs& inputs, const RteCamera& camera,
                RenderImage& image, const ProgressFunction& progress) override
  {
    const RteLattice lat = problem.lattice;
    const std::size_t n = problem.StoredPoints();
    const int numLights = static_cast<int>(problem.lights.size());
    if (!inputs.opticalDepth || inputs.opticalDepth->size() != n * numLights)
    {
      return Status::Error(ErrorCode::InvalidState, "the optical depth of the lights is missing");
    }
    const RteParams prm = MakeParams(problem, true, true, 0.0f);
    std::vector<float> mediaView(n, 0.0f);
    if (inputs.mediaRadiance)
    {
      const float* rad = inputs.mediaRadiance->data.data();
      this->Pool.ParallelFor(RowCount(lat, 0, lat.nz), 8, [&](std::size_t begin, std::size_t end, int) {
        for (std::size_t row = begin; row < end; ++row)
        {
          const long base = static_cast<long>(row) * lat.nx;
          for (int i = 0; i < lat.nx; ++i)
          {
            mediaView[base + i] = rteMediaViewAt(base + i, prm, camera, rad,
              problem.anisotropy.data(), problem.phaseTable.data());
          }
        }
      });
    }
    const RteRenderParams rp = rteMakeRenderParams(prm, inputs.step, inputs.zOwnedLo, inputs.zOwnedHi);
    image.width = camera.width;
    image.height = camera.height;
    image.radiance.assign(static_cast<std::size_t>(camera.width) * camera.height, 0.0f);
    image.opacity.assign(image.radiance.size(), 0.0f);
    const int batch = std::max(1, camera.height / 10);
    for (int y0 = 0; y0 < camera.height; y0 += batch)
    {
      const int y1 = std::min(camera.height, y0 + batch);
      this->Pool.ParallelFor(static_cast<std::size_t>(y1 - y0), 1,
        [&](std::size_t begin, std::size_t end, int) {
          for (std::size_t r = begin; r < end; ++r)
          {
            for (int px = 0; px < camera.width; ++px)
            {
              rteRenderPixel(px, y0 + static_cast<int>(r), camera, rp, problem.extinction.data(),
                problem.albedo.data(), problem.anisotropy.data(), inputs.opticalDepth->data(),
                mediaView.data(), problem.lights.data(), image.radiance.data(),
                image.opacity.data());
            }
          }
        });
      if (progress && !progress(static_cast<double>(y1) / camera.height))
      {
        return Status::Error(ErrorCode::Aborted, "VolumeRender aborted");
      }
    }
    return Status::Success();
  }

private:
  ThreadPool Pool;
};

} // namespace

std::unique_ptr<Backend> CreateCpuBackend(int threads)
{
  return std::unique_ptr<Backend>(new CpuBackend(threads));
}

} // namespace rte
