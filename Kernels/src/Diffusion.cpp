// The diffusion solve on the voxel grid and the bootstrap of the FCC iteration (rte/Diffusion.h).
#include "rte/Diffusion.h"

#include "BackendCommon.h"
#include "cpu/ThreadPool.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <thread>

namespace rte
{
namespace
{
// Grids below this many points run their loops on the calling thread (waking the threads costs
// more than the loop); every loop below writes each point from one thread only, in the same
// order of operations as serially, so the results do not depend on the thread count.
constexpr std::size_t kSerialPoints = 32768;

// f(i, j, k, p) for every point of an nx x ny x nz grid, rows of points on the pool's threads
template <typename F>
void ForEachPoint(ThreadPool& pool, int nx, int ny, int nz, const F& f)
{
  const std::size_t rows = static_cast<std::size_t>(ny) * nz;
  auto rowsOf = [&](std::size_t r0, std::size_t r1, int) {
    for (std::size_t r = r0; r < r1; ++r)
    {
      const int j = static_cast<int>(r % ny), k = static_cast<int>(r / ny);
      const std::size_t base = r * nx;
      for (int i = 0; i < nx; ++i)
        f(i, j, k, base + i);
    }
  };
  if (rows * static_cast<std::size_t>(nx) < kSerialPoints)
    rowsOf(0, rows, 0);
  else
    pool.ParallelFor(rows, std::max<std::size_t>(1, 4096 / std::max(nx, 1)), rowsOf);
}

// f(p) for p in [0, n), in chunks on the pool's threads
template <typename F>
void ForEachIndex(ThreadPool& pool, std::size_t n, const F& f)
{
  auto chunk = [&](std::size_t b0, std::size_t b1, int) {
    for (std::size_t p = b0; p < b1; ++p)
      f(p);
  };
  if (n < kSerialPoints)
    chunk(0, n, 0);
  else
    pool.ParallelFor(n, 65536, chunk);
}

// The 7-point operator A phi = sum_faces G (phi_p - phi_q) + (sum_boundary G_b + sigma_a V) phi_p
// (rte::DiffusionLevel; its row is rteDiffRow, rte/DiffusionKernels.h)
using Operator = DiffusionLevel;

void ApplyOperator(ThreadPool& pool, const Operator& op, const std::vector<double>& x, std::vector<double>& y)
{
  ForEachPoint(pool, op.nx, op.ny, op.nz, [&](int i, int j, int k, std::size_t p) {
    y[p] = op.Row(i, j, k, p, x.data());
  });
}

// A coarse level: 2 x 2 x 2 cells agglomerate into one (see Multigrid below)
// (gathered per coarse cell: its fine cells in the order a serial pass over the fine grid
// visits them, so the sums are the same to the bit)
Operator Coarsen(ThreadPool& pool, const Operator& f)
{
  Operator c;
  c.nx = (f.nx + 1) / 2;
  c.ny = (f.ny + 1) / 2;
  c.nz = (f.nz + 1) / 2;
  const std::size_t nc = static_cast<std::size_t>(c.nx) * c.ny * c.nz;
  c.diag.assign(nc, 0.0);
  for (int a = 0; a < 3; ++a)
    c.G[a].assign(nc, 0.0f);
  const std::size_t fs[3] = { 1, static_cast<std::size_t>(f.nx), static_cast<std::size_t>(f.nx) * f.ny };
  const std::size_t cs[3] = { 1, static_cast<std::size_t>(c.nx), static_cast<std::size_t>(c.nx) * c.ny };
  const int fd[3] = { f.nx, f.ny, f.nz };
  ForEachPoint(pool, c.nx, c.ny, c.nz, [&](int ci, int cj, int ck, std::size_t C) {
    for (int k = 2 * ck; k < std::min(2 * ck + 2, f.nz); ++k)
      for (int j = 2 * cj; j < std::min(2 * cj + 2, f.ny); ++j)
        for (int i = 2 * ci; i < std::min(2 * ci + 2, f.nx); ++i)
        {
          const std::size_t p = (static_cast<std::size_t>(k) * f.ny + j) * f.nx + i;
          const int fi[3] = { i, j, k };
          // the fine cell's absorption and boundary leakage: its diagonal minus its faces
          double m = f.diag[p];
          for (int a = 0; a < 3; ++a)
          {
            if (fi[a] + 1 < fd[a])
              m -= f.G[a][p];
            if (fi[a] > 0)
              m -= f.G[a][p - fs[a]];
          }
          c.diag[C] += m;
          for (int a = 0; a < 3; ++a)
            if (fi[a] + 1 < fd[a] && (fi[a] & 1)) // a face between two coarse cells
              c.G[a][C] += 0.5f * f.G[a][p];
        }
  });
  // each coarse face on the diagonals of its two cells: the lower neighbours' faces first,
  // then the cell's own, as a serial pass adds them
  const int cd[3] = { c.nx, c.ny, c.nz };
  ForEachPoint(pool, c.nx, c.ny, c.nz, [&](int i, int j, int k, std::size_t C) {
    const int ci[3] = { i, j, k };
    for (int a = 2; a >= 0; --a)
      if (ci[a] > 0)
        c.diag[C] += c.G[a][C - cs[a]];
    for (int a = 0; a < 3; ++a)
      if (ci[a] + 1 < cd[a])
        c.diag[C] += c.G[a][C];
  });
  return c;
}

// The dense matrix of a (small) level, row-major
std::vector<double> DenseMatrix(const Operator& op)
{
  const std::size_t n = op.Cells();
  std::vector<double> m(n * n, 0.0);
  const std::size_t st[3] = { 1, static_cast<std::size_t>(op.nx), static_cast<std::size_t>(op.nx) * op.ny };
  const int d[3] = { op.nx, op.ny, op.nz };
  for (int k = 0; k < op.nz; ++k)
    for (int j = 0; j < op.ny; ++j)
      for (int i = 0; i < op.nx; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * op.ny + j) * op.nx + i;
        const int c[3] = { i, j, k };
        m[p * n + p] = op.diag[p];
        for (int a = 0; a < 3; ++a)
          if (c[a] + 1 < d[a])
          {
            m[p * n + p + st[a]] = -op.G[a][p];
            m[(p + st[a]) * n + p] = -op.G[a][p];
          }
      }
  return m;
}

// In place: the lower Cholesky factor of the dense symmetric positive definite `m` (n x n)
void CholeskyInPlace(std::vector<double>& m, int n)
{
  for (int c = 0; c < n; ++c)
  {
    double v = m[static_cast<std::size_t>(c) * n + c];
    for (int k = 0; k < c; ++k)
      v -= m[static_cast<std::size_t>(c) * n + k] * m[static_cast<std::size_t>(c) * n + k];
    const double diag = std::sqrt(std::max(v, 1e-300));
    m[static_cast<std::size_t>(c) * n + c] = diag;
    for (int r = c + 1; r < n; ++r)
    {
      double w = m[static_cast<std::size_t>(r) * n + c];
      for (int k = 0; k < c; ++k)
        w -= m[static_cast<std::size_t>(r) * n + k] * m[static_cast<std::size_t>(c) * n + k];
      m[static_cast<std::size_t>(r) * n + c] = w / diag;
    }
  }
}

// x from L L^T x = b (L from CholeskyInPlace, its lower triangle)
void CholeskySolve(const std::vector<double>& L, int n, std::vector<double>& x, const std::vector<double>& b)
{
  for (int r = 0; r < n; ++r)
  {
    double v = b[r];
    for (int k = 0; k < r; ++k)
      v -= L[static_cast<std::size_t>(r) * n + k] * x[k];
    x[r] = v / L[static_cast<std::size_t>(r) * n + r];
  }
  for (int r = n - 1; r >= 0; --r)
  {
    double v = x[r];
    for (int k = r + 1; k < n; ++k)
      v -= L[static_cast<std::size_t>(k) * n + r] * x[k];
    x[r] = v / L[static_cast<std::size_t>(r) * n + r];
  }
}

// A geometric multigrid V-cycle used as the conjugate gradients' preconditioner: 2 x 2 x 2 cells
// agglomerate into one coarse cell; a coarse face conducts half the sum of the fine faces it
// covers (what rediscretising D on the coarse cells gives for a smooth D), a coarse cell absorbs
// (and leaks through the domain's faces) the sum of its fine cells; two damped Jacobi sweeps
// before and after each coarse correction, many on the coarsest level. Pre- and post-smoothing
// are the same symmetric operation, so the cycle is a symmetric positive definite
// preconditioner, and a fixed linear one (plain CG applies).
class Multigrid
{
public:
  Multigrid(ThreadPool& pool, const Operator& fine)
  {
    const Operator* cur = &fine;
    while (static_cast<std::size_t>(cur->nx) * cur->ny * cur->nz > 512 &&
           std::max(cur->nx, std::max(cur->ny, cur->nz)) > 1)
    {
      this->Coarse.push_back(Coarsen(pool, *cur));
      cur = &this->Coarse.back();
    }
    this->Factor(*cur);
    const std::size_t levels = this->Coarse.size() + 1;
    this->X.resize(levels);
    this->B.resize(levels);
    this->R.resize(levels);
    for (std::size_t l = 0; l < levels; ++l)
    {
      const Operator& op = this->Level(fine, l);
      const std::size_t n = static_cast<std::size_t>(op.nx) * op.ny * op.nz;
      this->X[l].assign(n, 0.0);
      if (l > 0)
        this->B[l].assign(n, 0.0);
      this->R[l].assign(n, 0.0);
    }
  }
  int Levels() const { return static_cast<int>(this->Coarse.size()) + 1; }

