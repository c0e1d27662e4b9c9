// Diffusion synthetic acceleration of the FCC iteration (rte/Acceleration.h).
#include "rte/Acceleration.h"

#include "BackendCommon.h"
#include "cpu/ThreadPool.h"

#include <algorithm>
#include <cstddef>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <thread>
#include <type_traits>

namespace rte
{

const char* IterationAccelerationName(IterationAcceleration a)
{
  switch (a)
  {
    case IterationAcceleration::Off:
      return "Off";
    case IterationAcceleration::Synthetic:
      return "Diffusion synthetic";
    case IterationAcceleration::Auto:
      return "Auto";
  }
  return "?";
}

double LatticeDiffusionCoefficient(double alpha, double albedo, double g, double upstreamWeight)
{
  const double beta = upstreamWeight;
  const double s = alpha * albedo;
  const double t = 1.0 - alpha;
  const double oneMinusG = std::max(1.0 - g, 1e-3);
  return (2.0 / 3.0) *
    (0.5 * t + 0.5 * s * beta + (t + s * beta) * (t + s * beta * g) / (std::max(s, 1e-12) * oneMinusG));
}

namespace
{

// The correction's element loops and dot products run on the pool's threads from this many
// points, on one thread below: at 64^3 (262144 points) the threads gave nothing per correction
// on the VM's 2 cores, and with the cores busy with another job the build whose loops were all
// parallel took 0.71-0.89 s of acceleration for 17 corrections against 0.47-0.62 s for the
// serial one (set-up included, 2026-12-22); at 128^3 they saved a fifth (BENCHMARKS.md).
constexpr std::size_t kParallelLoopPoints = std::size_t(1) << 20;

// A symmetric M-matrix A x = sum_j G_ij (x_i - x_j) + m_i x_i in compressed rows: the
// off-diagonal conductances G_ij > 0 and the diagonal sum_j G_ij + m_i.
struct Level
{
  std::size_t n = 0;
  std::vector<std::int64_t> rowStart;
  std::vector<std::int32_t> col;
  std::vector<float> cond;
  std::vector<double> diag;
  // the node's place for the next coarsening: sub-lattice s and coarse-grid cell (I, J, K)
  std::vector<std::int32_t> s, I, J, K;
  int dims[3] = { 0, 0, 0 };
  std::vector<std::int32_t> aggregate; // node -> node of the next level
  std::vector<std::int64_t> memberStart; // the next level's nodes' members (Coarsen)
  std::vector<std::int32_t> members;
  std::vector<double> x, b, r;

  void Apply(ThreadPool& pool, const std::vector<double>& in, std::vector<double>& out) const
  {
    auto rows = [&](std::size_t r0, std::size_t r1, int) {
      for (std::size_t i = r0; i < r1; ++i)
      {
        double v = this->diag[i] * in[i];
        for (std::int64_t e = this->rowStart[i]; e < this->rowStart[i + 1]; ++e)
          v -= this->cond[e] * in[this->col[e]];
        out[i] = v;
      }
    };
    if (this->n < 32768)
      rows(0, this->n, 0);
    else
      pool.ParallelFor(this->n, 8192, rows);
  }
};

// Level 0 on the grid itself: the 12-neighbour operator with the conductance of each lattice
// step stored once, at its lower end (directions 2m and 2m + 1 are opposite: G[m][p] belongs to
// the step from p along direction 2m). Points without the correction are decoupled identity rows.
// Every field of this level is a float array with a zero guard of Guard values on both sides,
// and a conductance is 0 wherever the step leaves the grid, so the loops need no bounds tests
// (and vectorise).
struct Padded
{
  std::vector<float> store;
  float* v = nullptr;
  void Assign(std::size_t n, std::size_t guard, float value = 0.0f)
  {
    this->store.assign(n + 2 * guard, 0.0f);
    this->v = this->store.data() + guard;
    std::fill(this->v, this->v + n, value);
  }
};

struct Stencil
{
  int nx = 0, ny = 0, nz = 0;
  std::size_t n = 0, guard = 0;
  Padded G[RTE_NUM_DIRS / 2];
  Padded diag; // 1 where no correction
  int off[RTE_NUM_DIRS / 2][3];
  std::int64_t step[RTE_NUM_DIRS / 2];
  Padded x, b, r;

  void Apply(ThreadPool& pool, const float* in, float* out) const
  {
    pool.ParallelFor(this->n, 16384, [&](std::size_t b0, std::size_t b1, int) {
      const float* d = this->diag.v;
      for (std::size_t p = b0; p < b1; ++p)
        out[p] = d[p] * in[p];
      for (int m = 0; m < RTE_NUM_DIRS / 2; ++m)
      {
        // signed indices: p - s and p + s may lie in the guard before the grid (in[-guard..])
        const float* g = this->G[m].v;
        const std::ptrdiff_t s = this->step[m];
        const std::ptrdiff_t e = static_cast<std::ptrdiff_t>(b1);
        for (std::ptrdiff_t p = static_cast<std::ptrdiff_t>(b0); p < e; ++p)
          out[p] -= g[p] * in[p + s] + g[p - s] * in[p - s];
      }
    });
  }
};

// The members of each aggregate in increasing index order (a counting sort of `aggregate`;
// entries < 0 belong to none).
void GroupMembers(const std::vector<std::int32_t>& aggregate, std::size_t aggregates,
                  std::vector<std::int64_t>& start, std::vector<std::int32_t>& members)
{
  start.assign(aggregates + 1, 0);
  for (const std::int32_t a : aggregate)
    if (a >= 0)
      ++start[static_cast<std::size_t>(a) + 1];
  for (std::size_t a = 0; a < aggregates; ++a)
    start[a + 1] += start[a];
  members.resize(static_cast<std::size_t>(start[aggregates]));
  std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < aggregate.size(); ++i)
    if (aggregate[i] >= 0)
      members[static_cast<std::size_t>(fill[aggregate[i]]++)] = static_cast<std::int32_t>(i);
}

// One coarse row under construction: the sums of the conductances towards each neighbouring
// aggregate. A neighbour of aggregate (s, I, J, K) lies in a cell at most one away in each of I,
// J, K (the lattice's steps move one cell, and so do the coarse levels' edges), so its sum has a
// slot in a table of 27 x 2, ordered (K, J, I, s) as the aggregates' numbers are where every
// point takes part; a neighbour outside that range (none in practice) goes to a list.
struct RowBuilder
{
  const Level* c = nullptr;
  std::int32_t I0 = 0, J0 = 0, K0 = 0;
  std::int32_t id[54];
  double sum[54];
  std::vector<std::pair<std::int32_t, double>> entries; // the row, by Finish
  std::vector<std::pair<std::int32_t, double>> other;

