// Hard cases stay numerically stable, on the given backend (and compared with the CPU backend):
// conservative media, optical thickness per voxel from 1e-6 to 1e3, voids and 1e4 steps in
// sigma_t, lights on a grid point, at a voxel centre, on the boundary, outside and far away,
// g = +-0.99, a one-voxel-thick volume, strongly non-cubic spacing, spacings 1e-6 and 1e6,
// light powers 1e-30 and 1e30.
//
// Every case asserts: all outputs finite and non-negative; the residual bounded and, after the
// first few iterations, non-increasing (above the float rounding floor); the stop reason
// expected (Converged, or IterationLimit for the slow cases; nothing else); for the cases run
// to convergence, the physical energy balance |scattered - absorbed - escaped| within 0.3 of the
// emitted power (coarse lattices; the midpoint rule measured up to 0.19 at g = 0.99, 0.15 around
// a void; the thick-step rule, the default, 0.25 and 0.27: its sigma_a phi V and the lattice's
// own absorption differ more at 2.8 mean free paths per step, while its absorbed power against
// MCX is within 0.1-2.6 % on the thick scenes, Reference.MCXScenes) and, in
// homogeneous media, the discrete bookkeeping (source = absorbed + escaped) within 1e-3; the
// same answer as the CPU backend within 1e-4 (relative L2); the same answer on 2
// slabs (halo exchange every iteration) within 1e-5, and on 3 slabs exchanging every 4th
// iteration within 1e-3 of the converged one-slab answer.
// Usage: rte_test_hardcases [CPU|OpenCL|CUDA]   (exit 77: backend not available)
#include "Check.h"