  // out = M^-1 rhs
  void Apply(ThreadPool& pool, const Operator& fine, const std::vector<double>& rhs,
             std::vector<double>& out)
  {
    // the grid level's right-hand side is rhs itself, and its iterate becomes out (the old out
    // is the next cycle's scratch: every cycle overwrites its level's X before reading it)
    this->Rhs = &rhs;
    this->Cycle(pool, fine, 0);
    out.resize(this->X[0].size());
    std::swap(out, this->X[0]);
  }

private:
  const Operator& Level(const Operator& fine, std::size_t l) const
  {
    return l == 0 ? fine : this->Coarse[l - 1];
  }

  // Dense Cholesky factor of the coarsest operator (at most 512 unknowns).
  void Factor(const Operator& op)
  {
    this->CoarsestSize = static_cast<int>(op.Cells());
    this->L = DenseMatrix(op);
    CholeskyInPlace(this->L, this->CoarsestSize);
  }

  void SolveCoarsest(std::vector<double>& x, const std::vector<double>& b) const
  {
    CholeskySolve(this->L, this->CoarsestSize, x, b);
  }

  const std::vector<double>& RightHandSide(std::size_t l) const
  {
    return l == 0 ? *this->Rhs : this->B[l];
  }

  // damped Jacobi, x += omega (b - A x) / diag, `sweeps` times; fromZero: x is 0 before the
  // first (which is then x = omega b / diag, without the product). Each sweep writes the new x
  // into R (scratch here) and swaps: the same bits as forming A x first.
  void Jacobi(ThreadPool& pool, const Operator& op, std::size_t l, int sweeps, bool fromZero)
  {
    const std::vector<double>& b = this->RightHandSide(l);
    const double omega = 0.8;
    for (int s = 0; s < sweeps; ++s)
    {
      std::vector<double>& x = this->X[l];
      if (s == 0 && fromZero)
      {
        ForEachIndex(pool, x.size(), [&](std::size_t p) { x[p] = 0.0 + omega * (b[p] - 0.0) / op.diag[p]; });
        continue;
      }
      std::vector<double>& next = this->R[l];
      ForEachPoint(pool, op.nx, op.ny, op.nz, [&](int i, int j, int k, std::size_t p) {
        next[p] = x[p] + omega * (b[p] - op.Row(i, j, k, p, x.data())) / op.diag[p];
      });
      std::swap(this->X[l], this->R[l]);
    }
  }

