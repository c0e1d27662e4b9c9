// InitialApproximation's optical depths propagated outward from the light (OpticalDepthMethod
// Propagated, O(N)) against the exact march from the light to every point (Exact, O(N^(4/3))),
// on the backend named by the argument (CPU by default; OpenCL and CUDA are also checked against
// the CPU backend's propagation, to 1e-5; exit 77 when the backend is not available), on the scenes users bring: the cloud and the smoke plume lit from outside,
// the tissue phantom lit at its surface, a homogeneous cube of 1 mean free path per voxel with
// the light inside (closed form tau = sigma r too), and a hard shadow (a block of 5 mean free
// paths per voxel in a thin medium, lit from outside). Checked, per scene: the relative L2 of the
// direct fluence (what the optical depth feeds: e^-tau / r^2) and of the source, and the largest
// optical-depth difference where the exact one is below 5 (where the light is not yet negligible),
// each against a bound about 1.5x what was measured when the method was introduced; also that a
// slab of a 2-slab run gets exactly the one-rank values. Times are printed, not checked.
#include "Check.h"

#include "rte/Backend.h"
#include "rte/Compare.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace
{
struct Run
{
  rte::Problem problem;
  rte::InitialApproximationResult ia;
  double seconds = 0.0;
};

bool Solve(rte::Backend& cpu, const rte::Scene& scene, const rte::Slab& slab,
           rte::OpticalDepthMethod method, Run& run, double step = 0.5)
{
  rte::Status st = rte::MakeProblem(scene, slab, run.problem);
  if (!st)
  {
    std::printf("MakeProblem: %s\n", st.message.c_str());
    return false;
  }
  rte::InitialApproximationOptions options;
  options.opticalDepth = method;
  options.rayMarchStep = step;
  options.guess = rte::MediaGuess::Analytic; // the optical depths' effect alone
  const auto t0 = std::chrono::steady_clock::now();
  // the whole grid's march field on every slab, as a distributed run gathers it
  rte::Problem whole;
  st = rte::MakeProblem(scene, rte::Slab(), whole);
  if (!st)
  {
    std::printf("MakeProblem: %s\n", st.message.c_str());
    return false;
  }
  st = rte::RunInitialApproximation(cpu, run.problem, rte::BuildMarchField(whole), options,
                                    run.ia);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!st)
  {
    std::printf("InitialApproximation: %s\n", st.message.c_str());
    return false;
  }
  return run.ia.opticalDepthUsed == method;
}

struct Case
{
  const char* name;
  rte::Scene scene;
  double directBound, sourceBound, tauBound;
};

rte::Scene Block(int n)
{
  // thin medium (0.05 per voxel) with a block of 5 per voxel in the middle, light outside
  rte::SceneOptions o;
  o.dims = { { n, n, n } };
  o.extinction = 0.05;
  o.albedo = 0.9;
  rte::Scene s = rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
  for (int k = n / 3; k < n / 2; ++k)
    for (int j = n / 3; j < 2 * n / 3; ++j)
      for (int i = n / 3; i < 2 * n / 3; ++i)
        s.medium.extinction[(static_cast<std::size_t>(k) * n + j) * n + i] = 5.0f;
  s.lights[0].position = { { 0.45 * n, 0.55 * n, -0.6 * n } };
  return s;
}
} // namespace