  void Begin(const Level& level, std::size_t a)
  {
    this->c = &level;
    this->I0 = level.I[a];
    this->J0 = level.J[a];
    this->K0 = level.K[a];
    std::fill(this->id, this->id + 54, -1);
    this->other.clear();
  }
  // b's place: sub-lattice sb, coarse cell (Ib, Jb, Kb)
  void AddAt(std::int32_t b, int sb, int Ib, int Jb, int Kb, double v)
  {
    const int di = Ib - this->I0 + 1, dj = Jb - this->J0 + 1, dk = Kb - this->K0 + 1;
    if (di >= 0 && di < 3 && dj >= 0 && dj < 3 && dk >= 0 && dk < 3 && sb >= 0 && sb < 2)
    {
      const int slot = ((dk * 3 + dj) * 3 + di) * 2 + sb;
      if (this->id[slot] < 0)
      {
        this->id[slot] = b;
        this->sum[slot] = v;
      }
      else
        this->sum[slot] += v;
      return;
    }
    auto it = std::find_if(this->other.begin(), this->other.end(),
                           [b](const std::pair<std::int32_t, double>& x) { return x.first == b; });
    if (it == this->other.end())
      this->other.emplace_back(b, v);
    else
      it->second += v;
  }
  void Add(std::int32_t b, double v)
  {
    this->AddAt(b, this->c->s[b], this->c->I[b], this->c->J[b], this->c->K[b], v);
  }
  // the row in increasing neighbour order (each sum as it was added up: the order of the adds)
  void Finish()
  {
    this->entries.clear();
    for (int slot = 0; slot < 54; ++slot)
      if (this->id[slot] >= 0)
        this->entries.emplace_back(this->id[slot], this->sum[slot]);
    this->entries.insert(this->entries.end(), this->other.begin(), this->other.end());
    if (!std::is_sorted(this->entries.begin(), this->entries.end()))
      std::sort(this->entries.begin(), this->entries.end());
  }
};

// c's compressed rows: rowOf(a, row) adds aggregate a's off-diagonal conductances to `row` and
// returns its absorption. In parallel over the aggregates, each row summed in its members' order
// and the rows joined in aggregate order: the same bits on any number of threads.
template <class RowOf>
void BuildRows(ThreadPool& pool, Level& c, const RowOf& rowOf)
{
  const std::size_t grain = 2048;
  const std::size_t chunks = (c.n + grain - 1) / grain;
  std::vector<std::vector<std::int32_t>> cols(chunks);
  std::vector<std::vector<float>> conds(chunks);
  std::vector<RowBuilder> builders(static_cast<std::size_t>(std::max(1, pool.Size())));
  c.rowStart.assign(c.n + 1, 0);
  c.diag.assign(c.n, 0.0);
  pool.ParallelFor(c.n, grain, [&](std::size_t a0, std::size_t a1, int worker) {
    RowBuilder& row = builders[static_cast<std::size_t>(worker)];
    std::vector<std::int32_t>& col = cols[a0 / grain];
    std::vector<float>& cond = conds[a0 / grain];
    for (std::size_t a = a0; a < a1; ++a)
    {
      row.Begin(c, a);
      const double absorption = rowOf(a, row);
      row.Finish();
      double sumC = 0.0;
      for (const auto& v : row.entries)
      {
        col.push_back(v.first);
        cond.push_back(static_cast<float>(v.second));
        sumC += static_cast<float>(v.second);
      }
      c.rowStart[a + 1] = static_cast<std::int64_t>(row.entries.size());
      c.diag[a] = sumC + std::max(absorption, 0.0);
    }
  });
  for (std::size_t a = 0; a < c.n; ++a)
    c.rowStart[a + 1] += c.rowStart[a];
  c.col.reserve(static_cast<std::size_t>(c.rowStart[c.n]));
  c.cond.reserve(static_cast<std::size_t>(c.rowStart[c.n]));
  for (std::size_t k = 0; k < chunks; ++k)
  {
    c.col.insert(c.col.end(), cols[k].begin(), cols[k].end());
    c.cond.insert(c.cond.end(), conds[k].begin(), conds[k].end());
  }
}

// Aggregate 2 x 2 x 2 cells of each sub-lattice into one coarse node; a coarse conductance is
// half the sum of the fine ones between the two aggregates (as the diffusion solve's multigrid
// does, rte/Diffusion.h), a coarse node keeps the sum of its fine nodes' absorption. Sets f's
// aggregate map and member lists.
Level Coarsen(ThreadPool& pool, Level& f)
{
  Level c;
  c.dims[0] = (f.dims[0] + 1) / 2;
  c.dims[1] = (f.dims[1] + 1) / 2;
  c.dims[2] = (f.dims[2] + 1) / 2;
  const std::size_t cells = static_cast<std::size_t>(c.dims[0]) * c.dims[1] * c.dims[2];
  std::vector<std::int32_t> id(2 * cells, -1);
  f.aggregate.assign(f.n, -1);
  for (std::size_t i = 0; i < f.n; ++i)
  {
    const std::size_t key =
      ((static_cast<std::size_t>(f.s[i]) * c.dims[2] + f.K[i] / 2) * c.dims[1] + f.J[i] / 2) * c.dims[0] +
      f.I[i] / 2;
    if (id[key] < 0)
    {
      id[key] = static_cast<std::int32_t>(c.n++);
      c.s.push_back(f.s[i]);
      c.I.push_back(f.I[i] / 2);
      c.J.push_back(f.J[i] / 2);
      c.K.push_back(f.K[i] / 2);
    }
    f.aggregate[i] = id[key];
  }
  GroupMembers(f.aggregate, c.n, f.memberStart, f.members);
  BuildRows(pool, c, [&](std::size_t a, RowBuilder& row) {
    double absorption = 0.0;
    for (std::int64_t m = f.memberStart[a]; m < f.memberStart[a + 1]; ++m)
    {
      const std::int32_t i = f.members[static_cast<std::size_t>(m)];
      double sumG = 0.0;
      for (std::int64_t e = f.rowStart[i]; e < f.rowStart[i + 1]; ++e)
      {
        sumG += f.cond[e];
        const std::int32_t b = f.aggregate[f.col[e]];
        if (b != static_cast<std::int32_t>(a))
          row.Add(b, 0.5 * f.cond[e]);
      }
      absorption += f.diag[i] - sumG;
    }
    return absorption;
  });
  return c;
}


// The first coarse level from the stencil: 2 x 2 x 2 cells of each sub-lattice per node. Sets
// the grid's aggregate map and member lists.
Level CoarsenStencil(ThreadPool& pool, const Stencil& f, const std::vector<std::uint8_t>& active,
                     std::vector<std::int32_t>& aggregate, std::vector<std::int64_t>& memberStart,
                     std::vector<std::int32_t>& members)
{
  Level c;
  c.dims[0] = (f.nx + 1) / 2;
  c.dims[1] = (f.ny + 1) / 2;
  c.dims[2] = (f.nz + 1) / 2;
  const std::size_t cells = static_cast<std::size_t>(c.dims[0]) * c.dims[1] * c.dims[2];
  std::vector<std::int32_t> id(2 * cells, -1);
  aggregate.assign(f.n, -1);
  for (int k = 0; k < f.nz; ++k)
    for (int j = 0; j < f.ny; ++j)
      for (int i = 0; i < f.nx; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * f.ny + j) * f.nx + i;
        if (!active[p])
          continue;
        const int sub = (i + j + k) & 1;
        const std::size_t key =
          ((static_cast<std::size_t>(sub) * c.dims[2] + k / 2) * c.dims[1] + j / 2) * c.dims[0] + i / 2;
        if (id[key] < 0)
        {
          id[key] = static_cast<std::int32_t>(c.n++);
          c.s.push_back(sub);
          c.I.push_back(i / 2);
          c.J.push_back(j / 2);
          c.K.push_back(k / 2);
        }
        aggregate[p] = id[key];
      }
  // the coarse rows, one aggregate at a time from its members
  GroupMembers(aggregate, c.n, memberStart, members);
  const std::size_t layer = static_cast<std::size_t>(f.nx) * f.ny;
  BuildRows(pool, c, [&](std::size_t a, RowBuilder& row) {
    double absorption = 0.0;
    for (std::int64_t mIndex = memberStart[a]; mIndex < memberStart[a + 1]; ++mIndex)
    {
      const std::size_t p = static_cast<std::size_t>(members[static_cast<std::size_t>(mIndex)]);
      const int i = static_cast<int>(p % f.nx), j = static_cast<int>((p / f.nx) % f.ny),
                k = static_cast<int>(p / layer);
      double sumG = 0.0;
      for (int m = 0; m < RTE_NUM_DIRS / 2; ++m)
        for (int side = 0; side < 2; ++side)
        {
          const int sg = side ? -1 : 1;
          // a step that leaves the grid has G = 0 (BuildFineStencil), and the guard of G is 0
          // too, so G > 0 means that the neighbour q exists
          const std::ptrdiff_t q = side ? static_cast<std::ptrdiff_t>(p) - f.step[m]
                                        : static_cast<std::ptrdiff_t>(p) + f.step[m];
          const double G = side ? f.G[m].v[q] : f.G[m].v[p];
          if (!(G > 0.0))
            continue;
          sumG += G;
          const std::int32_t b = aggregate[static_cast<std::size_t>(q)];
          if (b == static_cast<std::int32_t>(a) || b < 0)
            continue;
          const int qi = i + sg * f.off[m][0], qj = j + sg * f.off[m][1], qk = k + sg * f.off[m][2];
          row.AddAt(b, (qi + qj + qk) & 1, qi / 2, qj / 2, qk / 2, 0.5 * G);
        }
      absorption += f.diag.v[p] - sumG;
    }
    return absorption;
  });
  return c;
}

