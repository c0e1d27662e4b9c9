// The CPU backend: multithreaded loops around the per-point bodies of rte/Physics.h.
#include "rte/Acceleration.h"
#include "rte/Backend.h"
#include "rte/Physics.h"

#include "../BackendCommon.h"
#include "ThreadPool.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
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
  const float* weight[3]; // the upstream radiance's weight in the in-scattering, per plane
  const float* albedo;
  const float* anisotropy; // per point (ScatterVarying only)
  const float* phaseTable;
  float kappa[5]; // uniform anisotropy
  int implicitMean;      // ThickStep's implicit isotropic step (rteImplicitMeanStep)
  int rowInflow;         // inflow mask of the row (upstream row outside the lattice)
  const int* endInflow;  // per i: inflow mask from the x ends (i - ox outside the row)
};

constexpr std::int64_t kSweepBlock = 16;
// The sweep's tiles (the unit of work of a thread): up to kTilePoints points of a layer (whole
// rows) by up to kTileLayers layers, fewer where the threads would otherwise lack tiles.
// Measured on the 2-core VM (BENCHMARKS.md): long runs of consecutive rows a thread are worth
// more than a small cache footprint; 4-row chunks dealt out to the threads in turn ran at 2/3
// of the speed.
constexpr int kTilePoints = 16384;
constexpr int kTileLayers = 16;
constexpr int kTilesPerThread = 4;

enum ScatteringMode
{
  ScatterIsotropic = 0,
  ScatterUniform = 1,
  ScatterVarying = 2
};