  void Cycle(ThreadPool& pool, const Operator& fine, std::size_t l)
  {
    const Operator& op = this->Level(fine, l);
    std::vector<double>& xl = this->X[l];
    if (l == this->Coarse.size())
    {
      std::fill(xl.begin(), xl.end(), 0.0);
      this->SolveCoarsest(xl, this->RightHandSide(l));
      return;
    }
    this->Jacobi(pool, op, l, 2, true);
    // restrict the residual b - A x: the sum over each coarse cell's fine cells
    const Operator& co = this->Coarse[l];
    std::vector<double>& bc = this->B[l + 1];
    const std::vector<double>& bl = this->RightHandSide(l);
    const double* x = this->X[l].data();
    ForEachPoint(pool, co.nx, co.ny, co.nz, [&](int ci, int cj, int ck, std::size_t C) {
      double sum = 0.0;
      for (int k = 2 * ck; k < std::min(2 * ck + 2, op.nz); ++k)
        for (int j = 2 * cj; j < std::min(2 * cj + 2, op.ny); ++j)
          for (int i = 2 * ci; i < std::min(2 * ci + 2, op.nx); ++i)
          {
            const std::size_t p = (static_cast<std::size_t>(k) * op.ny + j) * op.nx + i;
            sum += bl[p] - op.Row(i, j, k, p, x);
          }
      bc[C] = sum;
    });
    this->Cycle(pool, fine, l + 1);
    // prolong: piecewise constant
    const std::vector<double>& xc = this->X[l + 1];
    std::vector<double>& xf = this->X[l];
    ForEachPoint(pool, op.nx, op.ny, op.nz, [&](int i, int j, int k, std::size_t p) {
      xf[p] += xc[(static_cast<std::size_t>(k / 2) * co.ny + j / 2) * co.nx + i / 2];
    });
    this->Jacobi(pool, op, l, 2, false);
  }