void Smooth(ThreadPool& pool, Stencil& L, int sweeps)
{
  const float omega = 0.7f;
  for (int s = 0; s < sweeps; ++s)
  {
    L.Apply(pool, L.x.v, L.r.v);
    float* x = L.x.v;
    const float* b = L.b.v;
    const float* r = L.r.v;
    const float* d = L.diag.v;
    pool.ParallelFor(L.n, 16384, [&](std::size_t b0, std::size_t b1, int) {
      for (std::size_t i = b0; i < b1; ++i)
        x[i] += omega * (b[i] - r[i]) / d[i];
    });
  }
}

void Smooth(ThreadPool& pool, const Level& L, std::vector<double>& x, const std::vector<double>& b,
            std::vector<double>& r, int sweeps)
{
  const double omega = 0.7;
  for (int s = 0; s < sweeps; ++s)
  {
    L.Apply(pool, x, r);
    auto update = [&](std::size_t i0, std::size_t i1, int) {
      for (std::size_t i = i0; i < i1; ++i)
        x[i] += omega * (b[i] - r[i]) / L.diag[i];
    };
    if (L.n < kParallelLoopPoints)
      update(0, L.n, 0);
    else
      pool.ParallelFor(L.n, 8192, update);
  }
}

} // namespace

struct SyntheticAcceleration::Impl
{
  std::unique_ptr<ThreadPool> Pool;
  std::size_t Points = 0;
  std::size_t MediumPoints = 0;
  std::size_t Slow = 0; // active points with alpha (1 - a) <= kSyntheticMaxAbsorptionOpacity
  std::size_t Active = 0;
  std::vector<std::uint8_t> IsActive;
  Stencil Fine;
  std::vector<std::int32_t> FineAggregate;
  std::vector<std::int64_t> FineMemberStart; // the grid points of each node of Levels[0]
  std::vector<std::int32_t> FineMembers;
  Padded WorkX, WorkR, WorkZ, WorkD, WorkAd; // Correct's vectors (guards zero)
  std::vector<Level> Levels; // coarse levels 1, 2, ...
  std::vector<double> Cholesky; // of the coarsest level, row-major lower triangle
  std::size_t CoarsestSize = 0;
  double Setup = 0.0;
  int FineSweeps = 1;   // damped Jacobi sweeps before and after the coarse correction
  int CoarseSweeps = 1;
  std::unique_ptr<SyntheticOperator> DeviceOp; // DeviceOperator's flat copy, built on demand

