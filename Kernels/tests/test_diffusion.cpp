// The numerical diffusion solve and the bootstrap correction (rte/Diffusion.h):
//  1. a point source in a homogeneous medium against the closed-form infinite-medium Green's
//     function P e^(-kappa r) / (4 pi D r), kappa = sqrt(sigma_a / D), at 4-8 mean free paths
//     from the source (the boundary's effect there is below 1e-4), on the grid h and h/3 of the
//     same box: the error falls with the order of the 7-point scheme (measured 10.2 % at h,
//     0.88 % at h/3 at sigma_t h = 1, albedo 0.9: order 2.2);
//  2. the diffusion current E = -D grad phi against the closed form D phi (kappa + 1/r) (h/3);
//  3. conservation of the discrete system: absorbed + leaked through the Marshak faces = source;
//  4. the P1 radiance on the 12 directions integrates back to phi (w sum_d L_d = phi);
//  5. the step-weight moments against numerical quadrature, across the series/closed-form switch;
//  6. the bootstrap correction against an independent quadrature of the exact in-scattering
//     along a step, for a linear fluence field (where the quadratic fit is exact);
//  7. errors: a grid split over ranks, and a solve stopped before its tolerance, fail with a
//     message naming what happened; with the guess off (with or without the bootstrap) the
//     media radiance is zero on every point;
//  8. the host side of InitialApproximation does not depend on the thread count: the diffusion
//     solve on 1 and 3 threads, and the whole stage (collided source, near-light scattering,
//     diffusion guess) with RTE_NUM_THREADS 1 and 3, give the same bits.
#include "Check.h"
#include "rte/Backend.h"
#include "rte/Diffusion.h"
#include "rte/Stages.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace
{
// A homogeneous cube of n^3 points of spacing h (world units), the light (unused) at the centre.
rte::Problem Box(int n, double h, double sigmaT, double albedo)
{
  rte::Scene scene;
  scene.grid.dims = { { n, n, n } };
  scene.grid.spacing = { { h, h, h } };
  scene.medium.extinction.assign(static_cast<std::size_t>(n) * n * n, static_cast<float>(sigmaT));
  scene.medium.uniformAlbedo = static_cast<float>(albedo);
  rte::PointLight l;
  l.position = { { 0.5 * (n - 1) * h, 0.5 * (n - 1) * h, 0.5 * (n - 1) * h } };
  scene.lights.push_back(l);
  rte::Problem problem;
  const rte::Status st = rte::MakeProblem(scene, rte::Slab(), problem);
  RTE_CHECK(st.Ok(), "MakeProblem: %s", st.message.c_str());
  return problem;
}

struct GreenResult
{
  double worst = 0.0;        // max |phi / closed form - 1| at r = 4..8
  double worstCurrent = 0.0; // max |E_r / closed form - 1| at r = 4..8
  double balance = 0.0;      // (absorbed + leaked - source) / source
  double p1 = 0.0;           // max |w sum L_d - phi| / phi
};

// Box side 33 world units, unit power in the centre cell; sigma_t = 1, albedo 0.9.
GreenResult Green(int refine)
{
  GreenResult g;
  const int n = 33 * refine;
  const double h = 1.0 / refine, sigmaT = 1.0, albedo = 0.9;
  rte::Problem problem = Box(n, h, sigmaT, albedo);
  const std::size_t points = problem.StoredPoints();
  std::vector<double> source(points, 0.0);
  const int c = n / 2;
  const std::size_t centre = (static_cast<std::size_t>(c) * n + c) * n + c;
  source[centre] = 1.0 / problem.powerScale; // one world power unit, in solver units
  rte::DiffusionResult d;
  const rte::Status st = rte::SolveDiffusion(problem, source, rte::DiffusionOptions(), d);
  RTE_CHECK(st.Ok(), "SolveDiffusion: %s", st.message.c_str());
  if (!st)
    return g;
  const double D = 1.0 / (3.0 * sigmaT), kappa = std::sqrt(sigmaT * (1.0 - albedo) / D);
  const double scale = problem.FluenceScale();
  // along an axis and along a face diagonal
  const int dirs[2][3] = { { 1, 0, 0 }, { 1, 1, 0 } };
  for (const auto& dir : dirs)
  {
    for (int s = 1; s * h <= 9.0; ++s)
    {
      const double r = s * h * std::sqrt(double(dir[0] * dir[0] + dir[1] * dir[1]));
      if (r < 4.0 || r > 8.0)
        continue;
      const std::size_t p = (static_cast<std::size_t>(c) * n + c + s * dir[1]) * n + c + s * dir[0];
      const double exact = std::exp(-kappa * r) / (4.0 * M_PI * D * r);
      g.worst = std::max(g.worst, std::fabs(d.fluence[p] * scale / exact - 1.0));
      // E in world units: power / length^2 as phi
      const double Er = (d.current[3 * p] * dir[0] + d.current[3 * p + 1] * dir[1]) /
        std::sqrt(double(dir[0] * dir[0] + dir[1] * dir[1])) * scale;
      g.worstCurrent = std::max(g.worstCurrent, std::fabs(Er / (D * exact * (kappa + 1.0 / r)) - 1.0));
    }
  }
  // conservation: sigma_a phi V + Marshak leakage over the boundary faces = source
  const RteLattice lat = problem.lattice;
  const double sT = problem.extinction[0], V = lat.sx * lat.sy * lat.sz, hs = lat.sx;
  const double Ds = 1.0 / (3.0 * sT);
  double absorbed = 0.0, leaked = 0.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * n + j) * n + i;
        absorbed += sT * (1.0 - albedo) * d.fluence[p] * V;
        const int faces = (i == 0) + (i == n - 1) + (j == 0) + (j == n - 1) + (k == 0) + (k == n - 1);
        leaked += faces * hs * hs * 2.0 * Ds / (hs + 4.0 * Ds) * d.fluence[p];
      }
  g.balance = (absorbed + leaked - source[centre]) / source[centre];
  rte::RadianceField L;
  rte::DiffusionRadiance(problem, d, L);
  for (std::size_t p = 0; p < points; p += 97)
  {
    double s = 0.0;
    for (int e = 0; e < RTE_NUM_DIRS; ++e)
      s += RTE_DIR_WEIGHT * L.data[e * points + p];
    if (d.fluence[p] > 1e-30)
      g.p1 = std::max(g.p1, std::fabs(s / d.fluence[p] - 1.0));
  }
  std::printf("h = 1/%d (%d^3 points): %d CG iterations (residual %.1e), %.2f s; phi vs closed form "
              "at 4-8 mfp: %.2e; E: %.2e; balance %.1e; P1 integral %.1e\n",
              refine, n, d.iterations, d.residual, d.seconds, g.worst, g.worstCurrent, g.balance, g.p1);
  return g;
}