  std::vector<Operator> Coarse;
  std::vector<std::vector<double>> X, B, R; // B[0] unused: the grid level's is Rhs
  const std::vector<double>* Rhs = nullptr;
  std::vector<double> L; // Cholesky factor of the coarsest level, row-major lower triangle
  int CoarsestSize = 0;
};

// Deterministic parallel dot product: fixed chunks, summed in chunk order.
constexpr std::size_t kDotGrain = 65536;
double Dot(ThreadPool& pool, const std::vector<double>& a, const std::vector<double>& b)
{
  const std::size_t n = a.size(), grain = kDotGrain;
  const std::size_t chunks = (n + grain - 1) / grain;
  std::vector<double> part(chunks, 0.0);
  pool.ParallelFor(n, grain, [&](std::size_t b0, std::size_t b1, int) {
    double s = 0.0;
    for (std::size_t p = b0; p < b1; ++p)
      s += a[p] * b[p];
    part[b0 / grain] = s;
  });
  double s = 0.0;
  for (double v : part)
    s += v;
  return s;
}

double DiffusionCoefficient(const Problem& problem, std::size_t p, double minTransport)
{
  const double g = problem.uniformAnisotropy ? problem.anisotropy[0] : problem.anisotropy[p];
  const double sigmaTr = std::max(problem.extinction[p] * (1.0 - problem.albedo[p] * g), minTransport);
  return 1.0 / (3.0 * sigmaTr);
}

} // namespace

void StepWeightMoments(double tau, double* m0, double* m1, double* m2)
{
  if (tau < 1e-3)
  {
    *m0 = tau * (1.0 - tau * (0.5 - tau / 6.0));
    *m1 = tau * (0.5 - tau * (1.0 / 3.0 - tau * (1.0 / 8.0 - tau / 30.0)));
    *m2 = tau * (1.0 / 3.0 - tau * (0.25 - tau * (0.1 - tau / 36.0)));
    return;
  }
  const double e = std::exp(-tau);
  *m0 = 1.0 - e;
  *m1 = (1.0 - e * (1.0 + tau)) / tau;
  *m2 = (2.0 - e * (tau * tau + 2.0 * tau + 2.0)) / (tau * tau);
}