// One point: rteTransportUpdate on the gathered values; adds |change| and the sum to ch, mag.
template <int Mode, bool Inflow, bool Residual, bool Implicit>
__attribute__((always_inline)) inline void SweepPoint(const RowStreams& s, std::int64_t i, float weight,
                                                      float& ch, float& mag)
{
  float incoming[RTE_NUM_DIRS], previous[RTE_NUM_DIRS], q[RTE_NUM_DIRS], out[RTE_NUM_DIRS];
  float alpha[3], upstreamWeight[3], kappa[5];
  const int inflow = Inflow ? (s.rowInflow | s.endInflow[i]) : 0;
  RTE_UNROLL
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    // an end point's upstream value in x is read (from the neighbouring row or the storage's
    // guard) and replaced by the vacuum's 0, so that the load does not depend on the lane
    const float v = s.in[d][i];
    incoming[d] = (Inflow && ((inflow >> d) & 1)) ? 0.0f : v;
    previous[d] = s.own[d][i];
    q[d] = s.src[d][i];
  }
  alpha[0] = s.alpha[0][i];
  alpha[1] = s.alpha[1][i];
  alpha[2] = s.alpha[2][i];
  upstreamWeight[0] = s.weight[0][i];
  upstreamWeight[1] = s.weight[1][i];
  upstreamWeight[2] = s.weight[2][i];
  if (Mode == ScatterIsotropic)
  {
    rteTransportUpdateIsotropic(incoming, previous, upstreamWeight, Implicit ? 1 : 0, q, alpha,
                                s.albedo[i], inflow, out);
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
    rteTransportUpdate(incoming, previous, upstreamWeight, Implicit ? 1 : 0, q, alpha, s.albedo[i],
                       kappa, inflow, out);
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

// kSweepBlock points from `first`; points before countFrom were counted already.
template <int Mode, bool Inflow, bool Residual, bool Implicit>
__attribute__((always_inline)) inline void SweepBlock(const RowStreams& s, std::int64_t first,
                                                      std::int64_t countFrom, float& ch, float& mag)
{
  float c = 0.0f, m = 0.0f;
#pragma GCC ivdep
  for (std::int64_t q = 0; q < kSweepBlock; ++q)
  {
    SweepPoint<Mode, Inflow, Residual, Implicit>(s, first + q, first + q >= countFrom ? 1.0f : 0.0f, c, m);
  }
  ch += c;
  mag += m;
}

// A whole row of nx points: the blocks that hold an end point (or every block of a row on the
// lattice's boundary) take the inflow masks into account, the others do not need to.
template <int Mode, bool Residual, bool Implicit>
__attribute__((always_inline)) inline void SweepRowPoints(const RowStreams& s, std::int64_t nx,
                                                          float& change, float& magnitude)
{
  float ch = 0.0f, mag = 0.0f;
  if (nx < kSweepBlock)
  {
#pragma GCC ivdep
    for (std::int64_t i = 0; i < nx; ++i)
    {
      SweepPoint<Mode, true, Residual, Implicit>(s, i, 1.0f, ch, mag);
    }
  }
  else
  {
    const bool boundaryRow = s.rowInflow != 0;
    std::int64_t ib = 0;
    for (; ib + kSweepBlock <= nx; ib += kSweepBlock)
    {
      if (boundaryRow || ib == 0 || ib + kSweepBlock == nx)
        SweepBlock<Mode, true, Residual, Implicit>(s, ib, ib, ch, mag);
      else
        SweepBlock<Mode, false, Residual, Implicit>(s, ib, ib, ch, mag);
    }
    if (ib < nx)
    {
      // the last block, shifted back to end at the row's end
      SweepBlock<Mode, true, Residual, Implicit>(s, nx - kSweepBlock, ib, ch, mag);
    }
  }
  change = ch;
  magnitude = mag;
}

// One row for a scattering mode and residual flag; Implicit: the thick-step rule's implicit
// isotropic step, a separate instantiation so that the midpoint and upstream rules' loops stay
// as they were
template <bool Implicit>
__attribute__((always_inline)) inline void SweepRowFor(const RowStreams& s, int mode, bool residual,
                                                       std::int64_t nx, float* change, float* magnitude)
{
  switch (mode * 2 + (residual ? 1 : 0))
  {
    case ScatterIsotropic * 2:
      SweepRowPoints<ScatterIsotropic, false, Implicit>(s, nx, *change, *magnitude);
      break;
    case ScatterIsotropic * 2 + 1:
      SweepRowPoints<ScatterIsotropic, true, Implicit>(s, nx, *change, *magnitude);
      break;
    case ScatterUniform * 2:
      SweepRowPoints<ScatterUniform, false, Implicit>(s, nx, *change, *magnitude);
      break;
    case ScatterUniform * 2 + 1:
      SweepRowPoints<ScatterUniform, true, Implicit>(s, nx, *change, *magnitude);
      break;
    case ScatterVarying * 2:
      SweepRowPoints<ScatterVarying, false, Implicit>(s, nx, *change, *magnitude);
      break;
    default:
      SweepRowPoints<ScatterVarying, true, Implicit>(s, nx, *change, *magnitude);
      break;
  }
}

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void SweepRow(const RowStreams& s, int mode, bool residual, std::int64_t nx, float* change,
              float* magnitude)
{
  *change = 0.0f;
  *magnitude = 0.0f;
  if (s.implicitMean)
    SweepRowFor<true>(s, mode, residual, nx, change, magnitude);
  else
    SweepRowFor<false>(s, mode, residual, nx, change, magnitude);
}

class CpuIteration : public IterationSession
{
public:
  CpuIteration(ThreadPool& pool, const Problem& problem, const RadianceField& source,
               const RadianceField& initial, InScatterQuadrature quadrature)
    : Pool(pool)
    , Params(MakeParams(problem, InScatterRule(quadrature), true, 0.0f))
    , Points(problem.StoredPoints())
    , Layer(problem.LayerPoints())
    , Stride(DirectionStride(problem.StoredPoints()))
    , Extinction(problem.extinction)
    , Albedo(problem.albedo)
    , Anisotropy(problem.anisotropy)
    , PhaseTable(problem.phaseTable)
  {
    const RteLattice& lat = this->Params.lat;
    // buffer B starts kGap floats further along the cache sets than buffer A, the source
    // kSourcePad floats: the three streams of one direction do not share sets either
    this->Radiance.assign(2 * kGuard + 2 * RTE_NUM_DIRS * this->Stride + kGap, 0.0f);
    this->Cur = this->Radiance.data() + kGuard;
    this->Nxt = this->Cur + RTE_NUM_DIRS * this->Stride + kGap;
    this->Pack(initial.data, this->Cur);
    this->Pack(initial.data, this->Nxt);
    this->SourceStore.assign(kSourcePad + RTE_NUM_DIRS * this->Stride, 0.0f);
    this->Src = this->SourceStore.data() + kSourcePad;
    this->Pack(source.data, this->SourceStore.data() + kSourcePad);
    float stepLength[3];
    rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
    // The in-scatter weights: per point for the thick-step rule (they depend on the opacity),
    // else one row of the rule's constant (12 bytes per point only where they vary)
    this->WeightPerPoint = this->Params.inScatterRule == RTE_INSCATTER_THICK;
    for (int c = 0; c < 3; ++c)
    {
      this->Alpha[c].resize(this->Points);
      this->Weight[c].resize(this->WeightPerPoint ? this->Points : static_cast<std::size_t>(lat.nx));
    }
    // each point written by one thread: the same values for any thread count
    this->Pool.ParallelFor(this->Points, 4096, [&](std::size_t begin, std::size_t end, int) {
      for (std::size_t p = begin; p < end; ++p)
      {
        float a[3], w[3];
        rtePlaneOpacities(this->Extinction[p], stepLength, a);
        rteInScatterWeights(this->Params.inScatterRule, a, w);
        for (int c = 0; c < 3; ++c)
        {
          this->Alpha[c][p] = a[c];
          if (this->WeightPerPoint || p < this->Weight[c].size())
          {
            this->Weight[c][p] = w[c];
          }
        }
      }
    });
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      int ox, oy, oz;
      rteDirectionOffset(d, &ox, &oy, &oz);
      this->Upstream[d] = ox + static_cast<std::int64_t>(oy) * lat.nx + static_cast<std::int64_t>(oz) * lat.nx * lat.ny;
      this->Offset[d][0] = ox;
      this->Offset[d][1] = oy;
      this->Offset[d][2] = oz;
    }
    rtePhaseKernel(this->PhaseTable.data(), this->Anisotropy[0], this->UniformKappa);
    this->Zeros.assign(static_cast<std::size_t>(lat.nx), 0.0f);
    this->EndInflow.assign(static_cast<std::size_t>(lat.nx), 0);
    for (int i = 0; i < lat.nx; ++i)
    {
      for (int d = 0; d < RTE_NUM_DIRS; ++d)
      {
        const int qi = i - this->Offset[d][0];
        if (qi < 0 || qi >= lat.nx)
        {
          this->EndInflow[i] |= 1 << d;
        }
      }
    }
    this->Mode = this->Params.isotropic ? ScatterIsotropic
                                        : (this->Params.uniformAnisotropy ? ScatterUniform : ScatterVarying);
  }

  Status Iterate(int count, ResidualNorms* residual) override
  {
    for (int c = 0; c < count; ++c)
    {
      this->Sweep(c == count - 1 ? residual : nullptr);
      std::swap(this->Cur, this->Nxt);
    }
    return Status::Success();
  }

  Status Download(RadianceField& radiance) override
  {
    radiance.points = this->Points;
    radiance.data.resize(RTE_NUM_DIRS * this->Points);
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      const float* from = this->Cur + d * this->Stride;
      std::copy(from, from + this->Points, radiance.data.data() + d * this->Points);
    }
    return Status::Success();
  }

  Status ReadLayer(int storageLayer, std::vector<float>& values) override
  {
    values.resize(RTE_NUM_DIRS * this->Layer);
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      const float* src = this->Cur + d * this->Stride + storageLayer * this->Layer;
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
      const std::size_t at = d * this->Stride + storageLayer * this->Layer;
      std::copy(src, src + this->Layer, this->Cur + at);
      std::copy(src, src + this->Layer, this->Nxt + at);
    }
    return Status::Success();
  }

  Status MeanRadiance(std::vector<float>& mean) override
  {
    mean.assign(this->Points, 0.0f);
    this->Pool.ParallelFor(this->Points, 16384, [&](std::size_t b0, std::size_t b1, int) {
      for (int d = 0; d < RTE_NUM_DIRS; ++d)
      {
        const float* from = this->Cur + d * this->Stride;
        for (std::size_t p = b0; p < b1; ++p)
          mean[p] += from[p];
      }
      for (std::size_t p = b0; p < b1; ++p)
        mean[p] *= 1.0f / RTE_NUM_DIRS;
    });
    return Status::Success();
  }

  Status AddIsotropic(const std::vector<float>& correction, bool nonNegative) override
  {
    if (correction.size() != this->Points)
    {
      return Status::Error(ErrorCode::InvalidState, "isotropic correction has the wrong size");
    }
    this->Pool.ParallelFor(this->Points, 16384, [&](std::size_t b0, std::size_t b1, int) {
      for (int d = 0; d < RTE_NUM_DIRS; ++d)
      {
        float* to = this->Cur + d * this->Stride;
        for (std::size_t p = b0; p < b1; ++p)
          to[p] = CorrectedRadiance(to[p], correction[p], nonNegative);
      }
    });
    return Status::Success();
  }

