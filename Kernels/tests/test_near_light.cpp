// Near-light scattering (InitialApproximationOptions::nearLightCells, issue 13): the first
// collisions next to the light scattered by virtual point lights instead of the lattice.
//  1. the virtual lights: 1 for a light on a lattice point and 8 at a cell corner (nearLightCells
//     0), 27 for nearLightCells 1; their share of the scattered power in (0, 1);
//  2. the once-scattered fluence against a closed form that shares no code with the solver: a
//     light on a lattice point in a homogeneous medium, nearLightCells 0: one virtual light of
//     power albedo x (the light's collisions in its cell, by an independent ray quadrature) at
//     the light; its cell-averaged uncollided fluence P e^(-sigma r) / (4 pi r^2) (a 10^3-point
//     midpoint rule over each cell) at r = 3, 5, 8 on the axes and diagonals, to 1 %;
//  3. conservation: the virtual lights' collisions (sigma_t phi_1 V summed) equal their power
//     (nothing escapes from the centre of a cube 12 mean free paths across: e^-12), and the
//     lattice's scattered source lost exactly the absorbed part of them (1 - albedo), to 1e-3;
//  4. distributed: a light at a cell corner on the boundary between two slabs (its 8 near cells
//     in both), 2 and 3 slabs at K = 1 and 4 against one slab, media fluence to 1e-5, and the
//     off setting differs (the option reaches the slabs).
#include "Check.h"
#include "rte/Backend.h"
#include "rte/Compare.h"
#include "rte/Slabs.h"
#include "rte/Stages.h"

#include <cmath>
#include <cstdio>
#include <vector>

namespace
{
// (1/4pi) x the solid angle weighted collisions of a point light at L in the unit cube around c
// (homogeneous sigma): 1 - the escape probability, by 4e6 Fibonacci directions.
double OwnCellCollisions(const double* L, const int* c, double sigma)
{
  const int n = 4000000;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  double sum = 0.0;
  for (int s = 0; s < n; ++s)
  {
    const double z = 1.0 - 2.0 * (s + 0.5) / n, r = std::sqrt(1.0 - z * z);
    const double d[3] = { r * std::cos(golden * s), r * std::sin(golden * s), z };
    double b = 1e300;
    for (int k = 0; k < 3; ++k)
      if (std::fabs(d[k]) > 1e-15)
      {
        const double lo = c[k] - 0.5 - L[k], hi = c[k] + 0.5 - L[k];
        b = std::min(b, std::max(lo / d[k], hi / d[k]));
      }
    sum += 1.0 - std::exp(-sigma * b);
  }
  return sum / n;
}

// the average over the unit cube around x of P e^(-sigma r) / (4 pi r^2), r = |y - L|
double CellAverage(const double* x, const double* L, double sigma, double P)
{
  const int m = 10;
  double sum = 0.0;
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      for (int c = 0; c < m; ++c)
      {
        const double y[3] = { x[0] - 0.5 + (a + 0.5) / m, x[1] - 0.5 + (b + 0.5) / m,
                              x[2] - 0.5 + (c + 0.5) / m };
        const double r = std::sqrt((y[0] - L[0]) * (y[0] - L[0]) + (y[1] - L[1]) * (y[1] - L[1]) +
                                   (y[2] - L[2]) * (y[2] - L[2]));
        sum += P * std::exp(-sigma * r) / (4.0 * M_PI * r * r);
      }
  return sum / (m * m * m);
}

bool Run(rte::Backend& backend, int n, double sigma, double albedo, const double* light, int cells,
         rte::Problem& problem, rte::InitialApproximationResult& result)
{
  rte::Scene scene = rtetest::Cube(n, sigma, albedo);
  scene.lights[0].position = { { light[0], light[1], light[2] } };
  scene.lights[0].power = 1.0;
  rte::Status st = rte::MakeProblem(scene, rte::Slab(), problem);
  RTE_CHECK(st.Ok(), "MakeProblem: %s", st.message.c_str());
  if (!st)
    return false;
  rte::InitialApproximationOptions o;
  o.nearLightCells = cells;
  st = rte::RunInitialApproximation(backend, problem, rte::BuildMarchField(problem), o, result);
  RTE_CHECK(st.Ok(), "RunInitialApproximation (nearLightCells %d): %s", cells, st.message.c_str());
  return st.Ok();
}

double Sum(const std::vector<float>& v)
{
  double s = 0.0;
  for (float x : v)
    s += x;
  return s;
}
} // namespace

