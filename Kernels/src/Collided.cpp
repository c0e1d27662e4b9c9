#include "rte/Collided.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <thread>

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

CollidedResult CollidedPower(const Problem& problem, const std::vector<float>& opticalDepth,
                             int light)
{
  const RteLattice lat = problem.lattice;
  const int numLights = static_cast<int>(problem.lights.size());
  const std::size_t n = problem.StoredPoints();
  const double s[3] = { lat.sx, lat.sy, lat.sz };
  const int dims[3] = { lat.nx, lat.ny, lat.nz };
  CollidedResult out;
  if (n == 0)
  {
    return out; // a slab that owns no layers
  }
  const RteLight& l = problem.lights[static_cast<std::size_t>(light)];
  const double phi0 = l.intensity;
  // the light in global solver coordinates; one lying on a face plane is moved just inside
  // the cell above the plane, so that its power is counted in exactly one cell
  double L[3] = { l.x, l.y, l.z };
  for (int a = 0; a < 3; ++a)
  {
    const double t = L[a] / s[a] + 0.5;
    if (std::fabs(t - std::round(t)) < 1e-5)
    {
      L[a] += 2e-5 * s[a];
    }
  }
  // the domain box (global solver coordinates)
  const double lo[3] = { -0.5 * s[0], -0.5 * s[1], -0.5 * s[2] };
  const double hi[3] = { (lat.nx - 0.5) * s[0], (lat.ny - 0.5) * s[1], (lat.nzGlobal - 0.5) * s[2] };
  RatioField field;
  field.nx = lat.nx;
  field.ny = lat.ny;
  field.nz = lat.nz;
  field.ratio.resize(n);
  for (int k = 0; k < lat.nz; ++k)
    for (int j = 0; j < lat.ny; ++j)
      for (int i = 0; i < lat.nx; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * lat.ny + j) * lat.nx + i;
        const double X[3] = { i * s[0], j * s[1], (k + lat.kGlobal) * s[2] };
        const double len = LengthInside(L, X, lo, hi);
        field.ratio[p] = len > 1e-4 ? opticalDepth[p * numLights + light] / len : problem.extinction[p];
      }
  const int kOffset = lat.kGlobal;
  const double zGlobalPlanes = lat.nzGlobal; // z planes of the domain: 0 and nzGlobal

  out.power.assign(n, 0.0);
  // the light's own cell
  {
    int c[3] = { 0, 0, 0 };
    bool inside = true;
    for (int a = 0; a < 3; ++a)
    {
      // in double first: a light far outside would overflow the int
      const double t = std::floor(L[a] / s[a] + 0.5) - (a == 2 ? kOffset : 0);
      inside = inside && t >= 0.0 && t < dims[a];
      if (inside)
        c[a] = static_cast<int>(t);
    }
    if (inside)
    {
      out.power[(static_cast<std::size_t>(c[2]) * lat.ny + c[1]) * lat.nx + c[0]] += 4.0 * M_PI * phi0;
    }
  }
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  for (int a = 0; a < 3; ++a)
  {
    const int b = (a + 1) % 3, c = (a + 2) % 3; // the face's two in-plane axes
    const int planes = dims[a] + 1;
    // flux[f][v][u]: along +a through face (u along b, v along c) of plane f
    const std::size_t faces = static_cast<std::size_t>(dims[b]) * dims[c];
    std::vector<double> flux(static_cast<std::size_t>(planes) * faces, 0.0);
    std::atomic<int> next(0);
    // solid angle times e^-tau over the sub-patch [u1, u2] x [v1, v2] (relative to the light)
    // of the plane at coordinate x (distance d): a sub-patch close to the light compared with
    // its size (where the solid angle crowds towards the foot of the perpendicular) is split in
    // four, up to 14 times; one more than a quarter of a mean free path across, up to 3 times
    // while its light is not negligible (tau < 20)
    std::function<double(int, int, int, double, double, double, double, double, double, int)> patch =
      [&](int a, int b, int c, double x, double d, double u1, double u2, double v1, double v2,
          int depth) -> double {
      double X[3];
      X[a] = x;
      X[b] = L[b] + 0.5 * (u1 + u2);
      X[c] = L[c] + 0.5 * (v1 + v2);
      const double ratio = field.At(X[0] / s[0], X[1] / s[1], X[2] / s[2] - kOffset);
      const double size = std::max(u2 - u1, v2 - v1);
      const double r = std::sqrt(d * d + 0.25 * (u1 + u2) * (u1 + u2) + 0.25 * (v1 + v2) * (v1 + v2));
      const double tau = LengthInside(L, X, lo, hi) * ratio;
      if (depth < 14 && (r < 2.0 * size || (depth < 3 && ratio * size > 0.25 && tau < 20.0)))
      {
        const double um = 0.5 * (u1 + u2), vm = 0.5 * (v1 + v2);
        return patch(a, b, c, x, d, u1, um, v1, vm, depth + 1) +
          patch(a, b, c, x, d, um, u2, v1, vm, depth + 1) +
          patch(a, b, c, x, d, u1, um, vm, v2, depth + 1) +
          patch(a, b, c, x, d, um, u2, vm, v2, depth + 1);
      }
      const double omega = RectangleSolidAngle(d, u1, u2, v1, v2);
      if (omega == 0.0)
        return 0.0;
      return omega * std::exp(-std::max(tau, 0.0));
    };
    auto work = [&]() {
      for (int f; (f = next.fetch_add(1)) < planes;)
      {
        const double x = (f - 0.5 + (a == 2 ? kOffset : 0)) * s[a];
        const double d = x - L[a];
        for (int v = 0; v < dims[c]; ++v)
        {
          const double vc = (v + (c == 2 ? kOffset : 0)) * s[c];
          for (int u = 0; u < dims[b]; ++u)
          {
            const double uc = (u + (b == 2 ? kOffset : 0)) * s[b];
            const double du = uc - L[b], dv = vc - L[c];
            const double dist = std::sqrt(d * d + du * du + dv * dv) /
              std::max(s[b], s[c]);
            const int m = Subdivision(dist);
            const double hu = s[b] / m, hv = s[c] / m;
            double sum = 0.0;
            for (int q = 0; q < m; ++q)
            {
              const double v1 = dv - 0.5 * s[c] + q * hv;
              for (int o = 0; o < m; ++o)
              {
                const double u1 = du - 0.5 * s[b] + o * hu;
                sum += patch(a, b, c, x, d, u1, u1 + hu, v1, v1 + hv, 0);
              }
            }
            flux[static_cast<std::size_t>(f) * faces + static_cast<std::size_t>(v) * dims[b] + u] =
              phi0 * sum;
          }
        }
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < hw; ++t)
      pool.emplace_back(work);
    work();
    for (std::thread& t : pool)
      t.join();
    // each face once: out of the cell below, into the cell above
    for (int f = 0; f < planes; ++f)
    {
      const bool boundaryLow = a == 2 ? (f + kOffset == 0) : f == 0;
      const bool boundaryHigh = a == 2 ? (f + kOffset == static_cast<int>(zGlobalPlanes)) : f == dims[a];
      for (int v = 0; v < dims[c]; ++v)
        for (int u = 0; u < dims[b]; ++u)
        {
          const double F = flux[static_cast<std::size_t>(f) * faces + static_cast<std::size_t>(v) * dims[b] + u];
          int idx[3];
          idx[b] = u;
          idx[c] = v;
          auto cell = [&](int along) {
            idx[a] = along;
            return (static_cast<std::size_t>(idx[2]) * lat.ny + idx[1]) * lat.nx + idx[0];
          };
          auto owned = [&](int along) {
            idx[a] = along;
            return idx[2] >= lat.kBegin && idx[2] < lat.kEnd;
          };
          if (f > 0)
          {
            out.power[cell(f - 1)] -= F;
            if (boundaryHigh && owned(f - 1))
              (F > 0 ? out.escaped : out.entered) += std::fabs(F);
          }
          if (f < dims[a])
          {
            out.power[cell(f)] += F;
            if (boundaryLow && owned(f))
              (F < 0 ? out.escaped : out.entered) += std::fabs(F);
          }
        }
    }
  }
  // rounding can leave a cell of a vacuum or an unlit corner a hair below zero
  for (double& p : out.power)
  {
    p = std::max(p, 0.0);
  }
  return out;
}

} // namespace rte