int main(int argc, char** argv)
{
  std::string note;
  std::unique_ptr<rte::Backend> host = rte::CreateBackend(rte::BackendKind::CPU, &note);
  // the backend under test (CPU by default; 77: not available here)
  const std::string name = argc > 1 ? argv[1] : "CPU";
  const rte::BackendKind kind = name == "OpenCL" ? rte::BackendKind::OpenCL
    : (name == "CUDA" ? rte::BackendKind::CUDA : rte::BackendKind::CPU);
  std::unique_ptr<rte::Backend> tested = kind == rte::BackendKind::CPU ? nullptr : rte::CreateBackend(kind, &note);
  if (kind != rte::BackendKind::CPU && (!tested || tested->Kind() != kind))
  {
    std::printf("%s not available: %s\n", name.c_str(), note.c_str());
    return 77;
  }
  rte::Backend* cpu = tested ? tested.get() : host.get();
  RTE_REPORT("backend under test: %s", cpu->Description().c_str());
  rte::SceneOptions cloud;
  cloud.dims = { { 64, 64, 32 } };
  rte::SceneOptions smoke;
  smoke.dims = { { 48, 48, 64 } };
  rte::SceneOptions tissue;
  tissue.dims = { { 48, 48, 40 } };
  rte::SceneOptions cube;
  cube.dims = { { 40, 40, 40 } };
  cube.extinction = 1.0;
  std::vector<Case> cases;
  // bounds about 1.5x the errors measured when the method was introduced (2026-12-18, VM):
  // cloud 8.3e-3 / 2.3e-2 / 0.78; smoke 1.5e-4 / 4.4e-3 / 0.052; tissue and cube to rounding
  // (tau / r is what is interpolated: constant in a homogeneous medium; the tissue's relative L2
  // is dominated by the points next to the light, marched exactly); hard shadow 6.4e-3 / 4.4e-2 /
  // 1.13 (the largest optical-depth errors sit on shadow edges)
  cases.push_back({ "cloud 64x64x32, light outside", rte::MakeScene(rte::SceneKind::Cloud, cloud), 1.25e-2, 3.5e-2, 1.2 });
  cases.push_back({ "smoke plume 48x48x64", rte::MakeScene(rte::SceneKind::SmokePlume, smoke), 2.5e-4, 7e-3, 0.08 });
  cases.push_back({ "tissue phantom 48x48x40", rte::MakeScene(rte::SceneKind::TissuePhantom, tissue), 1e-6, 1e-6, 1e-3 });
  cases.push_back({ "cube 40^3, 1 mfp/voxel, light inside", rte::MakeScene(rte::SceneKind::HomogeneousCube, cube), 1e-6, 1e-6, 1e-3 });
  cases.push_back({ "hard shadow: block of 5 mfp/voxel, light outside", Block(40), 1e-2, 6.5e-2, 1.7 });

  for (const Case& c : cases)
  {
    Run exact, propagated;
    const bool ok = Solve(*cpu, c.scene, rte::Slab(), rte::OpticalDepthMethod::Exact, exact) &&
      Solve(*cpu, c.scene, rte::Slab(), rte::OpticalDepthMethod::Propagated, propagated);
    RTE_CHECK(ok, "%s: a run failed or used another method", c.name);
    if (!ok)
      continue;
    Run fine;
    Solve(*cpu, c.scene, rte::Slab(), rte::OpticalDepthMethod::Exact, fine, 0.125);
    const double stepDirect = rte::RelativeL2(exact.ia.directFluence, fine.ia.directFluence);
    const double stepSource = rte::RelativeL2(exact.ia.source.data, fine.ia.source.data);
    RTE_REPORT("%-50s the exact march's own step error (step 0.5 against 0.125): direct %.2e, source %.2e",
               c.name, stepDirect, stepSource);
    if (tested)
    {
      // the same propagation on the CPU backend: the backends share rtePropagatePointAt and the
      // order, so only the float arithmetic of the compilers differs
      Run onHost;
      const bool hostOk = Solve(*host, c.scene, rte::Slab(), rte::OpticalDepthMethod::Propagated, onHost);
      const double across = hostOk ? rte::RelativeL2(propagated.ia.opticalDepth, onHost.ia.opticalDepth) : 1.0;
      RTE_REPORT("%-50s %s against the CPU backend, Propagated: optical depth L2 %.2e (bound 1e-5)",
                 c.name, name.c_str(), across);
      RTE_CHECK(across <= 1e-5, "%s: %s's propagated optical depths differ from the CPU's by %.2e",
                c.name, name.c_str(), across);
    }
    const double direct = rte::RelativeL2(propagated.ia.directFluence, exact.ia.directFluence);
    const double source = rte::RelativeL2(propagated.ia.source.data, exact.ia.source.data);
    double tauDiff = 0.0, tauMax = 0.0;
    for (std::size_t q = 0; q < exact.ia.opticalDepth.size(); ++q)
    {
      const double a = exact.ia.opticalDepth[q], b = propagated.ia.opticalDepth[q];
      tauMax = std::max(tauMax, a);
      if (a < 5.0)
        tauDiff = std::max(tauDiff, std::fabs(a - b));
    }
    RTE_REPORT("%-50s direct fluence L2 %.2e (bound %.1e), source L2 %.2e (bound %.1e), max |d tau| "
               "%.3f where tau < 5 (bound %.3g; tau up to %.0f); exact %.3f s, propagated %.3f s (%.1fx)",
               c.name, direct, c.directBound, source, c.sourceBound, tauDiff, c.tauBound, tauMax,
               exact.seconds, propagated.seconds, exact.seconds / propagated.seconds);
    RTE_CHECK(direct <= c.directBound, "%s: direct fluence L2 %.2e above %.0e", c.name, direct, c.directBound);
    RTE_CHECK(source <= c.sourceBound, "%s: source L2 %.2e above %.0e", c.name, source, c.sourceBound);
    RTE_CHECK(tauDiff <= c.tauBound, "%s: optical depth differs by %.3f", c.name, tauDiff);
  }

  // awkward grids: degenerate axes, anisotropic spacing, several lights (one on a lattice
  // point, one far outside, one in a corner), random thin media (up to 0.2 per spacing, so that
  // most points are propagated, not marched) with voids: finite, non-negative, and close to
  // Exact (bounds about 1.5x the worst measured: direct fluence L2 2.1e-4, optical depth 0.50 in
  // the white-noise media, the interpolation's worst case)
  {
    struct Awkward
    {
      int n[3];
      double s[3];
    };
    const Awkward grids[] = { { { 1, 1, 80 }, { 1, 1, 1 } }, { { 1, 50, 50 }, { 1, 1, 1 } },
                              { { 80, 1, 1 }, { 1, 1, 1 } }, { { 2, 2, 2 }, { 1, 1, 1 } },
                              { { 48, 24, 60 }, { 1.0, 2.0, 0.5 } }, { { 40, 52, 20 }, { 0.3, 0.3, 0.9 } } };
    unsigned seed = 12345u;
    auto rnd = [&]() {
      seed = seed * 1664525u + 1013904223u;
      return (seed >> 8) / 16777216.0;
    };
    for (const Awkward& a : grids)
    {
      rte::Scene scene;
      for (int c = 0; c < 3; ++c)
      {
        scene.grid.dims[c] = a.n[c];
        scene.grid.spacing[c] = a.s[c];
      }
      const std::size_t n = scene.grid.PointCount();
      scene.medium.extinction.resize(n);
      scene.medium.albedo.assign(n, 0.8f);
      scene.medium.anisotropy.assign(n, 0.3f);
      for (std::size_t p = 0; p < n; ++p)
        scene.medium.extinction[p] = rnd() < 0.2 ? 0.0f : static_cast<float>(0.2 * rnd() / a.s[0]);
      const double ext[3] = { (a.n[0] - 1) * a.s[0], (a.n[1] - 1) * a.s[1], (a.n[2] - 1) * a.s[2] };
      rte::PointLight on, far, corner;
      on.position = { { std::floor(a.n[0] / 2) * a.s[0], std::floor(a.n[1] / 2) * a.s[1], std::floor(a.n[2] / 2) * a.s[2] } };
      far.position = { { -3.0 * ext[0] - 10.0, 0.5 * ext[1], 2.0 * ext[2] + 5.0 } };
      corner.position = { { ext[0], ext[1], 0.0 } };
      scene.lights = { on, far, corner };
      char name[96];
      std::snprintf(name, sizeof(name), "awkward %dx%dx%d, spacing %g %g %g, 3 lights", a.n[0], a.n[1],
                    a.n[2], a.s[0], a.s[1], a.s[2]);
      Run exact, propagated;
      const bool ok = Solve(*cpu, scene, rte::Slab(), rte::OpticalDepthMethod::Exact, exact) &&
        Solve(*cpu, scene, rte::Slab(), rte::OpticalDepthMethod::Propagated, propagated);
      RTE_CHECK(ok, "%s: a run failed", name);
      if (!ok)
        continue;
      bool finite = true;
      for (float t : propagated.ia.opticalDepth)
        finite = finite && std::isfinite(t) && t >= 0.0f;
      for (float f : propagated.ia.directFluence)
        finite = finite && std::isfinite(f) && f >= 0.0f;
      const double direct = rte::RelativeL2(propagated.ia.directFluence, exact.ia.directFluence);
      // each light's optical depths (interleaved per point) against Exact's, where tau < 5
      double tauDiff[3] = { 0.0, 0.0, 0.0 };
      for (std::size_t q = 0; q < exact.ia.opticalDepth.size(); ++q)
        if (exact.ia.opticalDepth[q] < 5.0f)
          tauDiff[q % 3] = std::max(tauDiff[q % 3], std::fabs(static_cast<double>(
            propagated.ia.opticalDepth[q]) - exact.ia.opticalDepth[q]));
      const double worstTau = std::max(tauDiff[0], std::max(tauDiff[1], tauDiff[2]));
      RTE_REPORT("%-50s finite and >= 0: %s; direct fluence L2 against Exact %.2e (bound 3e-4); max "
                 "|d tau| where tau < 5, per light: %.3f %.3f %.3f (bound 0.75)", name,
                 finite ? "yes" : "NO", direct, tauDiff[0], tauDiff[1], tauDiff[2]);
      RTE_CHECK(worstTau <= 0.75, "%s: optical depth differs by %.3f", name, worstTau);
      RTE_CHECK(finite, "%s: a non-finite or negative optical depth or fluence", name);
      RTE_CHECK(direct <= 3e-4, "%s: direct fluence L2 %.2e", name, direct);
    }
  }

  // a slab of a 2-slab run: the whole grid's propagation on each slab, the same values
  {
    rte::Scene scene = rte::MakeScene(rte::SceneKind::Cloud, cloud);
    Run whole;
    bool ok = Solve(*cpu, scene, rte::Slab(), rte::OpticalDepthMethod::Propagated, whole);
    for (int s = 0; s < 2 && ok; ++s)
    {
      rte::Slab slab;
      slab.zBegin = s * 16;
      slab.zEnd = (s + 1) * 16;
      Run part;
      ok = Solve(*cpu, scene, slab, rte::OpticalDepthMethod::Propagated, part);
      RTE_CHECK(ok, "slab %d: the run failed", s);
      if (!ok)
        break;
      const RteLattice& lat = part.problem.lattice;
      std::size_t differ = 0;
      const std::size_t layer = static_cast<std::size_t>(lat.nx) * lat.ny;
      for (std::size_t p = 0; p < part.ia.directFluence.size(); ++p)
      {
        const std::size_t q = p + static_cast<std::size_t>(lat.kGlobal) * layer;
        differ += part.ia.opticalDepth[p] != whole.ia.opticalDepth[q];
      }
      RTE_REPORT("slab %d of 2 (layers %d-%d stored): %zu of %zu optical depths differ from one rank's",
                 s, lat.kGlobal, lat.kGlobal + lat.nz - 1, differ, part.ia.directFluence.size());
      RTE_CHECK(differ == 0, "slab %d: %zu optical depths differ from one rank's", s, differ);
    }
  }
  // abort during the propagation: the stage stops at the next progress check, reports Aborted,
  // and runs again
  {
    rte::Scene scene = rte::MakeScene(rte::SceneKind::Cloud, cloud);
    rte::Problem problem;
    rte::MakeProblem(scene, rte::Slab(), problem);
    const std::vector<float> march = rte::BuildMarchField(problem);
    rte::InitialApproximationOptions options;
    options.opticalDepth = rte::OpticalDepthMethod::Propagated;
    rte::InitialApproximationResult r;
    double lastProgress = -1.0;
    rte::Status st = rte::RunInitialApproximation(*cpu, problem, march, options, r, [&](double f) {
      lastProgress = f;
      return f < 0.2; // stop within the propagation (its first 80 %)
    });
    RTE_REPORT("abort during the propagation: %s at progress %.2f", st.message.c_str(), lastProgress);
    RTE_CHECK(!st.Ok() && st.code == rte::ErrorCode::Aborted && lastProgress < 0.8,
              "abort during the propagation: got '%s' at progress %.2f", st.message.c_str(), lastProgress);
    st = rte::RunInitialApproximation(*cpu, problem, march, options, r);
    RTE_CHECK(st.Ok(), "after the abort the stage runs again: %s", st.message.c_str());
  }
  return RTE_TEST_RESULT();
}