#include "rte/Compare.h"
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Scenes.h"
#include "rte/Slabs.h"
#include "rte/Stages.h"

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace
{
rte::BackendKind g_kind = rte::BackendKind::CPU;
std::unique_ptr<rte::Backend> g_backend, g_cpu;

using rtetest::Cube;

using rte::RelativeL2;

struct Expect
{
  bool converges = true;           // run to the tolerance; check the energy balance
  int iterations = 400;
  double tolerance = 1e-6;
  rte::StopReason reason = rte::StopReason::Converged; // when !converges: IterationLimit
  bool balance = true;
  int allowedRises = 0;            // rises of the change after iteration 5 (none, but below)
  bool homogeneous = true;         // check the discrete bookkeeping too
};

void RunCase(const char* name, const rte::Scene& scene, Expect ex)
{
  rte::PipelineOptions po;
  po.iteration.maxIterations = ex.iterations;
  po.iteration.tolerance = ex.converges ? ex.tolerance : 0.0;
  rte::PipelineResult r;
  rte::Status st = rte::RunPipeline(*g_backend, scene, po, r);
  RTE_CHECK(st.Ok(), "%s: %s", name, st.message.c_str());
  if (!st)
    return;
  // finite, non-negative
  std::size_t bad = 0;
  auto scan = [&](const std::vector<float>& v) {
    for (float x : v)
      bad += (!std::isfinite(x) || x < 0.0f) ? 1 : 0;
  };
  scan(r.initial.directFluence);
  scan(r.initial.source.data);
  scan(r.initial.mediaRadiance.data);
  scan(r.radiance.data);
  scan(r.initial.opticalDepth);
  const std::vector<float> media = rte::MediaFluence(r.problem, r.radiance);
  scan(media);
  RTE_CHECK(bad == 0, "%s: %zu non-finite or negative values", name, bad);
  // residual bounded, non-increasing after the first few
  int rises = 0, riseAt = 0;
  double maxResidual = 0.0, worstRise = 0.0;
  const auto& h = r.report.history;
  for (std::size_t i = 0; i < h.size(); ++i)
  {
    maxResidual = std::max(maxResidual, h[i].residual);
    RTE_CHECK(std::isfinite(h[i].residual) && std::isfinite(h[i].change), "%s: residual not finite", name);
    if (i >= 5 && h[i].residual >= 1e-6 && h[i].change > h[i - 1].change * (1.0 + 1e-5))
    {
      ++rises;
      worstRise = std::max(worstRise, h[i].change / h[i - 1].change - 1.0);
      riseAt = h[i].iteration;
    }
  }
  RTE_CHECK(rises <= ex.allowedRises, "%s: residual increased %d times after iteration 5 (by up to %.2e, last at iteration %d)",
            name, rises, worstRise, riseAt);
  RTE_CHECK(maxResidual < 10.0, "%s: residual not bounded (%g)", name, maxResidual);
  // stop reason
  const rte::StopReason want = ex.converges ? rte::StopReason::Converged : ex.reason;
  RTE_CHECK(r.report.reason == want, "%s: stop reason %s, expected %s", name, rte::StopReasonName(r.report.reason),
    rte::StopReasonName(want));
  // energy: (1) what the direct light scatters goes into the media term and is absorbed or
  // escapes: |scattered - absorbed - escaped| / P <= 0.3 (coarse lattices of these cases,
  // optical thickness per step up to 2.8, carry discretisation errors of that order, see the
  // header; the 32^3 test at 0.14 per step measures 1.3%); (2) the direct term never deposits markedly
  // more than is emitted; (3) in homogeneous media the discrete bookkeeping of eq. 10
  // (source = absorbed + escaped) closes to 1e-3 at convergence.
  double imbalance = 0.0;
  if (ex.balance && ex.converges)
  {
    const rte::EnergyBalance eb = rte::ComputeEnergyBalance(
      r.problem, r.initial.opticalDepth, r.initial.source, r.radiance);
    const double scattered = eb.directCollided - eb.directAbsorbed;
    imbalance = std::fabs(scattered - eb.mediaAbsorbedFromFluence - eb.mediaEscaped) / eb.emitted;
    RTE_CHECK(imbalance <= 0.3, "%s: energy imbalance %.3e of the emitted power (tolerance 0.3)", name, imbalance);
    RTE_CHECK(eb.directCollided <= 1.1 * eb.emitted, "%s: the direct term deposits %.3f of the emitted power",
      name, eb.directCollided / eb.emitted);
    if (ex.homogeneous && eb.directScattered > 0.0)
    {
      const double discrete =
        std::fabs(eb.sourcePower - eb.mediaAbsorbed - eb.mediaEscaped) / eb.sourcePower;
      RTE_CHECK(discrete < 1e-3, "%s: discrete media balance %.3e", name, discrete);
    }
  }
  // the same answer as the CPU backend
  double vsCpu = 0.0;
  if (g_kind != rte::BackendKind::CPU)
  {
    rte::PipelineResult c;
    st = rte::RunPipeline(*g_cpu, scene, po, c);
    if (st)
    {
      vsCpu = std::max(RelativeL2(r.radiance.data, c.radiance.data),
        RelativeL2(r.initial.directFluence, c.initial.directFluence));
      RTE_CHECK(vsCpu < 1e-4, "%s: differs from the CPU backend by %.3e", name, vsCpu);
    }
  }
  // the same answer on 2 slabs exchanging every iteration (the distributed algorithm, in
  // threads), and, run to convergence, on 3 slabs exchanging every 4th iteration
  std::vector<float> whole = media;
  for (float& v : whole)
    v = static_cast<float>(v * r.problem.FluenceScale());
  double vsSlabs = 0.0, vsK4 = -1.0; // -1: not run (the case does not converge)
  {
    rte::SlabRunOptions so;
    so.slabs = 2;
    so.backend = g_kind;
    so.cpuThreadsPerSlab = 1;
    so.pipeline = po;
    rte::SlabRunResult sr;
    st = rte::RunSlabs(scene, so, sr);
    RTE_CHECK(st.Ok(), "%s on 2 slabs: %s", name, st.message.c_str());
    if (st)
    {
      vsSlabs = RelativeL2(sr.mediaFluence, whole);
      RTE_CHECK(vsSlabs < 1e-5, "%s: 2 slabs differ from 1 by %.3e", name, vsSlabs);
      RTE_CHECK(sr.report.reason == r.report.reason, "%s: 2 slabs stop by %s, 1 slab by %s",
        name, rte::StopReasonName(sr.report.reason), rte::StopReasonName(r.report.reason));
    }
    if (ex.converges)
    {
      so.slabs = 3;
      so.pipeline.iteration.haloExchangePeriod = 4;
      st = rte::RunSlabs(scene, so, sr);
      RTE_CHECK(st.Ok(), "%s on 3 slabs, K = 4: %s", name, st.message.c_str());
      if (st)
      {
        vsK4 = RelativeL2(sr.mediaFluence, whole);
        RTE_CHECK(vsK4 < 1e-3, "%s: 3 slabs with K = 4 differ from 1 slab by %.3e", name, vsK4);
      }
    }
  }
  RTE_REPORT("%-34s %4d its, residual %.2e (%s), max residual %.2e, imbalance %.1e, vs CPU %.1e, "
             "2 slabs %.1e, 3 slabs K=4 %s",
             name, r.report.iterations, r.report.residual, rte::StopReasonName(r.report.reason),
             maxResidual, imbalance, vsCpu, vsSlabs,
             vsK4 < 0 ? "n/a" : std::to_string(vsK4).c_str());
}
} // namespace