  // per point: the lattice's diffusion coefficient D and absorption sigma, and whether the
  // correction applies there (IsActive, with the counts Active, Slow and MediumPoints)
  void ClassifyPoints(const Problem& problem, InScatterQuadrature quadrature,
                      std::vector<double>& D, std::vector<double>& sigma)
  {
    const RteLattice& lat = problem.lattice;
    const std::size_t n = this->Points;
    const int rule = InScatterRule(quadrature);
    float stepLength[3];
    rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
    D.assign(n, 0.0);
    sigma.assign(n, 0.0);
    this->IsActive.assign(n, 0);
    // in parallel over chunks of points; the counts per chunk, added in chunk order
    const std::size_t grain = 16384;
    const std::size_t chunks = (n + grain - 1) / grain;
    std::vector<std::size_t> medium(chunks, 0), active(chunks, 0), slow(chunks, 0);
    this->Pool->ParallelFor(n, grain, [&](std::size_t p0, std::size_t p1, int) {
      const std::size_t chunk = p0 / grain;
      // the last point's inputs and outcome: a run of equal values (a homogeneous region) costs
      // one evaluation
      float lastSt = -1.0f, lastAlbedo = -1.0f, lastG = -2.0f;
      double lastD = 0.0, lastSigma = 0.0;
      bool lastActive = false;
      for (std::size_t p = p0; p < p1; ++p)
      {
        const float st = problem.extinction[p];
        if (st > 0.0f)
          ++medium[chunk];
        const float albedoIn = problem.albedo[p];
        const float gIn = problem.isotropic ? 0.0f
          : (problem.uniformAnisotropy ? problem.anisotropy[0] : problem.anisotropy[p]);
        if (st == lastSt && albedoIn == lastAlbedo && gIn == lastG)
        {
          if (lastActive)
          {
            D[p] = lastD;
            sigma[p] = lastSigma;
            this->IsActive[p] = 1;
            ++active[chunk];
            if (lastSigma <= kSyntheticMaxAbsorptionOpacity)
              ++slow[chunk];
          }
          continue;
        }
        lastSt = st;
        lastAlbedo = albedoIn;
        lastG = gIn;
        lastActive = false;
        float alpha3[3];
        rtePlaneOpacities(st, stepLength, alpha3);
        const double alpha = (alpha3[0] + alpha3[1] + alpha3[2]) / 3.0;
        const double albedo = problem.albedo[p];
        const double g = problem.isotropic ? 0.0
          : (problem.uniformAnisotropy ? problem.anisotropy[0] : problem.anisotropy[p]);
        if (!(alpha * albedo * (1.0 - g) >= kSyntheticMinScatteringOpacity))
          continue;
        // the stable range of anisotropy (Acceleration.h: backward scattering never, forward
        // scattering not in conservative media)
        if (g < -kSyntheticMaxAnisotropy ||
          (g > kSyntheticMaxAnisotropy && !(alpha * (1.0 - albedo) >= kSyntheticMinAbsorptionForward)))
          continue;
        float weight3[3];
        rteInScatterWeights(rule, alpha3, weight3);
        const double weight = (weight3[0] + weight3[1] + weight3[2]) / 3.0;
        D[p] = LatticeDiffusionCoefficient(alpha, albedo, g, weight);
        sigma[p] = alpha * (1.0 - albedo);
        if (rule == RTE_INSCATTER_THICK)
        {
          // ThickStep's sweep solves the isotropic self-coupling at each point
          // (rteImplicitMeanStep): on the smooth isotropic modes its change is the Jacobi sweep's
          // divided by f = 1 - a (1 - mean w) alpha, so its operator is A / f (exact where f is
          // locally constant, which keeps A symmetric)
          const double f = 1.0 - albedo * (1.0 - weight) * alpha;
          if (f > 0.0)
          {
            D[p] /= f;
            sigma[p] /= f;
          }
        }
        this->IsActive[p] = 1;
        lastActive = true;
        lastD = D[p];
        lastSigma = sigma[p];
        ++active[chunk];
        if (sigma[p] <= kSyntheticMaxAbsorptionOpacity)
          ++slow[chunk];
      }
    });
    for (std::size_t c = 0; c < chunks; ++c)
    {
      this->MediumPoints += medium[c];
      this->Active += active[c];
      this->Slow += slow[c];
    }
  }