namespace
{
Status CheckDiffusionInputs(const Problem& problem, const std::vector<double>& cellSource,
                            const DiffusionOptions& options)
{
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  if (!StoresWholeGrid(problem))
  {
    return Status::Error(ErrorCode::InvalidState,
      "the diffusion solve needs the whole grid on one rank (stored layers " + std::to_string(lat.nz) +
      " of " + std::to_string(problem.grid.dims[2]) + ")");
  }
  if (cellSource.size() != n)
  {
    return Status::Error(ErrorCode::InvalidState, "diffusion source has " +
      std::to_string(cellSource.size()) + " values for " + std::to_string(n) + " points");
  }
  if (!(options.tolerance > 0.0) || !(options.minTransportExtinction > 0.0))
  {
    std::ostringstream s;
    s << "diffusion tolerance " << options.tolerance << " and minimum transport extinction "
      << options.minTransportExtinction << " must both be > 0";
    return Status::Error(ErrorCode::InvalidProperty, s.str());
  }
  return Status::Success();
}

// The cell geometry of the finite-volume operator
struct CellGeometry
{
  int dims[3];
  double h[3];
  double area[3];
  double volume;
  std::size_t stride[3];

  explicit CellGeometry(const RteLattice& lat)
    : dims{ lat.nx, lat.ny, lat.nz }
    , h{ lat.sx, lat.sy, lat.sz }
    , area{ lat.sy * lat.sz, lat.sx * lat.sz, lat.sx * lat.sy }
    , volume(lat.sx * lat.sy * lat.sz)
    , stride{ 1, static_cast<std::size_t>(lat.nx), static_cast<std::size_t>(lat.nx) * lat.ny }
  {
  }
};

// -div(D grad phi) + sigma_a phi per cell volume: absorption on the diagonal, harmonic-mean
// face conductances between neighbours, Marshak vacuum faces on the domain's boundary
// (each point's diagonal gathered: the faces to its lower neighbours first, then its own
// absorption, boundary faces and upper faces, the order of a serial pass that adds each face to
// both its cells, so the same bits)
Operator AssembleOperator(ThreadPool& pool, const Problem& problem, const CellGeometry& cg,
                          const std::vector<double>& D)
{
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  Operator A;
  A.nx = lat.nx;
  A.ny = lat.ny;
  A.nz = lat.nz;
  A.diag.assign(n, 0.0);
  for (int a = 0; a < 3; ++a)
    A.G[a].assign(n, 0.0f);
  // harmonic mean of D over the two half cells of the face between p and q = p + e_a
  auto conductance = [&](int a, std::size_t p, std::size_t q) {
    return cg.area[a] * 2.0 * D[p] * D[q] / (cg.h[a] * (D[p] + D[q]));
  };
  ForEachPoint(pool, lat.nx, lat.ny, lat.nz, [&](int i, int j, int k, std::size_t p) {
    const int c[3] = { i, j, k };
    double diag = 0.0;
    for (int a = 2; a >= 0; --a)
      if (c[a] > 0)
        diag += conductance(a, p - cg.stride[a], p);
    const double sigmaA = problem.extinction[p] * (1.0 - problem.albedo[p]);
    diag += sigmaA * cg.volume;
    for (int a = 0; a < 3; ++a)
    {
      // Marshak vacuum faces: J = phi_c 2D / (h + 4D) per unit area
      const double boundary = cg.area[a] * 2.0 * D[p] / (cg.h[a] + 4.0 * D[p]);
      if (c[a] == 0)
        diag += boundary;
      if (c[a] == cg.dims[a] - 1)
        diag += boundary;
      else
      {
        const double G = conductance(a, p, p + cg.stride[a]);
        A.G[a][p] = static_cast<float>(G);
        diag += G;
      }
    }
    A.diag[p] = diag;
  });
  return A;
}

// Conjugate gradients preconditioned by a multigrid V-cycle (above): x from A x = b, x = 0 to
// start; iterations and the final relative residual out
Status SolveConjugateGradient(ThreadPool& pool, const Operator& A, const std::vector<double>& b,
                              const DiffusionOptions& options, int maxIt,
                              const ProgressFunction& progress, std::vector<double>& x,
                              int& iterations, double& rel)
{
  const std::size_t n = b.size();
  Multigrid mg(pool, A);
  std::vector<double> r(b), z(n), d(n), Ad(n);
  x.assign(n, 0.0);
  const double bNorm = std::sqrt(Dot(pool, r, r));
  iterations = 0;
  rel = 0.0;
  if (!(bNorm > 0.0))
    return Status::Success();
  mg.Apply(pool, A, r, z);
  d = z;
  double rz = Dot(pool, r, z);
  rel = 1.0;
  int it = 0;
  for (; it < maxIt; ++it)
  {
    ApplyOperator(pool, A, d, Ad);
    const double alpha = rz / Dot(pool, d, Ad);
    // the update and |r|^2 in one pass, per chunk of Dot's and in its order (the same bits)
    std::vector<double> part((n + kDotGrain - 1) / kDotGrain, 0.0);
    pool.ParallelFor(n, kDotGrain, [&](std::size_t b0, std::size_t b1, int) {
      double rr = 0.0;
      for (std::size_t p = b0; p < b1; ++p)
      {
        x[p] += alpha * d[p];
        r[p] -= alpha * Ad[p];
        rr += r[p] * r[p];
      }
      part[b0 / kDotGrain] = rr;
    });
    double rr = 0.0;
    for (double v : part)
      rr += v;
    rel = std::sqrt(rr) / bNorm;
    if (rel <= options.tolerance)
    {
      ++it;
      break;
    }
    mg.Apply(pool, A, r, z);
    const double rzNew = Dot(pool, r, z);
    const double beta = rzNew / rz;
    rz = rzNew;
    pool.ParallelFor(n, 65536, [&](std::size_t b0, std::size_t b1, int) {
      for (std::size_t p = b0; p < b1; ++p)
        d[p] = z[p] + beta * d[p];
    });
    if (progress && (it % 32) == 0 && !progress(std::min(1.0, std::log(rel) / std::log(options.tolerance))))
      return Status::Error(ErrorCode::Aborted, "diffusion solve aborted");
  }
  iterations = it;
  if (rel > options.tolerance)
  {
    std::ostringstream s;
    s << "the diffusion solve did not converge: relative residual " << rel << " after " << it
      << " conjugate-gradient iterations (tolerance " << options.tolerance << ")";
    return Status::Error(ErrorCode::NotConverged, s.str());
  }
  return Status::Success();
}

// phi (solver units: the source is a power per cell, phi a power per area) and E = -D grad phi
// from the face currents (the mean of the two faces along each axis, the Marshak current on
// the domain's faces)
void WriteFluenceAndCurrent(ThreadPool& pool, const RteLattice& lat, const CellGeometry& cg,
                            const Operator& A, const std::vector<double>& D,
                            const std::vector<double>& x, DiffusionResult& result)
{
  ForEachPoint(pool, lat.nx, lat.ny, lat.nz, [&](int i, int j, int k, std::size_t p) {
    result.fluence[p] = static_cast<float>(x[p]);
    const int c[3] = { i, j, k };
    for (int a = 0; a < 3; ++a)
    {
      const std::size_t st = cg.stride[a];
      const double boundary = 2.0 * D[p] / (cg.h[a] + 4.0 * D[p]) * x[p];
      const double lower = c[a] > 0
        ? A.G[a][p - st] * (x[p - st] - x[p]) / cg.area[a] : -boundary;
      const double upper = c[a] + 1 < cg.dims[a]
        ? A.G[a][p] * (x[p] - x[p + st]) / cg.area[a] : boundary;
      result.current[3 * p + a] = static_cast<float>(0.5 * (lower + upper));
    }
  });
}
} // namespace

