#include "rte/Scenes.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

namespace rte
{
namespace
{
// Deterministic value noise in [0, 1] with a smooth (quintic) interpolant.
double Hash(int x, int y, int z)
{
  std::uint32_t h = static_cast<std::uint32_t>(x) * 374761393u +
    static_cast<std::uint32_t>(y) * 668265263u + static_cast<std::uint32_t>(z) * 2147483647u;
  h = (h ^ (h >> 13)) * 1274126177u;
  h ^= h >> 16;
  return (h & 0xffffff) / static_cast<double>(0xffffff);
}

double Fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

double ValueNoise(double x, double y, double z)
{
  const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y)),
            iz = static_cast<int>(std::floor(z));
  const double fx = Fade(x - ix), fy = Fade(y - iy), fz = Fade(z - iz);
  double c[2][2][2];
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int d = 0; d < 2; ++d)
        c[a][b][d] = Hash(ix + a, iy + b, iz + d);
  auto lerp = [](double u, double v, double t) { return u + t * (v - u); };
  const double x00 = lerp(c[0][0][0], c[1][0][0], fx), x10 = lerp(c[0][1][0], c[1][1][0], fx);
  const double x01 = lerp(c[0][0][1], c[1][0][1], fx), x11 = lerp(c[0][1][1], c[1][1][1], fx);
  return lerp(lerp(x00, x10, fy), lerp(x01, x11, fy), fz);
}

double Fbm(double x, double y, double z, int octaves)
{
  double sum = 0.0, amp = 0.5, norm = 0.0;
  for (int o = 0; o < octaves; ++o)
  {
    sum += amp * ValueNoise(x, y, z);
    norm += amp;
    amp *= 0.5;
    x *= 2.03;
    y *= 2.03;
    z *= 2.03;
  }
  return sum / norm;
}

double SmoothStep(double e0, double e1, double x)
{
  double t = std::min(1.0, std::max(0.0, (x - e0) / (e1 - e0)));
  return t * t * (3.0 - 2.0 * t);
}
} // namespace

const char* SceneKindName(SceneKind kind)
{
  switch (kind)
  {
    case SceneKind::Cloud: return "Cloud";
    case SceneKind::SmokePlume: return "SmokePlume";
    case SceneKind::TissuePhantom: return "TissuePhantom";
    case SceneKind::HomogeneousCube: return "HomogeneousCube";
  }
  return "Unknown";
}

Scene MakeScene(SceneKind kind, const SceneOptions& o)
{
  return MakeSceneLayers(kind, o, 0, o.dims[2]);
}