int main()
{
  std::string note;
  std::unique_ptr<rte::Backend> cpu = rte::CreateBackend(rte::BackendKind::CPU, &note);
  const int n = 25;
  const double sigma = 1.0, albedo = 0.5;
  const double centre[3] = { 12, 12, 12 }, corner[3] = { 11.5, 11.5, 11.5 };
  // 1. how many virtual lights
  struct Count { const double* light; int cells; int expected; const char* name; };
  const Count counts[] = { { centre, 0, 1, "lattice point, cells 0" }, { corner, 0, 8, "cell corner, cells 0" },
                           { centre, 1, 27, "lattice point, cells 1" } };
  for (const Count& c : counts)
  {
    rte::Problem problem;
    rte::InitialApproximationResult r;
    if (!Run(*cpu, n, sigma, albedo, c.light, c.cells, problem, r))
      continue;
    std::printf("%-24s %d virtual lights (expected %d), %.1f %% of the scattered power\n", c.name,
                r.nearLightVirtualLights, c.expected, 100.0 * r.nearLightScatteredFraction);
    RTE_CHECK(r.nearLightVirtualLights == c.expected, "%s: %d virtual lights, expected %d", c.name,
              r.nearLightVirtualLights, c.expected);
    RTE_CHECK(r.nearLightScatteredFraction > 0.0 && r.nearLightScatteredFraction < 1.0,
              "%s: share %g", c.name, r.nearLightScatteredFraction);
  }
  // 2. and 3. one virtual light at the light
  rte::Problem problem, plainProblem;
  rte::InitialApproximationResult r, plain;
  if (!Run(*cpu, n, sigma, albedo, centre, 0, problem, r) ||
      !Run(*cpu, n, sigma, albedo, centre, -1, plainProblem, plain))
    return RTE_TEST_RESULT();
  RTE_CHECK(plain.nearLightFluence.empty() && plain.nearLightVirtualLights == 0,
            "off: %zu near-light values, %d virtual lights", plain.nearLightFluence.size(),
            plain.nearLightVirtualLights);
  const double emitted = 4.0 * M_PI * problem.lights[0].intensity; // solver units
  const int cell[3] = { 12, 12, 12 };
  const double P = albedo * OwnCellCollisions(centre, cell, sigma) * emitted;
  double worst = 0.0;
  const int offsets[][3] = { { 3, 0, 0 }, { 0, -5, 0 }, { 0, 0, 8 }, { 3, 3, 0 }, { -3, 3, 3 }, { 5, 4, -2 } };
  for (const auto& o : offsets)
  {
    const double x[3] = { centre[0] + o[0], centre[1] + o[1], centre[2] + o[2] };
    const std::size_t p = (static_cast<std::size_t>(x[2]) * n + static_cast<std::size_t>(x[1])) * n +
      static_cast<std::size_t>(x[0]);
    const double ref = CellAverage(x, centre, sigma, P);
    const double got = r.nearLightFluence[p];
    const double err = got / ref - 1.0;
    worst = std::max(worst, std::fabs(err));
    std::printf("offset (%d, %d, %d): once-scattered fluence %.5e, closed form %.5e, error %+.2e (tolerance 1e-2)\n",
                o[0], o[1], o[2], got, ref, err);
    RTE_CHECK(std::fabs(err) <= 1e-2, "offset (%d, %d, %d): %.5e against %.5e (%+.2e)", o[0], o[1],
              o[2], got, ref, err);
  }
  // 3. conservation
  double collisions = 0.0;
  for (std::size_t p = 0; p < r.nearLightFluence.size(); ++p)
    collisions += problem.extinction[p] * r.nearLightFluence[p];
  const double moved = r.nearLightScatteredFraction * Sum(plain.scatteredPower);
  const double balance = (collisions - moved) / emitted;
  std::printf("virtual lights' collisions %.6f of the emitted power, their power %.6f: %+.1e (tolerance 1e-3)\n",
              collisions / emitted, moved / emitted, balance);
  RTE_CHECK(std::fabs(balance) <= 1e-3, "virtual lights: collisions %.6f, power %.6f", collisions / emitted,
            moved / emitted);
  const double lost = (Sum(plain.scatteredPower) - Sum(r.scatteredPower)) / emitted;
  const double expectLost = (1.0 - albedo) * moved / emitted;
  std::printf("scattered source lost %.6f of the emitted power, (1 - albedo) x moved %.6f (tolerance 1e-3)\n",
              lost, expectLost);
  RTE_CHECK(std::fabs(lost - expectLost) <= 1e-3, "scattered source lost %.6f, expected %.6f", lost, expectLost);
  std::printf("worst once-scattered error %.2e\n", worst);
  // 4. slabs: 24 layers split 12 / 12 (2 slabs) and 8 / 8 / 8 (3 slabs); the light at z 11.5
  {
    rte::Scene scene = rtetest::Cube(24, 1.0, 0.9);
    scene.lights[0].position = { { 11.5, 11.5, 11.5 } };
    rte::SlabRunOptions one;
    one.slabs = 1;
    one.pipeline.initial.nearLightCells = 0;
    one.pipeline.iteration.tolerance = 1e-7;
    one.pipeline.iteration.maxIterations = 5000;
    rte::SlabRunResult r1, off;
    rte::Status st = rte::RunSlabs(scene, one, r1);
    RTE_CHECK(st.Ok(), "1 slab: %s", st.message.c_str());
    rte::SlabRunOptions o0 = one;
    o0.pipeline.initial.nearLightCells = -1;
    st = rte::RunSlabs(scene, o0, off);
    RTE_CHECK(st.Ok(), "1 slab, off: %s", st.message.c_str());
    const double change = rte::RelativeL2(off.mediaFluence, r1.mediaFluence);
    std::printf("1 slab: near-light scattering changes the media fluence by %.2e (relative L2)\n", change);
    for (const auto& cfg : { std::make_pair(2, 1), std::make_pair(3, 1), std::make_pair(2, 4) })
    {
      rte::SlabRunOptions o = one;
      o.slabs = cfg.first;
      o.pipeline.iteration.haloExchangePeriod = cfg.second;
      rte::SlabRunResult rs, rsOff;
      st = rte::RunSlabs(scene, o, rs);
      RTE_CHECK(st.Ok(), "%d slabs: %s", cfg.first, st.message.c_str());
      if (!st)
        continue;
      const double diff = rte::RelativeL2(rs.mediaFluence, r1.mediaFluence);
      std::printf("%d slabs, K = %d: media fluence differs from 1 slab by %.2e (tolerance 1e-5)\n",
                  cfg.first, cfg.second, diff);
      RTE_CHECK(diff <= 1e-5, "%d slabs, K = %d: %.2e from 1 slab", cfg.first, cfg.second, diff);
      RTE_CHECK(diff < 0.01 * change, "%d slabs: the difference %.2e is not far below the option's effect %.2e",
                cfg.first, diff, change);
    }
  }
  return RTE_TEST_RESULT();
}