double Moment(double tau, int k)
{
  // Simpson on [0, 1] of tau e^(-tau u) u^k
  const int m = 20000;
  double s = 0.0;
  for (int i = 0; i <= m; ++i)
  {
    const double u = double(i) / m;
    const double w = (i == 0 || i == m) ? 1.0 : (i % 2 ? 4.0 : 2.0);
    s += w * tau * std::exp(-tau * u) * std::pow(u, k);
  }
  return s / (3.0 * m);
}
} // namespace

int main()
{
  // 1-4
  const GreenResult coarse = Green(1), fine = Green(3);
  const double order = std::log(coarse.worst / fine.worst) / std::log(3.0);
  std::printf("Green's function error %.2e (h) -> %.2e (h/3): order %.2f (tolerances: %.2g, %.2g, order >= 1.7)\n",
              coarse.worst, fine.worst, order, 0.13, 1.2e-2);
  RTE_CHECK(coarse.worst <= 0.13, "phi at h: %.3e from the closed form", coarse.worst);
  RTE_CHECK(fine.worst <= 1.2e-2, "phi at h/3: %.3e from the closed form", fine.worst);
  RTE_CHECK(order >= 1.7, "order of convergence %.2f", order);
  RTE_CHECK(fine.worstCurrent <= 3.5e-2, "E at h/3: %.3e from the closed form (tolerance 3.5e-2)",
            fine.worstCurrent);
  for (const GreenResult* g : { &coarse, &fine })
  {
    RTE_CHECK(std::fabs(g->balance) <= 2e-5, "balance %.2e (tolerance 2e-5)", g->balance);
    RTE_CHECK(g->p1 <= 1e-5, "P1 radiance integrates to phi within %.2e (tolerance 1e-5)", g->p1);
  }

  // 5
  double worstMoment = 0.0;
  for (double tau : { 1e-6, 3e-4, 9.99e-4, 1.001e-3, 0.05, 0.7, 1.41, 7.0, 30.0 })
  {
    double m[3];
    rte::StepWeightMoments(tau, &m[0], &m[1], &m[2]);
    for (int k = 0; k < 3; ++k)
    {
      const double ref = Moment(tau, k);
      worstMoment = std::max(worstMoment, std::fabs(m[k] / ref - 1.0));
    }
  }
  std::printf("step-weight moments vs quadrature: %.1e (tolerance 1e-7)\n", worstMoment);
  RTE_CHECK(worstMoment <= 1e-7, "step-weight moments off by %.2e", worstMoment);

  // 6: phi linear in x, y, z, no current (isotropic L_D = phi / 4pi), isotropic scattering
  {
    const int n = 9;
    const double sigmaT = 1.3, albedo = 0.8;
    rte::Problem problem = Box(n, 1.0, sigmaT, albedo);
    const std::size_t points = problem.StoredPoints();
    rte::DiffusionResult d;
    d.fluence.resize(points);
    d.current.assign(3 * points, 0.0f);
    auto phiAt = [](double x, double y, double z) { return 1.0 + 0.05 * x - 0.03 * y + 0.02 * z; };
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          d.fluence[(static_cast<std::size_t>(k) * n + j) * n + i] = static_cast<float>(phiAt(i, j, k));
    rte::RadianceField L, source;
    rte::DiffusionRadiance(problem, d, L);
    source.Resize(points, 0.0f);
    rte::AddBootstrapCorrection(problem, L, source, rte::InScatterQuadrature::Midpoint);
    double worst = 0.0;
    const int i = 4, j = 4, k = 4;
    const std::size_t p = (static_cast<std::size_t>(k) * n + j) * n + i;
    for (int e = 0; e < RTE_NUM_DIRS; ++e)
    {
      int ox, oy, oz;
      rteDirectionOffset(e, &ox, &oy, &oz);
      const double tau = sigmaT * std::sqrt(2.0);
      // exact: a int_0^1 tau e^(-tau u) J(p - u s_e) du with J = phi / 4pi (isotropic)
      const int m = 20000;
      double exact = 0.0;
      for (int q = 0; q <= m; ++q)
      {
        const double u = double(q) / m;
        const double w = (q == 0 || q == m) ? 1.0 : (q % 2 ? 4.0 : 2.0);
        exact += w * tau * std::exp(-tau * u) * phiAt(i - u * ox, j - u * oy, k - u * oz) / (4.0 * M_PI);
      }
      exact /= 3.0 * m;
      // what the update gathers: alpha x the mean of the 12 midpoint radiances
      double mean = 0.0;
      for (int dd = 0; dd < RTE_NUM_DIRS; ++dd)
      {
        int ax, ay, az;
        rteDirectionOffset(dd, &ax, &ay, &az);
        mean += 0.5 * (phiAt(i - ax, j - ay, k - az) + phiAt(i, j, k)) / (4.0 * M_PI) / RTE_NUM_DIRS;
      }
      const double expected = albedo * (exact - (1.0 - std::exp(-tau)) * mean);
      const double got = source.data[e * points + p];
      worst = std::max(worst, std::fabs(got - expected) / (albedo * (1.0 - std::exp(-tau)) * mean));
    }
    std::printf("bootstrap correction vs quadrature (linear field): %.1e of the in-scattering (tolerance 1e-5)\n", worst);
    RTE_CHECK(worst <= 1e-5, "bootstrap correction off by %.2e of the in-scattering", worst);
  }

  // 7
  {
    rte::Problem problem = Box(12, 1.0, 1.0, 0.99);
    std::vector<double> source(problem.StoredPoints(), 0.0);
    source[source.size() / 2] = 1.0;
    rte::DiffusionOptions o;
    o.maxIterations = 2;
    o.tolerance = 1e-30; // out of reach in 2 iterations
    rte::DiffusionResult d;
    rte::Status st = rte::SolveDiffusion(problem, source, o, d);
    std::printf("stopped early: %s\n", st.message.c_str());
    RTE_CHECK(st.code == rte::ErrorCode::NotConverged && st.message.find("residual") != std::string::npos,
              "a solve stopped at 2 iterations reports '%s'", st.message.c_str());
    rte::Scene scene = rtetest::Cube(12, 1.0, 0.9);
    rte::Slab slab;
    slab.zBegin = 0;
    slab.zEnd = 6;
    rte::Problem part;
    st = rte::MakeProblem(scene, slab, part);
    RTE_CHECK(st.Ok(), "MakeProblem(slab): %s", st.message.c_str());
    std::vector<double> partSource(part.StoredPoints(), 0.0);
    st = rte::SolveDiffusion(part, partSource, rte::DiffusionOptions(), d);
    std::printf("one slab: %s\n", st.message.c_str());
    RTE_CHECK(!st.Ok() && st.message.find("whole grid") != std::string::npos,
              "a slab reports '%s'", st.message.c_str());
    // the bootstrap with the guess off: the source is corrected, the iteration starts from zero
    {
      std::string note;
      std::unique_ptr<rte::Backend> cpu = rte::CreateBackend(rte::BackendKind::CPU, &note);
      rte::Problem whole;
      RTE_CHECK(rte::MakeProblem(rtetest::Cube(12, 1.0, 0.9), rte::Slab(), whole).Ok(), "MakeProblem");
      rte::InitialApproximationOptions io;
      io.diffusionGuess = false;
      io.bootstrap = true;
      rte::InitialApproximationResult ia;
      st = rte::RunInitialApproximation(*cpu, whole, rte::BuildMarchField(whole), io, ia);
      double largest = 0.0;
      for (float v : ia.mediaRadiance.data)
        largest = std::max(largest, static_cast<double>(std::fabs(v)));
      std::printf("bootstrap without a guess: bootstrapped %d, largest guess value %g\n",
                  ia.bootstrapped ? 1 : 0, largest);
      RTE_CHECK(st.Ok() && ia.bootstrapped && largest == 0.0 &&
                  ia.mediaRadiance.points == whole.StoredPoints(),
                "bootstrap without a guess: %s, bootstrapped %d, guess up to %g, %zu of %zu points",
                st.message.c_str(), ia.bootstrapped ? 1 : 0, largest, ia.mediaRadiance.points,
                whole.StoredPoints());
      // the guess off, no bootstrap: zero on every point (the march leaves it to the stage)
      io.bootstrap = false;
      st = rte::RunInitialApproximation(*cpu, whole, rte::BuildMarchField(whole), io, ia);
      largest = 0.0;
      for (float v : ia.mediaRadiance.data)
        largest = std::max(largest, static_cast<double>(std::fabs(v)));
      RTE_CHECK(st.Ok() && largest == 0.0 && ia.mediaRadiance.points == whole.StoredPoints() &&
                  ia.source.points == whole.StoredPoints(),
                "guess off: %s, guess up to %g on %zu of %zu points, source on %zu", st.message.c_str(),
                largest, ia.mediaRadiance.points, whole.StoredPoints(), ia.source.points);
    }
    rte::DiffusionOptions bad;
    bad.tolerance = -1.0;
    st = rte::SolveDiffusion(problem, source, bad, d);
    RTE_CHECK(st.code == rte::ErrorCode::InvalidProperty, "tolerance -1 reports '%s'", st.message.c_str());
  }

  // 8
  {
    auto same = [](const auto& a, const auto& b) {
      return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0);
    };
    rte::Problem problem = Box(40, 1.0, 1.0, 0.95); // 64000 points: the parallel loops run
    std::vector<double> source(problem.StoredPoints(), 0.0);
    source[(static_cast<std::size_t>(20) * 40 + 17) * 40 + 23] = 1.0;
    source[(static_cast<std::size_t>(5) * 40 + 30) * 40 + 9] = 0.5;
    rte::DiffusionResult one, three;
    rte::DiffusionOptions o;
    o.threads = 1;
    rte::Status st1 = rte::SolveDiffusion(problem, source, o, one);
    o.threads = 3;
    rte::Status st3 = rte::SolveDiffusion(problem, source, o, three);
    const bool equal = st1.Ok() && st3.Ok() && one.iterations == three.iterations &&
      same(one.fluence, three.fluence) && same(one.current, three.current);
    std::printf("diffusion solve on 1 and 3 threads: %d and %d CG iterations, same bits %d\n",
                one.iterations, three.iterations, equal ? 1 : 0);
    RTE_CHECK(equal, "the diffusion solve differs between 1 and 3 threads (%s / %s)",
              st1.message.c_str(), st3.message.c_str());

    // the whole stage, the light off the lattice inside the medium (near-light scattering on)
    std::string note;
    std::unique_ptr<rte::Backend> cpu = rte::CreateBackend(rte::BackendKind::CPU, &note, 2);
    rte::Scene scene = rtetest::Cube(40, 1.0, 0.9);
    scene.lights[0].position = { { 17.3, 21.6, 19.2 } };
    rte::Problem whole;
    RTE_CHECK(rte::MakeProblem(scene, rte::Slab(), whole).Ok(), "MakeProblem");
    rte::InitialApproximationOptions io;
    io.nearLightCells = 0;
    rte::InitialApproximationResult r[2];
    const char* counts[2] = { "1", "3" };
    const char* before = std::getenv("RTE_NUM_THREADS");
    const std::string saved = before ? before : "";
    for (int t = 0; t < 2; ++t)
    {
      setenv("RTE_NUM_THREADS", counts[t], 1);
      const rte::Status st = rte::RunInitialApproximation(*cpu, whole, rte::BuildMarchField(whole), io, r[t]);
      RTE_CHECK(st.Ok(), "InitialApproximation with RTE_NUM_THREADS %s: %s", counts[t], st.message.c_str());
    }
    if (before)
      setenv("RTE_NUM_THREADS", saved.c_str(), 1);
    else
      unsetenv("RTE_NUM_THREADS");
    const bool stage = same(r[0].scatteredPower, r[1].scatteredPower) &&
      same(r[0].source.data, r[1].source.data) && same(r[0].mediaRadiance.data, r[1].mediaRadiance.data) &&
      same(r[0].nearLightFluence, r[1].nearLightFluence) && same(r[0].diffusionFluence, r[1].diffusionFluence) &&
      !r[0].scatteredPower.empty() && !r[0].nearLightFluence.empty();
    std::printf("InitialApproximation with RTE_NUM_THREADS 1 and 3: %d virtual lights, same bits %d\n",
                r[0].nearLightVirtualLights, stage ? 1 : 0);
    RTE_CHECK(stage, "InitialApproximation's host side differs between 1 and 3 threads");
  }
  return RTE_TEST_RESULT();
}