namespace
{
// the medium's coefficients at one point
struct PointMedium
{
  double sigma = 0.0, albedo = 0.0, g = 0.0;
};

// a few overlapping ellipsoidal puffs, eroded by fractal noise; (x, y, z) in [0, 1]
PointMedium CloudAt(double x, double y, double z, double spacing, int nz)
{
  const double puffs[4][4] = { { 0.50, 0.50, 0.45, 0.30 }, { 0.33, 0.45, 0.50, 0.22 },
    { 0.68, 0.55, 0.52, 0.22 }, { 0.52, 0.40, 0.68, 0.18 } };
  double shape = 0.0;
  for (const auto& q : puffs)
  {
    const double dx = (x - q[0]) / q[3], dy = (y - q[1]) / q[3], dz = (z - q[2]) / (q[3] * 0.9);
    shape = std::max(shape, 1.0 - std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  const double noise = Fbm(4.0 * x + 1.7, 4.0 * y + 3.1, 3.0 * z + 0.5, 4);
  const double density = SmoothStep(0.0, 0.35, shape + 0.45 * (noise - 0.5));
  PointMedium m;
  m.sigma = 0.35 * density / spacing * (64.0 / std::max(1, nz));
  m.albedo = 0.97;
  m.g = 0.6;
  return m;
}

// a wobbling column spreading with height, with noise
PointMedium SmokeAt(double x, double y, double z, double spacing, int nz)
{
  const double r0 = 0.06 + 0.25 * z; // spreading with height
  const double wob = 0.08 * std::sin(7.0 * z + 1.0);
  const double dx = x - 0.5 - wob, dy = y - 0.5;
  const double r = std::sqrt(dx * dx + dy * dy);
  const double noise = Fbm(6.0 * x, 6.0 * y, 5.0 * z - 2.0, 4);
  const double core = std::exp(-(r * r) / (r0 * r0)) * (1.0 - 0.6 * z);
  const double density = std::max(0.0, core * (0.6 + 0.8 * noise) - 0.15);
  PointMedium m;
  m.sigma = 0.5 * density / spacing * (64.0 / std::max(1, nz));
  m.albedo = 0.8;
  m.g = 0.3;
  return m;
}

// layers along z (top = high z): epidermis, dermis, subcutis, and an absorbing inclusion;
// coefficients in 1/mm, near-infrared-like orders of magnitude (not a tissue model to quote)
PointMedium TissueAt(double x, double y, double z)
{
  const double depth = 1.0 - z;
  double mua, mus, gg;
  if (depth < 0.08)
  {
    mua = 0.03; mus = 4.0; gg = 0.8;
  }
  else if (depth < 0.45)
  {
    mua = 0.015; mus = 2.5; gg = 0.85;
  }
  else
  {
    mua = 0.008; mus = 1.2; gg = 0.8;
  }
  const double dx = x - 0.55, dy = y - 0.5, dz = z - 0.45;
  if (dx * dx + dy * dy + dz * dz < 0.12 * 0.12)
  {
    mua = 0.1; mus = 2.0; gg = 0.85; // absorbing inclusion
  }
  PointMedium m;
  m.sigma = mua + mus; // world units are millimetres (spacing 0.1-0.25 mm suits)
  m.albedo = mus / (mua + mus);
  m.g = gg;
  return m;
}

PointMedium SceneMediumAt(SceneKind kind, const SceneOptions& o, double x, double y, double z)
{
  switch (kind)
  {
    case SceneKind::Cloud: return CloudAt(x, y, z, o.spacing, o.dims[2]);
    case SceneKind::SmokePlume: return SmokeAt(x, y, z, o.spacing, o.dims[2]);
    case SceneKind::TissuePhantom: return TissueAt(x, y, z);
    case SceneKind::HomogeneousCube: break;
  }
  PointMedium m;
  m.sigma = o.extinction;
  m.albedo = o.albedo;
  m.g = o.anisotropy;
  return m;
}

// the scene's light; ext is the grid's extent in world units
PointLight SceneLight(SceneKind kind, const SceneOptions& o, const double ext[3])
{
  PointLight light;
  light.power = o.lightPower;
  switch (kind)
  {
    case SceneKind::Cloud:
      // outside the cloud, in front, to the left and above: a lit flank and a shadowed one
      light.position = { { 0.25 * ext[0], -0.35 * ext[1], 0.80 * ext[2] } };
      light.power = 1000.0;
      break;
    case SceneKind::SmokePlume:
      light.position = { { 0.15 * ext[0], 0.35 * ext[1], 0.35 * ext[2] } };
      light.power = 100.0;
      break;
    case SceneKind::TissuePhantom:
      light.position = { { 0.45 * ext[0], 0.5 * ext[1], ext[2] } };
      light.power = 1.0;
      break;
    case SceneKind::HomogeneousCube:
      light.position = { { 0.5 * ext[0], 0.5 * ext[1], 0.5 * ext[2] } };
      break;
  }
  return light;
}
} // namespace

Scene MakeSceneLayers(SceneKind kind, const SceneOptions& o, int zBegin, int zEnd)
{
  Scene scene;
  scene.grid.dims = o.dims;
  scene.grid.spacing = { { o.spacing, o.spacing, o.spacing } };
  scene.grid.origin = { { 0.0, 0.0, 0.0 } };
  const int nx = o.dims[0], ny = o.dims[1], nz = o.dims[2];
  zBegin = std::max(0, std::min(zBegin, nz));
  zEnd = std::max(zBegin, std::min(zEnd, nz));
  const std::size_t n = static_cast<std::size_t>(nx) * ny * (zEnd - zBegin);
  Medium& m = scene.medium;
  m.firstLayer = zBegin;
  m.extinction.assign(n, 0.0f);
  m.albedo.assign(n, 0.0f);
  m.anisotropy.assign(n, 0.0f);
  // normalised coordinates in [0, 1] along each axis
  auto coord = [&](int i, int len) { return len > 1 ? static_cast<double>(i) / (len - 1) : 0.5; };
  auto fillLayers = [&](int kBegin, int kEnd) {
    for (int k = kBegin; k < kEnd; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
        {
          const std::size_t p = (static_cast<std::size_t>(k - zBegin) * ny + j) * nx + i;
          const PointMedium v = SceneMediumAt(kind, o, coord(i, nx), coord(j, ny), coord(k, nz));
          m.extinction[p] = static_cast<float>(v.sigma);
          m.albedo[p] = static_cast<float>(v.albedo);
          m.anisotropy[p] = static_cast<float>(v.g);
        }
  };
  // layers in parallel: large grids (512^3) are generated in seconds rather than a minute
  const int layers = zEnd - zBegin;
  const int threads =
    std::max(1, std::min(layers, static_cast<int>(std::thread::hardware_concurrency())));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back(fillLayers, zBegin + layers * t / threads, zBegin + layers * (t + 1) / threads);
  for (std::thread& t : pool)
    t.join();
  const double ext[3] = { (nx - 1) * o.spacing, (ny - 1) * o.spacing, (nz - 1) * o.spacing };
  scene.lights.push_back(SceneLight(kind, o, ext));
  return scene;
}

} // namespace rte

namespace rte
{
std::array<int, 3> RefinedDims(const std::array<int, 3>& dims, double factor)
{
  std::array<int, 3> out = dims;
  for (int c = 0; c < 3; ++c)
  {
    out[c] = dims[c] <= 1 ? dims[c] : std::max(2, static_cast<int>(std::lround(dims[c] * factor)));
  }
  return out;
}

Scene ResampleScene(const Scene& s, const std::array<int, 3>& dims)
{
  // Voxel convention: point i stands for the cell [x_i - h/2, x_i + h/2], so the grid covers
  // [origin - h/2, origin + (n - 1/2) h]; the refined grid covers the same box with n' cells.
  Scene r;
  r.lights = s.lights;
  const GridGeometry& g = s.grid;
  r.grid.dims = dims;
  for (int c = 0; c < 3; ++c)
  {
    if (dims[c] > 1 && g.dims[c] > 1)
    {
      r.grid.spacing[c] = g.spacing[c] * g.dims[c] / static_cast<double>(dims[c]);
      r.grid.origin[c] = g.origin[c] - 0.5 * g.spacing[c] + 0.5 * r.grid.spacing[c];
    }
    else
    {
      r.grid.spacing[c] = g.spacing[c];
      r.grid.origin[c] = g.origin[c];
    }
  }
  r.medium.uniformAlbedo = s.medium.uniformAlbedo;
  r.medium.uniformAnisotropy = s.medium.uniformAnisotropy;
  const std::size_t n = r.grid.PointCount();
  r.medium.extinction.resize(n);
  if (!s.medium.albedo.empty())
    r.medium.albedo.resize(n);
  if (!s.medium.anisotropy.empty())
    r.medium.anisotropy.resize(n);
  auto at = [&](const std::vector<float>& f, int i, int j, int k) {
    return f[(static_cast<std::size_t>(k) * g.dims[1] + j) * g.dims[0] + i];
  };
  std::size_t p = 0;
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i, ++p)
      {
        // the new point in the source grid's index space (held at the outer points beyond
        // them), its cell and weights
        const int idx[3] = { i, j, k };
        int i0[3];
        double w[3];
        for (int c = 0; c < 3; ++c)
        {
          const double world = r.grid.origin[c] + idx[c] * r.grid.spacing[c];
          const double x = std::min(std::max((world - g.origin[c]) / g.spacing[c], 0.0),
            static_cast<double>(g.dims[c] - 1));
          i0[c] = std::min(static_cast<int>(std::floor(x)), std::max(0, g.dims[c] - 2));
          w[c] = g.dims[c] > 1 ? x - i0[c] : 0.0;
        }
        auto lerp = [&](const std::vector<float>& f) {
          double v = 0.0;
          for (int c = 0; c < 8; ++c)
          {
            const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
            const double wt = (dx ? w[0] : 1 - w[0]) * (dy ? w[1] : 1 - w[1]) * (dz ? w[2] : 1 - w[2]);
            if (wt == 0.0)
              continue;
            v += wt * at(f, std::min(i0[0] + dx, g.dims[0] - 1), std::min(i0[1] + dy, g.dims[1] - 1),
                   std::min(i0[2] + dz, g.dims[2] - 1));
          }
          return static_cast<float>(v);
        };
        r.medium.extinction[p] = lerp(s.medium.extinction);
        // a convex combination of values in [0, 1]: only float rounding can leave the range
        if (!s.medium.albedo.empty())
          r.medium.albedo[p] = std::min(1.0f, std::max(0.0f, lerp(s.medium.albedo)));
        if (!s.medium.anisotropy.empty())
          r.medium.anisotropy[p] = lerp(s.medium.anisotropy);
      }
  return r;
}
} // namespace rte