  void BuildFineStencil(const RteLattice& lat, const std::vector<double>& D,
                        const std::vector<double>& sigma)
  {
    // the grid level: -(1/4) sum_e D_h (c(p + s_e) - c(p)) + sigma c(p), with the harmonic mean of
    // D on each lattice step; a neighbour outside the grid or without the correction holds c = 0
    // (its conductance goes to the diagonal)
    Stencil& F = this->Fine;
    const std::size_t n = this->Points;
    F.nx = lat.nx;
    F.ny = lat.ny;
    F.nz = lat.nz;
    F.n = n;
    for (int m = 0; m < RTE_NUM_DIRS / 2; ++m)
    {
      rteDirectionOffset(2 * m, &F.off[m][0], &F.off[m][1], &F.off[m][2]);
      F.step[m] = F.off[m][0] + static_cast<std::int64_t>(F.off[m][1]) * lat.nx +
        static_cast<std::int64_t>(F.off[m][2]) * lat.nx * lat.ny;
    }
    F.guard = static_cast<std::size_t>(lat.nx) * lat.ny + lat.nx + 1;
    for (int m = 0; m < RTE_NUM_DIRS / 2; ++m)
      F.G[m].Assign(n, F.guard);
    F.diag.Assign(n, F.guard, 1.0f);
    // layer by layer in parallel: each point writes only its own diagonal and lower-end steps
    this->Pool->ParallelFor(static_cast<std::size_t>(lat.nz), 1, [&](std::size_t k0, std::size_t k1, int) {
      for (int k = static_cast<int>(k0); k < static_cast<int>(k1); ++k)
        for (int j = 0; j < lat.ny; ++j)
          for (int i = 0; i < lat.nx; ++i)
          {
            const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
            if (!this->IsActive[p])
              continue;
            double diag = sigma[p];
            for (int m = 0; m < RTE_NUM_DIRS / 2; ++m)
              for (int side = 0; side < 2; ++side)
              {
                const int sg = side ? -1 : 1;
                const int qi = i + sg * F.off[m][0], qj = j + sg * F.off[m][1], qk = k + sg * F.off[m][2];
                double G = 0.25 * D[p];
                if (qi >= 0 && qi < lat.nx && qj >= 0 && qj < lat.ny && qk >= 0 && qk < lat.nz)
                {
                  const std::size_t q = side ? p - F.step[m] : p + F.step[m];
                  if (this->IsActive[q])
                  {
                    G = 0.25 * 2.0 * D[p] * D[q] / (D[p] + D[q]);
                    if (!side)
                      F.G[m].v[p] = static_cast<float>(G);
                  }
                }
                diag += G;
              }
            F.diag.v[p] = static_cast<float>(diag);
          }
    });
    F.x.Assign(n, F.guard);
    F.b.Assign(n, F.guard);
    F.r.Assign(n, F.guard);
  }

  Status BuildCoarseLevels()
  {
    // coarse levels down to a dense solve of at most 256 nodes (its Cholesky factor: 6e6 flops)
    if (this->Active > 256)
    {
      this->Levels.push_back(CoarsenStencil(*this->Pool, this->Fine, this->IsActive, this->FineAggregate,
                                            this->FineMemberStart, this->FineMembers));
      while (this->Levels.back().n > 256)
      {
        Level& f = this->Levels.back();
        const std::size_t before = f.n;
        Level c = Coarsen(*this->Pool, f);
        if (c.n >= before)
          break;
        this->Levels.push_back(std::move(c));
      }
      if (this->Levels.back().n > 4096)
      {
        return Status::Error(ErrorCode::InvalidState,
          "the synthetic acceleration's coarsest level has " + std::to_string(this->Levels.back().n) +
            " nodes (at most 4096)");
      }
      for (Level& l : this->Levels)
      {
        l.x.assign(l.n, 0.0);
        l.b.assign(l.n, 0.0);
        l.r.assign(l.n, 0.0);
        l.s.clear();
        l.I.clear();
        l.J.clear();
        l.K.clear();
      }
      this->Factor(this->Levels.back());
    }
    return Status::Success();
  }

  void Factor(const Level& c)
  {
    const std::size_t n = c.n;
    this->CoarsestSize = n;
    this->Cholesky.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i)
    {
      this->Cholesky[i * n + i] = c.diag[i];
      for (std::int64_t e = c.rowStart[i]; e < c.rowStart[i + 1]; ++e)
        this->Cholesky[i * n + c.col[e]] = -c.cond[e];
    }
    for (std::size_t j = 0; j < n; ++j)
    {
      double v = this->Cholesky[j * n + j];
      for (std::size_t k = 0; k < j; ++k)
        v -= this->Cholesky[j * n + k] * this->Cholesky[j * n + k];
      const double d = std::sqrt(std::max(v, 1e-300));
      this->Cholesky[j * n + j] = d;
      for (std::size_t r = j + 1; r < n; ++r)
      {
        double w = this->Cholesky[r * n + j];
        for (std::size_t k = 0; k < j; ++k)
          w -= this->Cholesky[r * n + k] * this->Cholesky[j * n + k];
        this->Cholesky[r * n + j] = w / d;
      }
    }
  }

  void SolveCoarsest(std::vector<double>& x, const std::vector<double>& b) const
  {
    const std::size_t n = this->CoarsestSize;
    for (std::size_t r = 0; r < n; ++r)
    {
      double v = b[r];
      for (std::size_t k = 0; k < r; ++k)
        v -= this->Cholesky[r * n + k] * x[k];
      x[r] = v / this->Cholesky[r * n + r];
    }
    for (std::size_t r = n; r-- > 0;)
    {
      double v = x[r];
      for (std::size_t k = r + 1; k < n; ++k)
        v -= this->Cholesky[k * n + r] * x[k];
      x[r] = v / this->Cholesky[r * n + r];
    }
  }

  // one symmetric V-cycle on coarse level l (index into Levels): Levels[l].x = M^-1 Levels[l].b
  void CycleCoarse(std::size_t l)
  {
    Level& L = this->Levels[l];
    std::fill(L.x.begin(), L.x.end(), 0.0);
    if (l + 1 == this->Levels.size())
    {
      this->SolveCoarsest(L.x, L.b);
      return;
    }
    Smooth(*this->Pool, L, L.x, L.b, L.r, this->CoarseSweeps);
    L.Apply(*this->Pool, L.x, L.r);
    Level& C = this->Levels[l + 1];
    // restriction: each coarse node sums its members in index order (as a loop over i would)
    this->ForRange(C.n, 4096, [&](std::size_t a0, std::size_t a1) {
      for (std::size_t a = a0; a < a1; ++a)
      {
        double v = 0.0;
        for (std::int64_t m = L.memberStart[a]; m < L.memberStart[a + 1]; ++m)
        {
          const std::size_t i = static_cast<std::size_t>(L.members[static_cast<std::size_t>(m)]);
          v += L.b[i] - L.r[i];
        }
        C.b[a] = v;
      }
    });
    this->CycleCoarse(l + 1);
    this->ForRange(L.n, 8192, [&](std::size_t i0, std::size_t i1) {
      for (std::size_t i = i0; i < i1; ++i)
        L.x[i] += C.x[L.aggregate[i]];
    });
    Smooth(*this->Pool, L, L.x, L.b, L.r, this->CoarseSweeps);
  }

  // the V-cycle from the grid level: out = M^-1 in
  void Cycle(const float* in, float* out)
  {
    Stencil& F = this->Fine;
    std::copy(in, in + F.n, F.b.v);
    std::fill(F.x.v, F.x.v + F.n, 0.0f);
    if (this->Levels.empty())
    {
      Smooth(*this->Pool, F, 4);
      std::copy(F.x.v, F.x.v + F.n, out);
      return;
    }
    Smooth(*this->Pool, F, this->FineSweeps);
    F.Apply(*this->Pool, F.x.v, F.r.v);
    Level& C = this->Levels[0];
    this->ForRange(C.n, 4096, [&](std::size_t a0, std::size_t a1) {
      for (std::size_t a = a0; a < a1; ++a)
      {
        double v = 0.0;
        for (std::int64_t m = this->FineMemberStart[a]; m < this->FineMemberStart[a + 1]; ++m)
        {
          const std::size_t p = static_cast<std::size_t>(this->FineMembers[static_cast<std::size_t>(m)]);
          v += F.b.v[p] - F.r.v[p];
        }
        C.b[a] = v;
      }
    });
    this->CycleCoarse(0);
    const std::int32_t* agg = this->FineAggregate.data();
    this->ForRange(F.n, 16384, [&](std::size_t p0, std::size_t p1) {
      for (std::size_t p = p0; p < p1; ++p)
        if (agg[p] >= 0)
          F.x.v[p] += static_cast<float>(C.x[agg[p]]);
    });
    Smooth(*this->Pool, F, this->FineSweeps);
    std::copy(F.x.v, F.x.v + F.n, out);
  }

  // fn(begin, end) over [0, n) in chunks of `grain`, on the pool's threads from
  // kParallelLoopPoints indices
  template <class Fn>
  void ForRange(std::size_t n, std::size_t grain, const Fn& fn)
  {
    if (n < kParallelLoopPoints)
      fn(0, n);
    else
      this->Pool->ParallelFor(n, grain, [&](std::size_t b0, std::size_t b1, int) { fn(b0, b1); });
  }

  // sum_i a[i] b[i] in double: per chunk of kDotGrain, then in chunk order (the same bits on
  // any number of threads)
  static constexpr std::size_t kDotGrain = 16384;
  double Dot(const float* a, const float* b, std::size_t n)
  {
    const std::size_t chunks = (n + kDotGrain - 1) / kDotGrain;
    this->DotParts.assign(chunks, 0.0);
    auto part = [&](std::size_t b0, std::size_t b1, int) {
      double s = 0.0;
      for (std::size_t i = b0; i < b1; ++i)
        s += static_cast<double>(a[i]) * b[i];
      this->DotParts[b0 / kDotGrain] = s;
    };
    // the same chunks whether on one thread or many: the same bits
    if (n < kParallelLoopPoints)
      for (std::size_t b0 = 0; b0 < n; b0 += kDotGrain)
        part(b0, std::min(n, b0 + kDotGrain), 0);
    else
      this->Pool->ParallelFor(n, kDotGrain, part);
    double s = 0.0;
    for (const double v : this->DotParts)
      s += v;
    return s;
  }
  std::vector<double> DotParts;

};