Status SolveDiffusion(const Problem& problem, const std::vector<double>& cellSource,
                      const DiffusionOptions& options, DiffusionResult& result,
                      const ProgressFunction& progress, Backend* device)
{
  const auto t0 = std::chrono::steady_clock::now();
  result = DiffusionResult();
  Status status = CheckDiffusionInputs(problem, cellSource, options);
  if (!status)
    return status;
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  ThreadPool pool(ThreadPool::DefaultThreads(options.threads));
  const CellGeometry cg(lat);
  std::vector<double> D(n);
  ForEachIndex(pool, n, [&](std::size_t p) {
    D[p] = DiffusionCoefficient(problem, p, options.minTransportExtinction);
  });
  const Operator A = AssembleOperator(pool, problem, cg, D);
  result.fluence.assign(n, 0.0f);
  result.current.assign(3 * n, 0.0f);
  const int maxIt = options.maxIterations > 0 ? options.maxIterations
                                              : 20 * (lat.nx + lat.ny + lat.nz);
  std::vector<double> x;
  bool solved = false;
  if (device)
  {
    // the device's hierarchy: the host's coarsening, down to kDeviceDiffusionCoarsest cells
    DiffusionSystem system;
    system.grid = &A;
    system.rhs = &cellSource;
    system.tolerance = options.tolerance;
    system.maxIterations = maxIt;
    const Operator* cur = &A;
    while (cur->Cells() > kDeviceDiffusionCoarsest && std::max(cur->nx, std::max(cur->ny, cur->nz)) > 1)
    {
      system.coarse.push_back(Coarsen(pool, *cur));
      cur = &system.coarse.back();
    }
    // the dense inverse of the last level from its Cholesky factor, one column per unit vector
    const int m = static_cast<int>(cur->Cells());
    std::vector<double> L = DenseMatrix(*cur);
    CholeskyInPlace(L, m);
    system.coarsestInverse.assign(static_cast<std::size_t>(m) * m, 0.0);
    std::vector<double> e(m, 0.0), col(m, 0.0);
    for (int c = 0; c < m; ++c)
    {
      e[c] = 1.0;
      CholeskySolve(L, m, col, e);
      e[c] = 0.0;
      for (int r = 0; r < m; ++r)
        system.coarsestInverse[static_cast<std::size_t>(r) * m + c] = col[r];
    }
    status = device->SolveDiffusionSystem(system, x, result.iterations, result.residual);
    if (status || status.code == ErrorCode::NotConverged)
    {
      solved = true;
      result.solvedOn = device->Description();
    }
    else
      result.deviceNote = status.message;
  }
  if (!solved)
  {
    status = SolveConjugateGradient(pool, A, cellSource, options, maxIt, progress, x,
                                    result.iterations, result.residual);
    result.solvedOn = "host";
  }
  if (status && x.size() != n)
    status = Status::Error(ErrorCode::BackendError, "the diffusion solve returned " + std::to_string(x.size()) +
      " values for " + std::to_string(n) + " cells");
  result.converged = status.Ok();
  if (!status)
    return status;
  WriteFluenceAndCurrent(pool, lat, cg, A, D, x, result);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return Status::Success();
}

