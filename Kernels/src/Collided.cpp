#include "rte/Collided.h"

#include "cpu/ThreadPool.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace rte
{
namespace
{
// F(u, v) of the rectangle solid angle: atan(u v / (d sqrt(u^2 + v^2 + d^2))).
inline double CornerTerm(double d, double u, double v)
{
  return std::atan(u * v / (d * std::sqrt(u * u + v * v + d * d)));
}

// tau / (length of the ray inside the domain) at the stored lattice, trilinear in storage coordinates, clamped to the points.
struct RatioField
{
  std::vector<double> ratio;
  int nx, ny, nz;
  double At(double u, double v, double w) const
  {
    auto axis = [](double t, int n, int& i, double& f) {
      t = t > 0.0 ? std::min(t, static_cast<double>(n - 1)) : 0.0; // NaN too
      i = std::min(static_cast<int>(std::floor(t)), std::max(n - 2, 0));
      f = n > 1 ? t - i : 0.0;
    };
    int i, j, k;
    double fx, fy, fz;
    axis(u, nx, i, fx);
    axis(v, ny, j, fy);
    axis(w, nz, k, fz);
    const int di = nx > 1 ? 1 : 0;
    const std::int64_t dj = ny > 1 ? nx : 0;
    const std::int64_t dk = nz > 1 ? static_cast<std::int64_t>(nx) * ny : 0;
    const std::int64_t p = (static_cast<std::int64_t>(k) * ny + j) * nx + i;
    const double* r = ratio.data();
    const double c00 = r[p] + fx * (r[p + di] - r[p]);
    const double c10 = r[p + dj] + fx * (r[p + dj + di] - r[p + dj]);
    const double c01 = r[p + dk] + fx * (r[p + dk + di] - r[p + dk]);
    const double c11 = r[p + dk + dj] + fx * (r[p + dk + dj + di] - r[p + dk + dj]);
    const double c0 = c00 + fy * (c10 - c00);
    const double c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
  }
};

// Length of the part inside the box [lo, hi] of the segment from `from` to `to`.
inline double LengthInside(const double* from, const double* to, const double* lo, const double* hi)
{
  double a = 0.0, b = 1.0, len2 = 0.0;
  for (int c = 0; c < 3; ++c)
  {
    const double d = to[c] - from[c];
    len2 += d * d;
    if (std::fabs(d) < 1e-300)
    {
      if (from[c] < lo[c] || from[c] > hi[c])
        return 0.0;
      continue;
    }
    double ta = (lo[c] - from[c]) / d, tb = (hi[c] - from[c]) / d;
    if (ta > tb)
      std::swap(ta, tb);
    a = std::max(a, ta);
    b = std::min(b, tb);
  }
  return b > a ? (b - a) * std::sqrt(len2) : 0.0;
}

// Sub-patches per face edge by the distance of the face from the light, in face sizes.
inline int Subdivision(double distanceInSteps)
{
  if (distanceInSteps > 16.0)
    return 1;
  if (distanceInSteps > 6.0)
    return 2;
  if (distanceInSteps > 2.0)
    return 4;
  return 16;
}
} // namespace

double RectangleSolidAngle(double d, double u1, double u2, double v1, double v2)
{
  if (d == 0.0)
  {
    return 0.0;
  }
  return CornerTerm(d, u2, v2) - CornerTerm(d, u1, v2) - CornerTerm(d, u2, v1) +
    CornerTerm(d, u1, v1);
}

namespace
{
// CollidedPower as named steps over the geometry they share: the light in solver coordinates,
// the domain box, the optical-depth field; then the power into the light's own cell and the
// flux through every face, axis by axis.
class CollidedCalculation
{
public:
  CollidedCalculation(const Problem& problem, const std::vector<float>& opticalDepth, int light)
    : Problem_(problem), Lat(problem.lattice), Light(light), Pool(ThreadPool::DefaultThreads(0))
  {
    const RteLattice& lat = this->Lat;
    this->S[0] = lat.sx;
    this->S[1] = lat.sy;
    this->S[2] = lat.sz;
    this->Dims[0] = lat.nx;
    this->Dims[1] = lat.ny;
    this->Dims[2] = lat.nz;
    this->KOffset = lat.kGlobal;
    const RteLight& l = problem.lights[static_cast<std::size_t>(light)];
    this->Phi0 = l.intensity;
    this->PlaceLight(l);
    // the domain box (global solver coordinates)
    for (int a = 0; a < 3; ++a)
      this->Lo[a] = -0.5 * this->S[a];
    this->Hi[0] = (lat.nx - 0.5) * this->S[0];
    this->Hi[1] = (lat.ny - 0.5) * this->S[1];
    this->Hi[2] = (lat.nzGlobal - 0.5) * this->S[2];
    this->MakeRatioField(opticalDepth);
  }

  CollidedResult Run()
  {
    CollidedResult out;
    out.power.assign(this->Problem_.StoredPoints(), 0.0);
    this->AddLightCell(out);
    for (int a = 0; a < 3; ++a)
      this->DepositFaceFluxes(a, this->FaceFluxes(a), out);
    // rounding can leave a cell of a vacuum or an unlit corner a hair below zero
    this->ForLayers(this->Lat.nz, [&](int k) {
      const std::size_t layer = static_cast<std::size_t>(this->Lat.nx) * this->Lat.ny;
      for (std::size_t q = 0; q < layer; ++q)
        out.power[k * layer + q] = std::max(out.power[k * layer + q], 0.0);
    });
    return out;
  }

private:
  // f(k) for k in [0, count) on the pool's threads (each k writes its own part of the output)
  template <typename F>
  void ForLayers(int count, const F& f) const
  {
    this->Pool.ParallelFor(static_cast<std::size_t>(std::max(count, 0)), 1,
                           [&](std::size_t b0, std::size_t b1, int) {
                             for (std::size_t k = b0; k < b1; ++k)
                               f(static_cast<int>(k));
                           });
  }

  // the light in global solver coordinates; one lying on a face plane is moved just inside
  // the cell above the plane, so that its power is counted in exactly one cell
  void PlaceLight(const RteLight& l)
  {
    this->L[0] = l.x;
    this->L[1] = l.y;
    this->L[2] = l.z;
    for (int a = 0; a < 3; ++a)
    {
      const double t = this->L[a] / this->S[a] + 0.5;
      if (std::fabs(t - std::round(t)) < 1e-5)
        this->L[a] += 2e-5 * this->S[a];
    }
  }

  // tau per unit length along the ray from the light to each stored point
  void MakeRatioField(const std::vector<float>& opticalDepth)
  {
    const RteLattice& lat = this->Lat;
    const int numLights = static_cast<int>(this->Problem_.lights.size());
    this->Field.nx = lat.nx;
    this->Field.ny = lat.ny;
    this->Field.nz = lat.nz;
    this->Field.ratio.resize(this->Problem_.StoredPoints());
    this->ForLayers(lat.nz, [&](int k) {
      for (int j = 0; j < lat.ny; ++j)
        for (int i = 0; i < lat.nx; ++i)
        {
          const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
          const double X[3] = { i * this->S[0], j * this->S[1], (k + lat.kGlobal) * this->S[2] };
          const double len = LengthInside(this->L, X, this->Lo, this->Hi);
          this->Field.ratio[p] = len > 1e-4
            ? opticalDepth[p * numLights + this->Light] / len
            : this->Problem_.extinction[p];
        }
    });
  }

  // the light's own cell (if this slab owns it) receives the whole emitted power
  void AddLightCell(CollidedResult& out) const
  {
    int c[3] = { 0, 0, 0 };
    bool inside = true;
    for (int a = 0; a < 3; ++a)
    {
      // in double first: a light far outside would overflow the int
      const double t = std::floor(this->L[a] / this->S[a] + 0.5) - (a == 2 ? this->KOffset : 0);
      inside = inside && t >= 0.0 && t < this->Dims[a];
      if (inside)
        c[a] = static_cast<int>(t);
    }
    if (inside)
      out.power[(static_cast<std::size_t>(c[2]) * this->Lat.ny + c[1]) * this->Lat.nx + c[0]] +=
        4.0 * M_PI * this->Phi0;
  }

  // solid angle times e^-tau over the sub-patch [u1, u2] x [v1, v2] (relative to the light)
  // of the plane at coordinate x (distance d): a sub-patch close to the light compared with
  // its size (where the solid angle crowds towards the foot of the perpendicular) is split in
  // four, up to 14 times; one more than a quarter of a mean free path across, up to 3 times
  // while its light is not negligible (tau < 20)
  double Patch(int a, int b, int c, double x, double d, double u1, double u2, double v1,
               double v2, int depth) const
  {
    const double* s = this->S;
    double X[3];
    X[a] = x;
    X[b] = this->L[b] + 0.5 * (u1 + u2);
    X[c] = this->L[c] + 0.5 * (v1 + v2);
    const double ratio = this->Field.At(X[0] / s[0], X[1] / s[1], X[2] / s[2] - this->KOffset);
    const double size = std::max(u2 - u1, v2 - v1);
    const double r = std::sqrt(d * d + 0.25 * (u1 + u2) * (u1 + u2) + 0.25 * (v1 + v2) * (v1 + v2));
    const double tau = LengthInside(this->L, X, this->Lo, this->Hi) * ratio;
    if (depth < 14 && (r < 2.0 * size || (depth < 3 && ratio * size > 0.25 && tau < 20.0)))
    {
      const double um = 0.5 * (u1 + u2), vm = 0.5 * (v1 + v2);
      return this->Patch(a, b, c, x, d, u1, um, v1, vm, depth + 1) +
        this->Patch(a, b, c, x, d, um, u2, v1, vm, depth + 1) +
        this->Patch(a, b, c, x, d, u1, um, vm, v2, depth + 1) +
        this->Patch(a, b, c, x, d, um, u2, vm, v2, depth + 1);
    }
    const double omega = RectangleSolidAngle(d, u1, u2, v1, v2);
    if (omega == 0.0)
      return 0.0;
    return omega * std::exp(-std::max(tau, 0.0));
  }

  // the flux along +a through one face (u along b, v along c) of the plane at x
  double FaceFlux(int a, int b, int c, double x, int u, int v) const
  {
    const double* s = this->S;
    const double d = x - this->L[a];
    const double vc = (v + (c == 2 ? this->KOffset : 0)) * s[c];
    const double uc = (u + (b == 2 ? this->KOffset : 0)) * s[b];
    const double du = uc - this->L[b], dv = vc - this->L[c];
    const double dist = std::sqrt(d * d + du * du + dv * dv) / std::max(s[b], s[c]);
    const int m = Subdivision(dist);
    const double hu = s[b] / m, hv = s[c] / m;
    double sum = 0.0;
    for (int q = 0; q < m; ++q)
    {
      const double v1 = dv - 0.5 * s[c] + q * hv;
      for (int o = 0; o < m; ++o)
      {
        const double u1 = du - 0.5 * s[b] + o * hu;
        sum += this->Patch(a, b, c, x, d, u1, u1 + hu, v1, v1 + hv, 0);
      }
    }
    return this->Phi0 * sum;
  }

  // flux[f][v][u] through every face of the planes normal to axis a, the planes shared out
  // among the pool's threads
  std::vector<double> FaceFluxes(int a) const
  {
    const int b = (a + 1) % 3, c = (a + 2) % 3; // the face's two in-plane axes
    const int planes = this->Dims[a] + 1;
    const std::size_t faces = static_cast<std::size_t>(this->Dims[b]) * this->Dims[c];
    std::vector<double> flux(static_cast<std::size_t>(planes) * faces, 0.0);
    this->ForLayers(planes, [&](int f) {
      const double x = (f - 0.5 + (a == 2 ? this->KOffset : 0)) * this->S[a];
      for (int v = 0; v < this->Dims[c]; ++v)
        for (int u = 0; u < this->Dims[b]; ++u)
          flux[static_cast<std::size_t>(f) * faces + static_cast<std::size_t>(v) * this->Dims[b] + u] =
            this->FaceFlux(a, b, c, x, u, v);
    });
    return flux;
  }

  // each face once: out of the cell below, into the cell above (each cell gathers its two
  // faces along a, the lower one first, as a pass over the faces in order adds them); the
  // domain's boundary faces count what escapes and what enters
  void DepositFaceFluxes(int a, const std::vector<double>& flux, CollidedResult& out) const
  {
    const RteLattice& lat = this->Lat;
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int* dims = this->Dims;
    const std::size_t faces = static_cast<std::size_t>(dims[b]) * dims[c];
    auto face = [&](int f, int u, int v) {
      return flux[static_cast<std::size_t>(f) * faces + static_cast<std::size_t>(v) * dims[b] + u];
    };
    this->ForLayers(lat.nz, [&](int k) {
      for (int j = 0; j < lat.ny; ++j)
        for (int i = 0; i < lat.nx; ++i)
        {
          const int idx[3] = { i, j, k };
          const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
          out.power[p] += face(idx[a], idx[b], idx[c]);
          out.power[p] -= face(idx[a] + 1, idx[b], idx[c]);
        }
    });
    // the boundary planes, face by face in order
    const int planes[2] = { 0, dims[a] };
    for (int f : planes)
    {
      const bool boundaryLow = a == 2 ? (f + this->KOffset == 0) : f == 0;
      const bool boundaryHigh = a == 2 ? (f + this->KOffset == lat.nzGlobal) : f == dims[a];
      for (int v = 0; v < dims[c]; ++v)
        for (int u = 0; u < dims[b]; ++u)
        {
          const double F = face(f, u, v);
          int idx[3];
          idx[b] = u;
          idx[c] = v;
          auto owned = [&](int along) {
            idx[a] = along;
            return idx[2] >= lat.kBegin && idx[2] < lat.kEnd;
          };
          if (f > 0 && boundaryHigh && owned(f - 1))
            (F > 0 ? out.escaped : out.entered) += std::fabs(F);
          if (f < dims[a] && boundaryLow && owned(f))
            (F < 0 ? out.escaped : out.entered) += std::fabs(F);
        }
    }
  }

  const Problem& Problem_;
  const RteLattice Lat;
  const int Light;
  double S[3];
  int Dims[3];
  int KOffset = 0;
  double Phi0 = 0.0;
  double L[3];
  double Lo[3], Hi[3];
  RatioField Field;
  mutable ThreadPool Pool;
};
} // namespace

CollidedResult CollidedPower(const Problem& problem, const std::vector<float>& opticalDepth,
                             int light)
{
  if (problem.StoredPoints() == 0)
    return CollidedResult{}; // a slab that owns no layers
  return CollidedCalculation(problem, opticalDepth, light).Run();
}

} // namespace rte