private:
  void Sweep(ResidualNorms* residual)
  {
    const RteLattice& lat = this->Params.lat;
    const int workers = this->Pool.Size();
    const float* cur = this->Cur;
    float* next = this->Nxt;
    const bool wantResidual = residual != nullptr;
    // Tiles of bandRows rows (j) by chunkLayers layers (k), each swept layer by layer.
    const int layers = lat.kEnd - lat.kBegin;
    int bandRows = std::max(1, std::min(lat.ny, kTilePoints / std::max(1, lat.nx)));
    int chunkLayers = kTileLayers;
    auto tiles = [&]() {
      return static_cast<std::int64_t>((lat.ny + bandRows - 1) / bandRows) *
        ((layers + chunkLayers - 1) / chunkLayers);
    };
    while (tiles() < static_cast<std::int64_t>(kTilesPerThread) * workers && (chunkLayers > 1 || bandRows > 1))
    {
      if (chunkLayers > 1)
        chunkLayers = (chunkLayers + 1) / 2;
      else
        bandRows = (bandRows + 1) / 2;
    }
    const int bands = (lat.ny + bandRows - 1) / bandRows;
    const int chunks = (layers + chunkLayers - 1) / chunkLayers;
    const std::size_t tileCount = static_cast<std::size_t>(bands) * static_cast<std::size_t>(chunks);
    // the residual per tile, summed in tile order afterwards: the same bits whichever thread
    // swept which tile (the pool hands out tiles dynamically)
    if (wantResidual)
    {
      this->TileChange.assign(tileCount, 0.0);
      this->TileMagnitude.assign(tileCount, 0.0);
    }
    this->Pool.ParallelFor(tileCount, 1,
      [&](std::size_t tBegin, std::size_t tEnd, int) {
        const std::int64_t n = static_cast<std::int64_t>(this->Stride);
        RowStreams st;
        st.phaseTable = this->PhaseTable.data();
        for (int c = 0; c < 5; ++c)
        {
          st.kappa[c] = this->UniformKappa[c];
        }
        st.endInflow = this->EndInflow.data();
        st.implicitMean = this->Params.inScatterRule == RTE_INSCATTER_THICK ? 1 : 0;
        for (std::size_t t = tBegin; t < tEnd; ++t)
        {
          double ch = 0.0, mag = 0.0;
          const int band = static_cast<int>(t % static_cast<std::size_t>(bands));
          const int chunk = static_cast<int>(t / static_cast<std::size_t>(bands));
          const int jBegin = band * bandRows, jEnd = std::min(lat.ny, jBegin + bandRows);
          const int kFirst = lat.kBegin + chunk * chunkLayers;
          const int kLast = std::min(lat.kEnd, kFirst + chunkLayers);
          for (int k = kFirst; k < kLast; ++k)
          {
            for (int j = jBegin; j < jEnd; ++j)
            {
              const std::int64_t base = (static_cast<std::int64_t>(k) * lat.ny + j) * lat.nx;
              for (int d = 0; d < RTE_NUM_DIRS; ++d)
              {
                st.own[d] = cur + d * n + base;
                st.src[d] = this->Src + d * n + base;
                st.dst[d] = next + d * n + base;
              }
              for (int c = 0; c < 3; ++c)
              {
                st.alpha[c] = this->Alpha[c].data() + base;
                st.weight[c] = this->Weight[c].data() + (this->WeightPerPoint ? base : 0);
              }
              st.albedo = this->Albedo.data() + base;
              st.anisotropy = this->Mode == ScatterVarying ? this->Anisotropy.data() + base : nullptr;
              st.rowInflow = 0;
              for (int d = 0; d < RTE_NUM_DIRS; ++d)
              {
                const int qj = j - this->Offset[d][1], qk = k - this->Offset[d][2];
                if (qj < 0 || qj >= lat.ny || qk < 0 || qk >= lat.nz)
                {
                  st.rowInflow |= 1 << d;
                  st.in[d] = this->Zeros.data();
                }
                else
                {
                  st.in[d] = cur + d * n + base - this->Upstream[d];
                }
              }
              float c, m;
              SweepRow(st, this->Mode, wantResidual, lat.nx, &c, &m);
              ch += c;
              mag += m;
            }
          }
          if (wantResidual)
          {
            this->TileChange[t] = ch;
            this->TileMagnitude[t] = mag;
          }
        }
      });
    if (residual)
    {
      residual->change = 0.0;
      residual->magnitude = 0.0;
      for (std::size_t t = 0; t < tileCount; ++t)
      {
        residual->change += this->TileChange[t];
        residual->magnitude += this->TileMagnitude[t];
      }
    }
  }

  std::vector<double> TileChange, TileMagnitude; // the residual's partial sums, per tile

  ThreadPool& Pool;
  RteParams Params;
  std::size_t Points;
  std::size_t Layer;
  // Floats from one direction's block to the next: the points rounded up to whole cache
  // lines and moved off multiples of the 4 KiB set period, so that the 12 streams of a kind do
  // not fall on the same cache sets (a 2^20-point grid would put them all on one).
  static std::size_t DirectionStride(std::size_t points)
  {
    std::size_t stride = (points + 15) / 16 * 16;
    for (;; stride += 16)
    {
      bool apart = true;
      for (std::size_t d = 1; d < RTE_NUM_DIRS && apart; ++d)
      {
        const std::size_t r = (d * stride) % 1024;
        apart = r >= 32 && r <= 1024 - 32;
      }
      if (apart)
        return stride;
    }
  }
  // the 12 directions of `field` into their blocks of `to`, in chunks on the threads
  void Pack(const std::vector<float>& field, float* to)
  {
    constexpr std::size_t kChunk = 65536;
    const std::size_t chunks = (this->Points + kChunk - 1) / kChunk;
    this->Pool.ParallelFor(RTE_NUM_DIRS * chunks, 1, [&](std::size_t begin, std::size_t end, int) {
      for (std::size_t c = begin; c < end; ++c)
      {
        const std::size_t d = c / chunks, p0 = (c % chunks) * kChunk;
        const std::size_t p1 = std::min(this->Points, p0 + kChunk);
        std::copy(field.begin() + d * this->Points + p0, field.begin() + d * this->Points + p1,
                  to + d * this->Stride + p0);
      }
    });
  }
  // The radiance, two buffers of 12 directions between guards of kGuard floats: the
  // x-upstream value of a row's end point is loaded (then replaced by 0) from just outside a
  // direction's block, which for the first and last is outside the buffer.
  static constexpr std::size_t kGuard = 16, kGap = 80, kSourcePad = 48;
  std::size_t Stride;
  std::vector<float> Radiance, SourceStore;
  float* Cur = nullptr;
  float* Nxt = nullptr;
  const float* Src = nullptr;
  const std::vector<float> Extinction, Albedo, Anisotropy;
  const std::vector<float>& PhaseTable;
  std::vector<float> Alpha[3], Weight[3];
  bool WeightPerPoint = true; // Weight[c] per point (thick step), else one row of a constant
  std::int64_t Upstream[RTE_NUM_DIRS];
  float UniformKappa[5];
  int Mode;
  int Offset[RTE_NUM_DIRS][3];
  std::vector<float> Zeros; // the upstream row of an inflow direction
  std::vector<int> EndInflow;
};