void DiffusionRadiance(const Problem& problem, const DiffusionResult& diffusion,
                       RadianceField& radiance)
{
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  radiance.Resize(n);
  RteVec3 omega[RTE_NUM_DIRS];
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    float len;
    omega[d] = rteDirectionVector(d, lat.sx, lat.sy, lat.sz, &len);
  }
  const double iso = 1.0 / (4.0 * M_PI), vec = 3.0 / (4.0 * M_PI);
  ThreadPool pool(ThreadPool::DefaultThreads(0));
  ForEachIndex(pool, n, [&](std::size_t p) {
    const float* E = &diffusion.current[3 * p];
    const double phi = std::max(0.0, static_cast<double>(diffusion.fluence[p]));
    double proj[RTE_NUM_DIRS], most = 0.0;
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      proj[d] = omega[d].x * E[0] + omega[d].y * E[1] + omega[d].z * E[2];
      most = std::max(most, -vec * proj[d]);
    }
    // realizability: where the current exceeds what a non-negative radiance on the 12
    // directions can carry (steep gradients by the light, at the vacuum boundary), scale the
    // vector part down to it; the fluence (its integral) is unchanged
    const double limit = most > iso * phi ? iso * phi / most : 1.0;
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
      radiance.data[d * n + p] = static_cast<float>(std::max(0.0, iso * phi + limit * vec * proj[d]));
  });
}