SyntheticAcceleration::SyntheticAcceleration()
  : P(new Impl)
{
}

SyntheticAcceleration::~SyntheticAcceleration() = default;

std::size_t SyntheticAcceleration::ActivePoints() const
{
  return this->P->Active;
}

double SyntheticAcceleration::ActiveFraction() const
{
  return this->P->MediumPoints > 0
    ? static_cast<double>(this->P->Active) / static_cast<double>(this->P->MediumPoints)
    : 0.0;
}

double SyntheticAcceleration::SlowFraction() const
{
  return this->P->MediumPoints > 0
    ? static_cast<double>(this->P->Slow) / static_cast<double>(this->P->MediumPoints)
    : 0.0;
}

std::size_t SyntheticAcceleration::Points() const
{
  return this->P->Points;
}

double SyntheticAcceleration::SetupSeconds() const
{
  return this->P->Setup;
}

Status SyntheticAcceleration::Create(const Problem& problem, InScatterQuadrature quadrature,
                                     int threads, std::unique_ptr<SyntheticAcceleration>& out)
{
  const auto t0 = std::chrono::steady_clock::now();
  if (!StoresWholeGrid(problem))
  {
    return Status::Error(ErrorCode::InvalidState,
      "the synthetic acceleration needs the whole grid (stored layers " +
        std::to_string(problem.lattice.nz) + " of " + std::to_string(problem.grid.dims[2]) + ")");
  }
  const std::size_t n = problem.StoredPoints();
  if (n > static_cast<std::size_t>(INT32_MAX))
  {
    return Status::Error(ErrorCode::InvalidProperty,
      "the synthetic acceleration indexes at most 2^31 points; the grid has " + std::to_string(n));
  }
  std::unique_ptr<SyntheticAcceleration> a(new SyntheticAcceleration);
  Impl& I = *a->P;
  I.Pool.reset(new ThreadPool(ThreadPool::DefaultThreads(threads)));
  I.Points = n;
  a->MaxIterations = n > kSyntheticLargeGridPoints ? 3 : 1;
  std::vector<double> D, sigma;
  I.ClassifyPoints(problem, quadrature, D, sigma);
  I.BuildFineStencil(problem.lattice, D, sigma);
  const Status status = I.BuildCoarseLevels();
  if (!status)
    return status;
  I.Setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out = std::move(a);
  return Status::Success();
}