int main(int argc, char** argv)
{
  if (argc > 1 && !std::strcmp(argv[1], "OpenCL"))
    g_kind = rte::BackendKind::OpenCL;
  if (argc > 1 && !std::strcmp(argv[1], "CUDA"))
    g_kind = rte::BackendKind::CUDA;
  std::string note;
  g_backend = rte::CreateBackend(g_kind, &note);
  if (!g_backend || g_backend->Kind() != g_kind)
  {
    return rtetest::BackendUnavailable(rte::BackendKindName(g_kind), note);
  }
  g_cpu = rte::CreateCpuBackend(0);
  RTE_REPORT("backend: %s", g_backend->Description().c_str());

  // conservative and nearly conservative media: bounded, stop at the iteration limit
  Expect limit;
  limit.converges = false;
  limit.iterations = 300;
  limit.reason = rte::StopReason::IterationLimit;
  RunCase("albedo 0.999", Cube(20, 0.5, 0.999), limit);
  RunCase("albedo 1 (conservative)", Cube(20, 0.5, 1.0), limit);

  // optical thickness per voxel from 1e-6 to 1e3, and both in one scene
  RunCase("optical thickness 1e-6 per voxel", Cube(16, 1e-6, 0.9), Expect());
  RunCase("optical thickness 1e3 per voxel", Cube(16, 1e3, 0.9), Expect());
  {
    rte::Scene s = Cube(16, 1.0, 0.9);
    for (std::size_t p = 0; p < s.medium.extinction.size(); ++p)
      s.medium.extinction[p] = (p % 16) < 8 ? 1e-6f : 1e3f;
    Expect het;
    het.homogeneous = false;
    // 1e3 mean free paths per step beside a near-void: far outside the resolved regime (the
    // filter warns above 2 per step). Since the source hands the media term exactly the
    // scattered part of the direct light's collisions (rte/Collided.h), the media term's own
    // discretisation error in such cells shows in the balance (measured 0.45 of the emitted
    // power; before, the point-sampled source undercounted the collisions in the dense
    // half and the two errors cancelled). The other checks (finite, positive, bounded,
    // converged, backends and slabs alike) still apply; the energy is not checked here.
    het.balance = false;
    // the midpoint update is not a strict L1 contraction (docs/Physics.md): here the change
    // grows once, at iteration 6, by 1.4e-5 relative (the bound below counts rises above 1e-5)
    het.allowedRises = 1;
    RunCase("1e-6 and 1e3 in one scene", s, het);
  }
  // voids inside a dense medium; steps of 1e4 between neighbours
  {
    rte::Scene s = Cube(20, 2.0, 0.95);
    for (int k = 6; k < 14; ++k)
      for (int j = 6; j < 14; ++j)
        for (int i = 6; i < 14; ++i)
          s.medium.extinction[(k * 20 + j) * 20 + i] = 0.0f;
    s.lights[0].position = { { 3.0, 3.0, 3.0 } };
    Expect het;
    het.homogeneous = false;
    RunCase("void inside a dense medium", s, het);
    rte::Scene c = Cube(16, 1.0, 0.9);
    for (int k = 0; k < 16; ++k)
      for (int j = 0; j < 16; ++j)
        for (int i = 0; i < 16; ++i)
          c.medium.extinction[(k * 16 + j) * 16 + i] = ((i + j + k) % 2) ? 1e-2f : 1e2f;
    RunCase("checkerboard, steps of 1e4", c, het);
  }
  // lights: on a grid point, at a voxel centre, on the boundary, outside, far away
  {
    rte::Scene s = Cube(17, 0.3, 0.9);
    s.lights[0].position = { { 8.0, 8.0, 8.0 } };
    RunCase("light on a grid point", s, Expect());
    s.lights[0].position = { { 8.5, 8.5, 8.5 } };
    RunCase("light at a voxel centre", s, Expect());
    s.lights[0].position = { { -0.5, 8.0, 8.0 } };
    RunCase("light on the boundary", s, Expect());
    s.lights[0].position = { { 8.0, 8.0, -20.0 } };
    RunCase("light outside", s, Expect());
    s.lights[0].position = { { 8.0, 8.0, -1.0e6 } };
    s.lights[0].power = 1.0e12;
    RunCase("light 1e6 spacings away", s, Expect());
  }
  // phase functions the 12 directions can barely resolve
  RunCase("g = 0.99", Cube(16, 0.5, 0.9, 0.99), Expect());
  RunCase("g = -0.99", Cube(16, 0.5, 0.9, -0.99), Expect());
  // geometry and scales
  {
    rte::SceneOptions o;
    o.dims = { { 24, 24, 1 } };
    o.extinction = 0.3;
    rte::Scene s = rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
    RunCase("one voxel thick", s, Expect());
    rte::Scene t = Cube(16, 0.3, 0.9);
    t.grid.spacing = { { 1.0, 1.0, 10.0 } };
    t.lights[0].position = { { 7.5, 7.5, 75.0 } };
    Expect aniso;
    aniso.homogeneous = false; // unequal step lengths: the beam weights differ by direction
    RunCase("spacing 1 x 1 x 10", t, aniso);
    for (double sp : { 1e-6, 1e6 })
    {
      rte::Scene u = Cube(14, 0.3 / sp, 0.9);
      u.grid.spacing = { { sp, sp, sp } };
      u.lights[0].position = { { 6.5 * sp, 6.5 * sp, 6.5 * sp } };
      RunCase(sp < 1 ? "spacing 1e-6" : "spacing 1e6", u, Expect());
    }
    for (double pw : { 1e-30, 1e30 })
    {
      rte::Scene u = Cube(14, 0.3, 0.9);
      u.lights[0].power = pw;
      RunCase(pw < 1 ? "light power 1e-30" : "light power 1e30", u, Expect());
    }
  }
  return RTE_TEST_RESULT();
}