double AddBootstrapCorrection(const Problem& problem, const RadianceField& LD,
                              RadianceField& source, InScatterQuadrature quadrature)
{
  const int rule = InScatterRule(quadrature);
  const RteLattice& lat = problem.lattice;
  const std::size_t n = problem.StoredPoints();
  float stepLength[3];
  rtePlaneStepLengths(lat.sx, lat.sy, lat.sz, stepLength);
  auto index = [&](int i, int j, int k) {
    return (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
  };
  double maxQ = 0.0;
  for (float v : source.data)
    maxQ = std::max(maxQ, static_cast<double>(std::fabs(v)));
  double maxC = 0.0;
  for (int k = lat.kBegin; k < lat.kEnd; ++k)
    for (int j = 0; j < lat.ny; ++j)
      for (int i = 0; i < lat.nx; ++i)
      {
        const std::size_t p = index(i, j, k);
        const float sigmaT = problem.extinction[p];
        const float albedo = problem.albedo[p];
        if (!(sigmaT > 0.0f) || !(albedo > 0.0f))
          continue;
        const float g = problem.uniformAnisotropy ? problem.anisotropy[0] : problem.anisotropy[p];
        float kappa[5];
        rtePhaseKernel(problem.phaseTable.data(), g, kappa);
        // what the update gathers from L_D: the in-scattering of M = w I + (1 - w) L
        // (rteInScatterWeights: the midpoint radiance for w = 1/2)
        float here[RTE_NUM_DIRS], mid[RTE_NUM_DIRS], gathered[RTE_NUM_DIRS], atPoint[RTE_NUM_DIRS];
        const int inflow = rteGatherIncoming(LD.data.data(), lat, i, j, k, mid);
        float alpha3[3], weight[3];
        rtePlaneOpacities(sigmaT, stepLength, alpha3);
        rteInScatterWeights(rule, alpha3, weight);
        for (int d = 0; d < RTE_NUM_DIRS; ++d)
        {
          here[d] = LD.data[d * n + p];
          const float w = weight[rteDirectionPlane(d)];
          mid[d] = w * mid[d] + (1.0f - w) * here[d];
        }
        rteInScatter(kappa, mid, gathered);
        rteInScatter(kappa, here, atPoint);
        for (int e = 0; e < RTE_NUM_DIRS; ++e)
        {
          if ((inflow >> e) & 1)
            continue; // the half step from the vacuum (upstream outside): no correction
          int ox, oy, oz;
          rteDirectionOffset(e, &ox, &oy, &oz);
          const int ui = i - ox, uj = j - oy, uk = k - oz;
          // L_D at the upstream point and at the step's midpoint (the centre of the square of
          // four lattice points the step crosses diagonally: their mean)
          float up[RTE_NUM_DIRS], centre[RTE_NUM_DIRS], sUp[RTE_NUM_DIRS], sMid[RTE_NUM_DIRS];
          const std::size_t q = index(ui, uj, uk);
          // the two corners of the square other than p and q: step along one of its two axes
          std::size_t a1, a2;
          if (oz == 0)
          {
            a1 = index(i - ox, j, k);
            a2 = index(i, j - oy, k);
          }
          else if (oy == 0)
          {
            a1 = index(i - ox, j, k);
            a2 = index(i, j, k - oz);
          }
          else
          {
            a1 = index(i, j - oy, k);
            a2 = index(i, j, k - oz);
          }
          for (int d = 0; d < RTE_NUM_DIRS; ++d)
          {
            const float* f = LD.Direction(d);
            up[d] = f[q];
            centre[d] = 0.25f * (f[p] + f[q] + f[a1] + f[a2]);
          }
          rteInScatter(kappa, up, sUp);
          rteInScatter(kappa, centre, sMid);
          const double tau = static_cast<double>(sigmaT) * stepLength[rteDirectionPlane(e)];
          double m0, m1, m2;
          StepWeightMoments(tau, &m0, &m1, &m2);
          const double J1 = atPoint[e], Jm = sMid[e], J0 = sUp[e];
          const double exact = J1 * m0 + (4.0 * Jm - 3.0 * J1 - J0) * m1 + 2.0 * (J1 - 2.0 * Jm + J0) * m2;
          const double discrete = static_cast<double>(rteOpacity(sigmaT, stepLength[rteDirectionPlane(e)])) * gathered[e];
          const double c = albedo * (exact - discrete);
          source.data[e * n + p] += static_cast<float>(c); // (the loop reads L_D only)
          maxC = std::max(maxC, std::fabs(c));
        }
      }
  return maxQ > 0.0 ? maxC / maxQ : 0.0;
}

} // namespace rte