// ---------------------------------------------------------------- the backend
class CpuBackend : public Backend
{
public:
  explicit CpuBackend(int threads)
    : Pool(ThreadPool::DefaultThreads(threads))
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
      result.source.Resize(options.directTermOnly ? 0 : n);
      result.mediaRadiance.Resize(options.directTermOnly ? 0 : n);
    }
    catch (const std::bad_alloc&)
    {
      return Status::Error(ErrorCode::OutOfMemory, "InitialApproximation: could not allocate its results on the host (out of memory)");
    }
    RteParams prm = MakeParams(problem, RTE_INSCATTER_MIDPOINT, options.diffusionGuess,
      static_cast<float>(options.rayMarchStep));
    prm.directOnly = options.directTermOnly ? 1 : 0;
    // Propagated: every light's (tau, tauE) over the whole grid first, in the first 80 % of the
    // progress; then the per-point bodies read them instead of marching
    std::vector<float> depths;
    const bool propagated = options.opticalDepth == OpticalDepthMethod::Propagated;
    const double bodyStart = propagated ? 0.8 : 0.0;
    if (propagated)
    {
      Status st = this->PropagatedDepths(problem, marchField, prm.marchStep, depths, progress);
      if (!st)
      {
        return st;
      }
    }
    // layers in batches so that progress is reported and abort is honoured between them
    const int batch = std::max(1, lat.nz / 20);
    for (int k0 = 0; k0 < lat.nz; k0 += batch)
    {
      const int k1 = std::min(lat.nz, k0 + batch);
      this->Pool.ParallelFor(RowCount(lat, k0, k1), 1, [&](std::size_t begin, std::size_t end, int) {
        for (std::size_t row = begin; row < end; ++row)
        {
          const std::int64_t base = (static_cast<std::int64_t>(k0) * lat.ny + static_cast<std::int64_t>(row)) * lat.nx;
          for (int i = 0; i < lat.nx; ++i)
          {
            rteInitialApproximationAt(base + i, prm, problem.extinction.data(),
              problem.albedo.data(), problem.anisotropy.data(), marchField.data(),
              propagated ? depths.data() : nullptr,
              problem.lights.data(), problem.phaseTable.data(), result.directFluence.data(),
              result.opticalDepth.data(), prm.directOnly ? nullptr : result.source.data.data(),
              prm.directOnly ? nullptr : result.mediaRadiance.data.data());
          }
        }
      });
      if (progress && !progress(bodyStart + (1.0 - bodyStart) * static_cast<double>(k1) / lat.nz))
      {
        return Status::Error(ErrorCode::Aborted, "InitialApproximation aborted");
      }
    }
    return Status::Success();
  }

  // (tau, tauE) of every light at every point of the whole grid, propagated outward from each
  // light (RunPropagation), a shell's points in the pool's threads. Light l's values at
  // depths[(l * whole points + q) * 2 + {0, 1}].
  Status PropagatedDepths(const Problem& problem, const std::vector<float>& marchField,
                          float maxStep, std::vector<float>& depths,
                          const ProgressFunction& progress)
  {
    const RteLattice lat = problem.lattice;
    const std::size_t points = static_cast<std::size_t>(lat.nx) * lat.ny * lat.nzGlobal;
    try
    {
      depths.assign(2 * points * problem.lights.size(), 0.0f);
    }
    catch (const std::bad_alloc&)
    {
      return Status::Error(ErrorCode::OutOfMemory, "InitialApproximation: could not allocate the propagated optical depths on the host (out of memory)");
    }
    auto shell = [&](int l, const PropagationOrder& po, std::size_t first, std::size_t count) {
      const RteLight light = problem.lights[l];
      const RteVec3 c = rteVec3(light.x, light.y, light.z);
      float* d = depths.data() + 2 * points * static_cast<std::size_t>(l);
      const std::size_t grain = std::max<std::size_t>(64, count / (4 * this->Pool.Size()) + 1);
      this->Pool.ParallelFor(count, grain, [&](std::size_t begin, std::size_t end, int) {
        for (std::size_t e = first + begin; e < first + end; ++e)
        {
          rtePropagatePointAt(po.order[e], po.whole, c, po.back, maxStep, po.spread,
                              marchField.data(), d);
        }
      });
      return Status::Success();
    };
    return RunPropagation(problem, progress,
                          [](int, const PropagationOrder&) { return Status::Success(); }, shell,
                          [] { return Status::Success(); });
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
      return Status::Error(ErrorCode::OutOfMemory, "FCCIteration: could not allocate the iteration buffers on the host (out of memory)");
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
    const RteParams prm = MakeParams(problem, RTE_INSCATTER_MIDPOINT, true, 0.0f);
    std::vector<float> mediaView(n, 0.0f);
    if (inputs.mediaRadiance)
    {
      const float* rad = inputs.mediaRadiance->data.data();
      this->Pool.ParallelFor(RowCount(lat, 0, lat.nz), 8, [&](std::size_t begin, std::size_t end, int) {
        for (std::size_t row = begin; row < end; ++row)
        {
          const std::int64_t base = static_cast<std::int64_t>(row) * lat.nx;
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
    // batches of rows between progress reports (and abort checks): 1/50 of the image, so that
    // an abort is honoured within a fraction of a second also for a slow, large render (a
    // tenth of 800 x 600 at a fine sample distance took 2 s on a loaded 2-core machine)
    const int batch = std::max(1, camera.height / 50);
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