Status SyntheticAcceleration::Correct(const std::vector<double>& meanChange,
                                      std::vector<float>& correction, int* iterations)
{
  Impl& I = *this->P;
  if (meanChange.size() != I.Points)
  {
    return Status::Error(ErrorCode::InvalidState, "synthetic acceleration: " +
      std::to_string(meanChange.size()) + " values for " + std::to_string(I.Points) + " points");
  }
  correction.assign(I.Points, 0.0f);
  if (iterations)
    *iterations = 0;
  if (I.Active == 0)
    return Status::Success();
  const std::size_t n = I.Points;
  // the work vectors persist between corrections (their guards stay zero: nothing writes there)
  if (I.WorkX.store.size() != n + 2 * I.Fine.guard)
  {
    I.WorkX.Assign(n, I.Fine.guard);
    I.WorkR.Assign(n, I.Fine.guard);
    I.WorkZ.Assign(n, I.Fine.guard);
    I.WorkD.Assign(n, I.Fine.guard);
    I.WorkAd.Assign(n, I.Fine.guard);
  }
  float* x = I.WorkX.v;
  float* r = I.WorkR.v;
  float* z = I.WorkZ.v;
  float* d = I.WorkD.v;
  float* Ad = I.WorkAd.v;
  const std::uint8_t* active = I.IsActive.data();
  const double* change = meanChange.data();
  I.ForRange(n, 16384, [&](std::size_t p0, std::size_t p1) {
    for (std::size_t p = p0; p < p1; ++p)
    {
      x[p] = 0.0f;
      r[p] = active[p] ? static_cast<float>(change[p]) : 0.0f;
    }
  });
  const double bNorm = std::sqrt(I.Dot(r, r, n));
  if (!std::isfinite(bNorm))
  {
    return Status::Error(ErrorCode::InvalidState,
      "synthetic acceleration: the sweep's change is not finite");
  }
  if (!(bNorm > 0.0))
    return Status::Success();
  // conjugate gradients preconditioned by the V-cycle, to a loose tolerance: the next sweep
  // corrects what the correction leaves
  const int maxIt = this->MaxIterations;
  I.Cycle(r, z);
  std::copy(z, z + n, d);
  double rz = I.Dot(r, z, n);
  int it = 0;
  for (; it < maxIt; ++it)
  {
    I.Fine.Apply(*I.Pool, d, Ad);
    const float alpha = static_cast<float>(rz / I.Dot(d, Ad, n));
    I.ForRange(n, 16384, [&](std::size_t p0, std::size_t p1) {
      for (std::size_t i = p0; i < p1; ++i)
      {
        x[i] += alpha * d[i];
        r[i] -= alpha * Ad[i];
      }
    });
    if (it + 1 == maxIt || std::sqrt(I.Dot(r, r, n)) <= this->Tolerance * bNorm)
    {
      ++it;
      break;
    }
    I.Cycle(r, z);
    const double rzNew = I.Dot(r, z, n);
    const float beta = static_cast<float>(rzNew / rz);
    rz = rzNew;
    I.ForRange(n, 16384, [&](std::size_t p0, std::size_t p1) {
      for (std::size_t i = p0; i < p1; ++i)
        d[i] = z[i] + beta * d[i];
    });
  }
  if (iterations)
    *iterations = it;
  // c = A^-1 r - r
  float* out = correction.data();
  I.ForRange(n, 16384, [&](std::size_t p0, std::size_t p1) {
    for (std::size_t p = p0; p < p1; ++p)
      if (active[p])
        out[p] = static_cast<float>(x[p] - change[p]);
  });
  return Status::Success();
}

} // namespace rte

namespace rte
{

std::size_t SyntheticOperator::DeviceBytes() const
{
  const std::size_t n = static_cast<std::size_t>(this->stencil.n);
  // the operator (6 conductances, diagonal, the active map) and 9 grid vectors
  std::size_t bytes = n * 4 * (RTE_SYN_STEPS + 2) + n * 4 * 9 + n * 4 /* before */;
  for (const Coarse& c : this->levels)
    bytes += 4 * (c.rowStart.size() + c.col.size() + c.cond.size() + c.diag.size() +
      c.memberStart.size() + c.members.size() + c.parentAggregate.size() + 3 * c.n);
  return bytes + 4 * this->coarsestInverse.size();
}

Status SyntheticAcceleration::DeviceOperator(const SyntheticOperator*& out)
{
  Impl& I = *this->P;
  out = nullptr;
  if (!I.DeviceOp)
  {
    std::unique_ptr<SyntheticOperator> op(new SyntheticOperator);
    const Stencil& F = I.Fine;
    const std::size_t n = F.n;
    op->stencil.n = static_cast<RteIndex>(n);
    for (int m = 0; m < RTE_SYN_STEPS; ++m)
      op->stencil.step[m] = F.step[m];
    op->G.resize(RTE_SYN_STEPS * n);
    for (int m = 0; m < RTE_SYN_STEPS; ++m)
      std::copy(F.G[m].v, F.G[m].v + n, op->G.begin() + m * n);
    op->diag.assign(F.diag.v, F.diag.v + n);
    op->active.assign(n, -1);
    for (std::size_t p = 0; p < n; ++p)
      if (I.IsActive[p])
        op->active[p] = I.Levels.empty() ? 0 : I.FineAggregate[p];
    op->fineSweeps = I.FineSweeps;
    op->coarseSweeps = I.CoarseSweeps;
    if (!I.Levels.empty() && I.CoarsestSize > kSyntheticMaxDenseCoarsest)
    {
      return Status::Error(ErrorCode::InvalidState,
        "the synthetic acceleration's coarsest level has " + std::to_string(I.CoarsestSize) +
          " nodes: more than the " + std::to_string(kSyntheticMaxDenseCoarsest) +
          " a device-side correction inverts");
    }
    for (std::size_t l = 0; l < I.Levels.size(); ++l)
    {
      const Level& L = I.Levels[l];
      SyntheticOperator::Coarse c;
      c.n = L.n;
      c.rowStart.assign(L.rowStart.begin(), L.rowStart.end());
      c.col.assign(L.col.begin(), L.col.end());
      c.cond = L.cond;
      c.diag.assign(L.diag.begin(), L.diag.end());
      // the map from the level above
      const std::size_t fineN = l == 0 ? n : I.Levels[l - 1].n;
      c.parentAggregate.resize(fineN);
      for (std::size_t i = 0; i < fineN; ++i)
        c.parentAggregate[i] = l == 0 ? (I.IsActive[i] ? I.FineAggregate[i] : -1)
                                      : I.Levels[l - 1].aggregate[i];
      // the member lists the host's restriction uses (GroupMembers: increasing index order)
      const std::vector<std::int64_t>& start = l == 0 ? I.FineMemberStart : I.Levels[l - 1].memberStart;
      const std::vector<std::int32_t>& members = l == 0 ? I.FineMembers : I.Levels[l - 1].members;
      c.memberStart.assign(start.begin(), start.end());
      c.members.assign(members.begin(), members.end());
      op->levels.push_back(std::move(c));
    }
    if (!I.Levels.empty())
    {
      // the inverse of the coarsest level from its Cholesky factor, one unit vector at a time
      const std::size_t m = I.CoarsestSize;
      op->coarsestInverse.resize(m * m);
      std::vector<double> e(m), x(m);
      for (std::size_t j = 0; j < m; ++j)
      {
        std::fill(e.begin(), e.end(), 0.0);
        e[j] = 1.0;
        I.SolveCoarsest(x, e);
        for (std::size_t i = 0; i < m; ++i)
          op->coarsestInverse[i * m + j] = static_cast<float>(x[i]);
      }
    }
    I.DeviceOp = std::move(op);
  }
  out = I.DeviceOp.get();
  return Status::Success();
}

void SyntheticAcceleration::ReleaseDeviceArrays()
{
  SyntheticOperator* op = this->P->DeviceOp.get();
  if (!op)
    return;
  auto release = [](auto& v) { std::decay_t<decltype(v)>().swap(v); };
  release(op->G);
  release(op->diag);
  release(op->active);
  release(op->coarsestInverse);
  for (SyntheticOperator::Coarse& c : op->levels)
  {
    release(c.rowStart);
    release(c.col);
    release(c.cond);
    release(c.diag);
    release(c.memberStart);
    release(c.members);
    release(c.parentAggregate);
  }
}

namespace
{
// The V-cycle of Impl::Cycle / CycleCoarse on a device: level 0 the grid, l >= 1 coarse level l.
struct DeviceCycle
{
  SyntheticDevice& D;
  const SyntheticOperator& Op;
  Status st = Status::Success();

