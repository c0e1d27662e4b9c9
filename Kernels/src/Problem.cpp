#include "rte/Problem.h"

#include "rte/PhaseTable.h"

#include "cpu/ThreadPool.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace rte
{

const char* ErrorCodeName(ErrorCode code)
{
  switch (code)
  {
    case ErrorCode::Ok: return "Ok";
    case ErrorCode::EmptyGrid: return "EmptyGrid";
    case ErrorCode::InvalidSpacing: return "InvalidSpacing";
    case ErrorCode::InvalidExtinction: return "InvalidExtinction";
    case ErrorCode::InvalidAlbedo: return "InvalidAlbedo";
    case ErrorCode::InvalidAnisotropy: return "InvalidAnisotropy";
    case ErrorCode::NoLights: return "NoLights";
    case ErrorCode::InvalidLight: return "InvalidLight";
    case ErrorCode::InvalidProperty: return "InvalidProperty";
    case ErrorCode::InvalidState: return "InvalidState";
    case ErrorCode::OutOfMemory: return "OutOfMemory";
    case ErrorCode::BackendUnavailable: return "BackendUnavailable";
    case ErrorCode::BackendError: return "BackendError";
    case ErrorCode::Aborted: return "Aborted";
    case ErrorCode::NotConverged: return "NotConverged";
    case ErrorCode::CommunicationError: return "CommunicationError";
  }
  return "Unknown";
}

namespace
{
std::string PointName(const GridGeometry& grid, int firstLayer, std::size_t p)
{
  std::size_t nx = grid.dims[0], ny = grid.dims[1];
  std::ostringstream s;
  s << "point (i,j,k) = (" << p % nx << "," << (p / nx) % ny << ","
    << p / (nx * ny) + firstLayer << ")";
  return s.str();
}

std::string Num(double v)
{
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

// dimensions, spacing, origin, anisotropy of the spacing, size
Status ValidateGrid(const GridGeometry& grid)
{
  for (int c = 0; c < 3; ++c)
  {
    if (grid.dims[c] < 1)
    {
      return Status::Error(ErrorCode::EmptyGrid,
        "the grid is empty: dimensions are (" + std::to_string(grid.dims[0]) + ", " +
          std::to_string(grid.dims[1]) + ", " + std::to_string(grid.dims[2]) +
          "); every dimension must be at least 1");
    }
    if (!(grid.spacing[c] > 0.0) || !std::isfinite(grid.spacing[c]))
    {
      return Status::Error(ErrorCode::InvalidSpacing,
        "spacing[" + std::to_string(c) + "] is " + Num(grid.spacing[c]) +
          ": the grid spacing must be finite and > 0");
    }
    if (!std::isfinite(grid.origin[c]))
    {
      return Status::Error(ErrorCode::InvalidSpacing,
        "origin[" + std::to_string(c) + "] is " + Num(grid.origin[c]) + ": must be finite");
    }
  }
  {
    // The solver's unit of length is the smallest spacing; lattice steps along the other axes
    // are the spacing ratios, and squared distances and voxel volumes are formed in single
    // precision. Beyond a ratio of 1000 the twelve FCC directions no longer sample the sphere
    // (and products of such steps leave the float range): resample the volume instead.
    const double lo = grid.SmallestSpacing();
    const double hi = std::max(grid.spacing[0], std::max(grid.spacing[1], grid.spacing[2]));
    if (hi / lo > 1000.0)
    {
      return Status::Error(ErrorCode::InvalidSpacing,
        "spacing is (" + Num(grid.spacing[0]) + ", " + Num(grid.spacing[1]) + ", " +
          Num(grid.spacing[2]) + "): the ratio of the largest to the smallest spacing is " +
          Num(hi / lo) + ", more than 1000; resample the volume to a less anisotropic grid");
    }
  }
  const double maxPoints = static_cast<double>(std::numeric_limits<int>::max()) * 64.0;
  if (static_cast<double>(grid.dims[0]) * grid.dims[1] * grid.dims[2] > maxPoints)
  {
    return Status::Error(ErrorCode::EmptyGrid,
      "the grid has " + Num(static_cast<double>(grid.dims[0]) * grid.dims[1] * grid.dims[2]) +
        " points, more than the solver indexes (" + Num(maxPoints) + "); split or resample it");
  }
  return Status::Success();
}

// whole layers of finite, non-negative extinction inside the grid, within the float range
Status ValidateExtinction(const GridGeometry& grid, const Medium& m)
{
  const double lengthScale = grid.SmallestSpacing();
  const std::size_t layer = static_cast<std::size_t>(grid.dims[0]) * grid.dims[1];
  const std::size_t layers = m.extinction.size() / layer;
  if (m.extinction.size() % layer != 0 || m.firstLayer < 0 ||
    m.firstLayer + static_cast<long long>(layers) > grid.dims[2])
  {
    return Status::Error(ErrorCode::InvalidExtinction,
      "extinction has " + std::to_string(m.extinction.size()) + " values: not whole layers of " +
        std::to_string(layer) + " points from layer " + std::to_string(m.firstLayer) +
        " inside the grid's " + std::to_string(grid.dims[2]) + " layers");
  }
  const std::size_t n = m.extinction.size();
  for (std::size_t p = 0; p < n; ++p)
  {
    float v = m.extinction[p];
    if (!std::isfinite(v) || v < 0.0f)
    {
      return Status::Error(ErrorCode::InvalidExtinction,
        "extinction (sigma_t) at " + PointName(grid, m.firstLayer, p) + " is " + Num(v) +
          ": it must be finite and >= 0");
    }
    if (!std::isfinite(static_cast<double>(v) * lengthScale) ||
      static_cast<double>(v) * lengthScale > 1.0e30)
    {
      return Status::Error(ErrorCode::InvalidExtinction,
        "extinction (sigma_t) at " + PointName(grid, m.firstLayer, p) + " is " + Num(v) +
          ": its optical thickness per grid step (" + Num(v * lengthScale) +
          ") is beyond the float range the solver works in");
    }
  }
  return Status::Success();
}

// one albedo per point in [0, 1], or a uniform one
Status ValidateAlbedo(const GridGeometry& grid, const Medium& m)
{
  const std::size_t n = m.extinction.size();
  if (!m.albedo.empty() && m.albedo.size() != n)
  {
    return Status::Error(ErrorCode::InvalidAlbedo,
      "albedo has " + std::to_string(m.albedo.size()) + " values for " + std::to_string(n) +
        " grid points");
  }
  for (std::size_t p = 0; p < m.albedo.size(); ++p)
  {
    float v = m.albedo[p];
    if (!std::isfinite(v) || v < 0.0f || v > 1.0f)
    {
      return Status::Error(ErrorCode::InvalidAlbedo,
        "albedo at " + PointName(grid, m.firstLayer, p) + " is " + Num(v) + ": it must be in [0, 1]");
    }
  }
  if (m.albedo.empty() &&
    (!std::isfinite(m.uniformAlbedo) || m.uniformAlbedo < 0.0f || m.uniformAlbedo > 1.0f))
  {
    return Status::Error(ErrorCode::InvalidAlbedo,
      "Albedo is " + Num(m.uniformAlbedo) + ": it must be in [0, 1]");
  }
  return Status::Success();
}

// one Henyey-Greenstein g per point with |g| < 1, or a uniform one
Status ValidateAnisotropy(const GridGeometry& grid, const Medium& m)
{
  const std::size_t n = m.extinction.size();
  if (!m.anisotropy.empty() && m.anisotropy.size() != n)
  {
    return Status::Error(ErrorCode::InvalidAnisotropy,
      "anisotropy has " + std::to_string(m.anisotropy.size()) + " values for " +
        std::to_string(n) + " grid points");
  }
  for (std::size_t p = 0; p < m.anisotropy.size(); ++p)
  {
    float v = m.anisotropy[p];
    if (!std::isfinite(v) || !(std::fabs(v) < 1.0f))
    {
      return Status::Error(ErrorCode::InvalidAnisotropy,
        "anisotropy (Henyey-Greenstein g) at " + PointName(grid, m.firstLayer, p) + " is " + Num(v) +
          ": it must satisfy |g| < 1");
    }
  }
  if (m.anisotropy.empty() &&
    (!std::isfinite(m.uniformAnisotropy) || !(std::fabs(m.uniformAnisotropy) < 1.0f)))
  {
    return Status::Error(ErrorCode::InvalidAnisotropy,
      "Anisotropy is " + Num(m.uniformAnisotropy) + ": it must satisfy |g| < 1");
  }
  return Status::Success();
}

// at least one light; finite positions not absurdly far away; finite, non-negative powers
Status ValidateLights(const GridGeometry& grid, const std::vector<PointLight>& lights)
{
  const double lengthScale = grid.SmallestSpacing();
  if (lights.empty())
  {
    return Status::Error(ErrorCode::NoLights, "the scene has no light: add at least one light");
  }
  for (std::size_t l = 0; l < lights.size(); ++l)
  {
    const PointLight& light = lights[l];
    for (int c = 0; c < 3; ++c)
    {
      if (!std::isfinite(light.position[c]))
      {
        return Status::Error(ErrorCode::InvalidLight,
          "light " + std::to_string(l) + " position[" + std::to_string(c) + "] is " +
            Num(light.position[c]) + ": it must be finite");
      }
      double rel = (light.position[c] - grid.origin[c]) / lengthScale;
      if (!(std::fabs(rel) < 1.0e15)) // squared distances stay inside the float range
      {
        return Status::Error(ErrorCode::InvalidLight,
          "light " + std::to_string(l) + " position[" + std::to_string(c) + "] is " +
            Num(light.position[c]) + ": more than 1e15 grid steps from the volume's origin");
      }
    }
    if (!std::isfinite(light.power) || light.power < 0.0)
    {
      return Status::Error(ErrorCode::InvalidLight,
        "light " + std::to_string(l) + " power is " + Num(light.power) +
          ": it must be finite and >= 0");
    }
  }
  return Status::Success();
}

// The solver works in units of the smallest spacing and the largest power, and writes
// fluences (power / length^2) as float: their unit power / h^2 must sit well inside the float
// range (FLT_MAX 3.4e38, FLT_MIN 1.2e-38), with room for the peak next to a light and for
// sums over the grid. Outside it the outputs would be inf or flush to 0 without a word.
Status ValidateFluenceUnit(const GridGeometry& grid, const std::vector<PointLight>& lights)
{
  const double lengthScale = grid.SmallestSpacing();
  double maxPower = 0.0;
  std::size_t brightest = 0;
  for (std::size_t l = 0; l < lights.size(); ++l)
    if (lights[l].power > maxPower)
    {
      maxPower = lights[l].power;
      brightest = l;
    }
  if (maxPower > 0.0)
  {
    const double unit = maxPower / lengthScale / lengthScale;
    if (!(unit <= kMaxFluenceUnit) || !(unit >= kMinFluenceUnit))
    {
      return Status::Error(ErrorCode::InvalidLight,
        "light " + std::to_string(brightest) + " power is " + Num(maxPower) + " with a grid spacing of " +
          Num(lengthScale) + ": fluences of order power / spacing^2 = " + Num(unit) +
          " are outside the range the float outputs hold (" + Num(kMinFluenceUnit) + " .. " +
          Num(kMaxFluenceUnit) + "); change the units of LightPower or of the spacing (e.g. mm instead of m)");
    }
  }
  return Status::Success();
}
} // namespace

Status ValidateScene(const Scene& scene)
{
  Status s = ValidateGrid(scene.grid);
  if (s)
    s = ValidateExtinction(scene.grid, scene.medium);
  if (s)
    s = ValidateAlbedo(scene.grid, scene.medium);
  if (s)
    s = ValidateAnisotropy(scene.grid, scene.medium);
  if (s)
    s = ValidateLights(scene.grid, scene.lights);
  if (s)
    s = ValidateFluenceUnit(scene.grid, scene.lights);
  return s;
}

namespace
{
// sigma_t, albedo and g at point p of a medium, uniform values included
float MediumAlbedo(const Medium& m, std::size_t p)
{
  return m.albedo.empty() ? m.uniformAlbedo : m.albedo[p];
}
float MediumAnisotropy(const Medium& m, std::size_t p)
{
  return m.anisotropy.empty() ? m.uniformAnisotropy : m.anisotropy[p];
}
} // namespace

double MaxForwardAnisotropy(const Medium& medium)
{
  double g = 0.0;
  for (std::size_t p = 0; p < medium.extinction.size(); ++p)
    if (medium.extinction[p] > 0.0f && MediumAlbedo(medium, p) > 0.0f)
      g = std::max(g, static_cast<double>(MediumAnisotropy(medium, p)));
  return g;
}

void ApplyTransportCorrection(Medium& medium)
{
  const std::size_t n = medium.extinction.size();
  std::vector<float> albedo(n), anisotropy(n, 0.0f);
  for (std::size_t p = 0; p < n; ++p)
  {
    const double a = MediumAlbedo(medium, p);
    const double g = MediumAnisotropy(medium, p);
    if (g > 0.0 && a > 0.0 && medium.extinction[p] > 0.0f)
    {
      const double keep = 1.0 - a * g; // > 0: a <= 1, g < 1
      medium.extinction[p] = static_cast<float>(medium.extinction[p] * keep);
      albedo[p] = static_cast<float>(a * (1.0 - g) / keep);
    }
    else
    {
      albedo[p] = static_cast<float>(a);
      anisotropy[p] = static_cast<float>(g);
    }
  }
  medium.albedo.swap(albedo);
  medium.anisotropy.swap(anisotropy);
}

double MaxOpticalThicknessPerStep(const Problem& problem)
{
  float m = 0.0f;
  for (float v : problem.extinction)
    m = std::max(m, v);
  return m;
}

namespace
{
// The lattice of the stored layers [storedBegin, storedEnd) of the slab (ghost layers included)
void SetLattice(const GridGeometry& grid, const Slab& slab, int storedBegin, int storedEnd,
                Problem& problem)
{
  RteLattice& lat = problem.lattice;
  const int ghostLow = slab.zBegin - storedBegin;
  lat.nx = grid.dims[0];
  lat.ny = grid.dims[1];
  lat.nz = storedEnd - storedBegin;
  lat.kBegin = ghostLow;
  lat.kEnd = ghostLow + (slab.zEnd - slab.zBegin);
  lat.kGlobal = storedBegin;
  lat.nzGlobal = grid.dims[2];
  lat.sx = static_cast<float>(grid.spacing[0] / problem.lengthScale);
  lat.sy = static_cast<float>(grid.spacing[1] / problem.lengthScale);
  lat.sz = static_cast<float>(grid.spacing[2] / problem.lengthScale);
}

// sigma_t (per unit of the smallest spacing), albedo and g of `stored` points from the medium's
// value `first` on; g as one value when it is the same everywhere (saves a field in the
// iteration)
Status CopyMedium(const Medium& m, std::size_t first, std::size_t stored, Problem& problem)
{
  try
  {
    problem.extinction.resize(stored);
    problem.albedo.resize(stored);
    // on the host's threads (each point written by one thread: the same values for any count)
    ThreadPool pool(ThreadPool::DefaultThreads(0));
    pool.ParallelFor(stored, 16384, [&](std::size_t b0, std::size_t b1, int) {
      for (std::size_t p = b0; p < b1; ++p)
      {
        problem.extinction[p] =
          static_cast<float>(static_cast<double>(m.extinction[first + p]) * problem.lengthScale);
        problem.albedo[p] = m.albedo.empty() ? m.uniformAlbedo : m.albedo[first + p];
      }
    });
    bool uniform = true;
    float g0 = (m.anisotropy.empty() || stored == 0) ? m.uniformAnisotropy : m.anisotropy[first];
    for (float g : m.anisotropy)
    {
      if (g != g0)
      {
        uniform = false;
        break;
      }
    }
    problem.uniformAnisotropy = uniform;
    problem.isotropic = uniform && g0 == 0.0f;
    if (uniform)
    {
      problem.anisotropy.assign(1, g0);
    }
    else
    {
      problem.anisotropy.assign(m.anisotropy.begin() + first, m.anisotropy.begin() + first + stored);
    }
  }
  catch (const std::bad_alloc&)
  {
    return Status::Error(ErrorCode::OutOfMemory,
      "could not allocate the medium fields for " + std::to_string(stored) + " points");
  }
  return Status::Success();
}

// the lights in solver units: positions from the grid's origin in smallest spacings,
// intensities (power / 4 pi) relative to the strongest light's power
void AddSolverLights(const Scene& scene, Problem& problem)
{
  const GridGeometry& grid = scene.grid;
  for (const PointLight& l : scene.lights)
  {
    RteLight s;
    s.x = static_cast<float>((l.position[0] - grid.origin[0]) / problem.lengthScale);
    s.y = static_cast<float>((l.position[1] - grid.origin[1]) / problem.lengthScale);
    s.z = static_cast<float>((l.position[2] - grid.origin[2]) / problem.lengthScale);
    s.intensity = static_cast<float>(l.power / problem.powerScale / (4.0 * M_PI));
    problem.lights.push_back(s);
  }
}
} // namespace

Status MakeProblem(const Scene& scene, const Slab& slabIn, Problem& problem)
{
  const GridGeometry& grid = scene.grid;
  const int nz = grid.dims[2];
  Slab slab = slabIn;
  if (slab.zEnd < 0)
  {
    slab.zEnd = nz;
  }
  if (slab.zBegin < 0 || slab.zBegin > slab.zEnd || slab.zEnd > nz)
  {
    return Status::Error(ErrorCode::InvalidState,
      "slab z range [" + std::to_string(slab.zBegin) + ", " + std::to_string(slab.zEnd) +
        ") is not inside [0, " + std::to_string(nz) + ")");
  }
  // a slab that owns nothing (more ranks than layers) stores nothing
  const bool empty = slab.zEnd == slab.zBegin;
  const int ghostLow = !empty && slab.zBegin > 0 ? 1 : 0;
  const int ghostHigh = !empty && slab.zEnd < nz ? 1 : 0;
  const int storedBegin = slab.zBegin - ghostLow;
  const int storedEnd = slab.zEnd + ghostHigh;

  problem = Problem();
  problem.grid = grid;
  problem.lengthScale = grid.SmallestSpacing();
  double maxPower = 0.0;
  for (const PointLight& l : scene.lights)
  {
    maxPower = std::max(maxPower, l.power);
  }
  problem.powerScale = maxPower > 0.0 ? maxPower : 1.0;
  SetLattice(grid, slab, storedBegin, storedEnd, problem);

  const std::size_t layer = problem.LayerPoints();
  const std::size_t stored = layer * static_cast<std::size_t>(problem.lattice.nz);
  const Medium& m = scene.medium;
  const int mediumLayers = static_cast<int>(m.extinction.size() / layer);
  if (!empty && (storedBegin < m.firstLayer || storedEnd > m.firstLayer + mediumLayers))
  {
    return Status::Error(ErrorCode::InvalidState,
      "the medium holds layers [" + std::to_string(m.firstLayer) + ", " +
        std::to_string(m.firstLayer + mediumLayers) + ") but the slab needs [" +
        std::to_string(storedBegin) + ", " + std::to_string(storedEnd) + ")");
  }
  const std::size_t first = empty ? 0 : layer * static_cast<std::size_t>(storedBegin - m.firstLayer);
  const Status st = CopyMedium(m, first, stored, problem);
  if (!st)
    return st;
  AddSolverLights(scene, problem);
  problem.phaseTable = PhaseTable();
  return Status::Success();
}

MemoryEstimate EstimateMemory(std::size_t storedPoints, std::size_t globalPoints, int numLights)
{
  MemoryEstimate e;
  const std::size_t f = sizeof(float);
  const std::size_t medium = 3 * f; // sigma_t, albedo, anisotropy
  e.initialApproximation = storedPoints * (medium + f /*direct*/ + numLights * f /*tau*/ +
                                            2 * RTE_NUM_DIRS * f /*Q, guess*/) +
    globalPoints * 2 * f /*march field*/;
  e.iteration = storedPoints * (medium + 3 * f /*opacities (CPU cache)*/ +
                                3 * f /*thick-step in-scatter weights (CPU cache)*/ +
                                3 * RTE_NUM_DIRS * f /*two buffers and Q*/);
  e.render = storedPoints * (medium + numLights * f + f /*media towards eye*/);
  return e;
}

} // namespace rte