  void Smooth(int level, int sweeps)
  {
    for (int s = 0; s < sweeps && st; ++s)
    {
      st = D.Apply(level, SynVec::X, SynVec::R);
      if (st)
        st = D.Jacobi(level, Op.omega);
    }
  }
  void Coarse(int l)
  {
    if (st)
      st = D.Zero(l, SynVec::X);
    if (st && static_cast<std::size_t>(l) == Op.levels.size())
    {
      st = D.SolveCoarsest(l);
      return;
    }
    Smooth(l, Op.coarseSweeps);
    if (st)
      st = D.Apply(l, SynVec::X, SynVec::R);
    if (st)
      st = D.Restrict(l);
    if (st)
      Coarse(l + 1);
    if (st)
      st = D.Prolong(l);
    Smooth(l, Op.coarseSweeps);
  }
  // out = M^-1 in on the grid level
  void Run(SynVec in, SynVec out)
  {
    st = D.Copy(0, SynVec::B, in);
    if (st)
      st = D.Zero(0, SynVec::X);
    if (Op.levels.empty())
    {
      Smooth(0, Op.smoothOnlySweeps);
    }
    else
    {
      Smooth(0, Op.fineSweeps);
      if (st)
        st = D.Apply(0, SynVec::X, SynVec::R);
      if (st)
        st = D.Restrict(0);
      if (st)
        Coarse(1);
      if (st)
        st = D.Prolong(0);
      Smooth(0, Op.fineSweeps);
    }
    if (st)
      st = D.Copy(0, out, SynVec::X);
  }
};
} // namespace

Status SyntheticAcceleration::CorrectOn(SyntheticDevice& device, bool nonNegative, int* iterations)
{
  Impl& I = *this->P;
  if (iterations)
    *iterations = 0;
  const SyntheticOperator* op = nullptr;
  Status st = this->DeviceOperator(op);
  if (!st)
    return st;
  st = device.MeanChange();
  double bb = 0.0;
  if (st)
    st = device.Dot(0, SynVec::Change, SynVec::Change, bb);
  if (!st)
    return st;
  const double bNorm = std::sqrt(bb);
  if (!std::isfinite(bNorm))
  {
    return Status::Error(ErrorCode::InvalidState,
      "synthetic acceleration: the sweep's change is not finite");
  }
  if (I.Active == 0 || !(bNorm > 0.0))
    return Status::Success(); // the correction is 0
  // the same conjugate gradients as Correct (there on the host)
  DeviceCycle cycle{ device, *op };
  st = device.Copy(0, SynVec::Residual, SynVec::Change);
  if (st)
    st = device.Zero(0, SynVec::Solution);
  if (st)
  {
    cycle.Run(SynVec::Residual, SynVec::Z);
    st = cycle.st;
  }
  if (st)
    st = device.Copy(0, SynVec::Direction, SynVec::Z);
  double rz = 0.0;
  if (st)
    st = device.Dot(0, SynVec::Residual, SynVec::Z, rz);
  int it = 0;
  const int maxIt = this->MaxIterations;
  for (; st && it < maxIt; ++it)
  {
    double dAd = 0.0;
    st = device.Apply(0, SynVec::Direction, SynVec::ADirection);
    if (st)
      st = device.Dot(0, SynVec::Direction, SynVec::ADirection, dAd);
    if (!st)
      break;
    const float alpha = static_cast<float>(rz / dAd);
    st = device.Axpy(0, SynVec::Solution, alpha, SynVec::Direction);
    if (!st || it + 1 == maxIt)
    {
      ++it;
      break;
    }
    st = device.Axpy(0, SynVec::Residual, -alpha, SynVec::ADirection);
    double rr = 0.0;
    if (st)
      st = device.Dot(0, SynVec::Residual, SynVec::Residual, rr);
    if (st && std::sqrt(rr) <= this->Tolerance * bNorm)
    {
      ++it;
      break;
    }
    if (st)
    {
      cycle.Run(SynVec::Residual, SynVec::Z);
      st = cycle.st;
    }
    double rzNew = 0.0;
    if (st)
      st = device.Dot(0, SynVec::Residual, SynVec::Z, rzNew);
    if (!st)
      break;
    const float beta = static_cast<float>(rzNew / rz);
    rz = rzNew;
    st = device.Xpay(0, SynVec::Direction, SynVec::Z, beta);
  }
  if (!st)
    return st;
  if (iterations)
    *iterations = it;
  return device.Finish(nonNegative);
}

} // namespace rte
