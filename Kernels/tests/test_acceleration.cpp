// The diffusion synthetic acceleration (rte/Acceleration.h), on the CPU backend:
//  1. the lattice diffusion coefficient D_L against the slowest eigenvalue of the update's
//     plane-wave symbol, computed here independently (power iteration on the 12 x 12 complex
//     matrix at a small wave number);
//  2. albedo 0.99 on 64^3 (sigma_t = 1 /mm, 1 mm voxels, the light in the centre): at most 60
//     accelerated iterations (issue 14), the same solution as the plain iteration run far past
//     its stopping test;
//  3. albedo 1 (conservative, a vacuum boundary), a void next to a 1e4 jump in sigma_t, a
//     thin medium (where the acceleration must leave the iteration alone), and the anisotropy
//     range (backward scattering and conservative forward scattering get no correction, forward
//     scattering with absorption does), each against the plain iteration;
//  4. 2 slabs at K = 1 (the same sweeps as one rank) and 3 slabs at K = 4;
//  5. the convergence table's error estimate against the true distance, accelerated;
//  6. the bootstrap (negative source terms): accelerated and plain agree.
// `rte_test_acceleration large [CUDA]` (Kernels.Acceleration.LargeGrid): albedo 0.99 on 192^3,
// the grid where a correction solved by one conjugate-gradient step diverged (the safeguard
// turned it off at iteration 7 and the iteration then took 543 sweeps, against 143 plain): at
// most 60 iterations.
// Every check prints its measured value next to its tolerance.
#include "Check.h"

#include "rte/Acceleration.h"
#include "rte/Backend.h"
#include "rte/Compare.h"
#include "rte/PhaseTable.h"
#include "rte/Pipeline.h"
#include "rte/Slabs.h"

#include <complex>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

namespace
{
using cd = std::complex<double>;

// The slowest eigenvalue of the update's symbol T(k) for a homogeneous infinite lattice:
// T_ed = (1 - alpha) delta_ed phi_e + alpha a kappa(e, d) (phi_d + 1) / 2, phi_e = exp(-i k.s_e)
// (midpoint quadrature), found by power iteration (it is the eigenvalue of largest modulus
// at high albedo).
double SlowestEigenvalue(double alpha, double albedo, double g, const double k[3])
{
  const std::vector<float>& table = rte::PhaseTable();
  float kappa5[5];
  rtePhaseKernel(table.data(), static_cast<float>(g), kappa5);
  int off[RTE_NUM_DIRS][3];
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
    rteDirectionOffset(d, &off[d][0], &off[d][1], &off[d][2]);
  cd T[RTE_NUM_DIRS][RTE_NUM_DIRS];
  cd phi[RTE_NUM_DIRS];
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
    phi[d] = std::exp(cd(0.0, -(k[0] * off[d][0] + k[1] * off[d][1] + k[2] * off[d][2])));
  for (int e = 0; e < RTE_NUM_DIRS; ++e)
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      const int dot2 = off[e][0] * off[d][0] + off[e][1] * off[d][1] + off[e][2] * off[d][2];
      // |s|^2 = 2: dot classes 2, 1, 0, -1, -2 -> kappa[0..4]
      const double kap = kappa5[2 - dot2];
      T[e][d] = alpha * albedo * kap * 0.5 * (phi[d] + 1.0);
      if (e == d)
        T[e][d] += (1.0 - alpha) * phi[e];
    }
  cd v[RTE_NUM_DIRS], w[RTE_NUM_DIRS];
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
    v[d] = 1.0;
  cd lambda = 0.0;
  for (int it = 0; it < 20000; ++it)
  {
    double norm = 0.0;
    for (int e = 0; e < RTE_NUM_DIRS; ++e)
    {
      w[e] = 0.0;
      for (int d = 0; d < RTE_NUM_DIRS; ++d)
        w[e] += T[e][d] * v[d];
      norm += std::norm(w[e]);
    }
    cd num = 0.0, den = 0.0;
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
    {
      num += std::conj(v[d]) * w[d];
      den += std::conj(v[d]) * v[d];
    }
    lambda = num / den;
    norm = std::sqrt(norm);
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
      v[d] = w[d] / norm;
  }
  return lambda.real();
}

void CheckCoefficient()
{
  const double k0[3] = { 0, 0, 0 };
  const double cases[][3] = { { 0.757, 0.99, 0.0 }, { 0.757, 0.9, 0.0 }, { 0.999, 0.99, 0.0 },
                              { 0.51, 0.99, 0.0 }, { 0.999, 0.99, 0.5 }, { 0.757, 1.0, 0.3 } };
  for (const auto& c : cases)
  {
    const double kk = 0.02;
    const double kx[3] = { kk, 0, 0 }, kd[3] = { kk / std::sqrt(3.0), kk / std::sqrt(3.0), kk / std::sqrt(3.0) };
    const double l0 = SlowestEigenvalue(c[0], c[1], c[2], k0);
    const double Dx = (l0 - SlowestEigenvalue(c[0], c[1], c[2], kx)) / (kk * kk);
    const double Dd = (l0 - SlowestEigenvalue(c[0], c[1], c[2], kd)) / (kk * kk);
    const double D = rte::LatticeDiffusionCoefficient(c[0], c[1], c[2], 0.5);
    const double errX = std::fabs(Dx / D - 1.0), errD = std::fabs(Dd / D - 1.0);
    const double lam0Err = std::fabs(l0 - (1.0 - c[0] * (1.0 - c[1])));
    RTE_REPORT("D_L(alpha %.3f, a %.2f, g %.1f) = %.5f; symbol: %.5f along x, %.5f along the diagonal "
               "(rel. diff %.1e, %.1e, tolerance 1e-2); lambda_0 off by %.1e (tolerance 1e-6)",
               c[0], c[1], c[2], D, Dx, Dd, errX, errD, lam0Err);
    RTE_CHECK(errX < 1e-2 && errD < 1e-2, "D_L %.5f vs the symbol's %.5f / %.5f", D, Dx, Dd);
    RTE_CHECK(lam0Err < 1e-6, "lambda_0 %.8f", l0);
  }
}

struct Run
{
  rte::PipelineResult r;
  bool ok = false;
};

// the in-scatter rule of every run (the default, ThickStep, unless a check sets another)
rte::InScatterQuadrature gQuadrature = rte::InScatterQuadrature::ThickStep;

Run Solve(rte::Backend& backend, const rte::Scene& scene, rte::IterationAcceleration a,
          double tolerance, int maxIterations, bool bootstrap = false)
{
  Run run;
  rte::PipelineOptions po;
  po.iteration.quadrature = gQuadrature;
  po.initial.bootstrapQuadrature = gQuadrature;
  po.initial.bootstrap = bootstrap;
  po.iteration.acceleration = a;
  po.iteration.tolerance = tolerance;
  po.iteration.maxIterations = maxIterations;
  const rte::Status st = rte::RunPipeline(backend, scene, po, run.r);
  RTE_CHECK(st.Ok(), "RunPipeline: %s", st.message.c_str());
  run.ok = st.Ok();
  return run;
}

std::size_t Negatives(const std::vector<float>& v)
{
  std::size_t bad = 0;
  for (float x : v)
    bad += (!std::isfinite(x) || x < 0.0f) ? 1 : 0;
  return bad;
}

// Plain (run to `plainTolerance` on `plainBackend`) against accelerated (to `tolerance`, Auto, on
// `backend`): the same solution. With a GPU backend the correction must be solved on the device.
void Compare(rte::Backend& plainBackend, rte::Backend& backend, const char* name,
             const rte::Scene& scene, double tolerance, double plainTolerance, double maxDifference,
             int maxAccelerated, bool expectOn, bool bootstrap = false,
             rte::IterationAcceleration mode = rte::IterationAcceleration::Auto)
{
  Run plain = Solve(plainBackend, scene, rte::IterationAcceleration::Off, plainTolerance, 20000, bootstrap);
  Run fast = Solve(backend, scene, mode, tolerance, 20000, bootstrap);
  if (!plain.ok || !fast.ok)
    return;
  const double diff = rte::RelativeL2(fast.r.radiance.data, plain.r.radiance.data);
  const bool on = fast.r.report.acceleration == rte::IterationAcceleration::Synthetic;
  RTE_REPORT("%s: plain %d iterations (to %.0e), accelerated %d (to %.0e, %s, %d corrections); "
             "relative L2 difference %.2e (tolerance %.0e); %s",
             name, plain.r.report.iterations, plainTolerance, fast.r.report.iterations, tolerance,
             rte::IterationAccelerationName(fast.r.report.acceleration),
             fast.r.report.accelerationSolves, diff, maxDifference,
             fast.r.report.accelerationNote.c_str());
  RTE_CHECK(on == expectOn, "%s: acceleration %s, expected %s", name,
            rte::IterationAccelerationName(fast.r.report.acceleration), expectOn ? "on" : "off");
  RTE_CHECK(fast.r.report.reason == rte::StopReason::Converged, "%s: accelerated run stopped: %s",
            name, rte::StopReasonName(fast.r.report.reason));
  RTE_CHECK(plain.r.report.reason == rte::StopReason::Converged, "%s: plain run stopped: %s", name,
            rte::StopReasonName(plain.r.report.reason));
  RTE_CHECK(diff <= maxDifference, "%s: accelerated and plain differ by %.2e", name, diff);
  RTE_CHECK(fast.r.report.iterations <= maxAccelerated, "%s: %d accelerated iterations (at most %d)",
            name, fast.r.report.iterations, maxAccelerated);
  if (!bootstrap)
  {
    const std::size_t bad = Negatives(fast.r.radiance.data);
    RTE_CHECK(bad == 0, "%s: %zu negative or non-finite radiance values", name, bad);
  }
  if (on && backend.Kind() != rte::BackendKind::CPU)
    RTE_CHECK(fast.r.report.accelerationNote.find("solved on the device") != std::string::npos,
              "%s: the correction is not solved on the device (%s)", name,
              fast.r.report.accelerationNote.c_str());
}

void Compare(rte::Backend& backend, const char* name, const rte::Scene& scene, double tolerance,
             double plainTolerance, double maxDifference, int maxAccelerated, bool expectOn)
{
  Compare(backend, backend, name, scene, tolerance, plainTolerance, maxDifference, maxAccelerated,
          expectOn);
}

// The convergence table's iteration-error estimate (residual x rho / (1 - rho)) of the accelerated
// iteration against its true distance from the converged solution (relative L1, as in
// Kernels.Physics for the plain iteration): within a factor 3 wherever it is given, and given by
// iteration 12.
void CheckErrorEstimate(rte::Backend& backend, const rte::Scene& scene)
{
  Run converged = Solve(backend, scene, rte::IterationAcceleration::Synthetic, 1e-7, 2000);
  if (!converged.ok)
    return;
  for (int its : { 6, 9, 12, 15 })
  {
    Run r = Solve(backend, scene, rte::IterationAcceleration::Synthetic, 0.0, its);
    if (!r.ok)
      return;
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < r.r.radiance.data.size(); ++i)
    {
      num += std::fabs(static_cast<double>(r.r.radiance.data[i]) - converged.r.radiance.data[i]);
      den += std::fabs(static_cast<double>(converged.r.radiance.data[i]));
    }
    const double truth = num / den;
    const double estimate = r.r.report.history.back().iterationError;
    const bool marked = r.r.report.history.back().accelerated;
    if (its == 15)
    {
      std::string rates;
      const auto& h = r.r.report.history;
      for (std::size_t i = 1; i < h.size(); ++i)
      {
        char b[32];
        std::snprintf(b, sizeof b, " %.3f", h[i].change / h[i - 1].change);
        rates += b;
      }
      RTE_REPORT("accelerated change ratios per iteration:%s", rates.c_str());
    }
    RTE_REPORT("accelerated, after %d iterations: true iteration error %.3e, estimate %.3e (ratio %.2f, "
               "tolerance 1/3 .. 3); the table marks the iteration accelerated: %s",
               its, truth, estimate, estimate > 0.0 ? estimate / truth : -1.0, marked ? "yes" : "no");
    RTE_CHECK(marked, "iteration %d is not marked accelerated in the convergence table", its);
    if (its >= 12)
      RTE_CHECK(estimate > 0.0, "no iteration-error estimate after %d accelerated iterations", its);
    if (truth > 1e-6 && estimate > 0.0)
      RTE_CHECK(estimate > truth / 3.0 && estimate < 3.0 * truth,
                "accelerated iteration-error estimate %.3e vs true %.3e after %d iterations", estimate,
                truth, its);
  }
}

// The bootstrap (rte/Diffusion.h) gives a source with negative entries and a fixed point with
// negative values; a limited correction diverged there (1e11 after 160 sweeps on the MCX
// inclusion scene). Accelerated and plain must converge to the same solution.
rte::Scene BootstrapBall()
{
  const int n = 40;
  rte::Scene s = rtetest::Cube(n, 1.0, 0.99);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
      {
        const double dx = i - 26.0, dy = j - 20.0, dz = k - 20.0;
        if (dx * dx + dy * dy + dz * dz < 64.0)
          s.medium.extinction[(static_cast<std::size_t>(k) * n + j) * n + i] = 10.0f; // a dense ball
      }
  s.lights[0].position = { { 10.0, 20.0, 20.0 } }; // outside it
  return s;
}

void CheckBootstrap(rte::Backend& backend)
{
  const rte::Scene s = BootstrapBall();
  Run plain = Solve(backend, s, rte::IterationAcceleration::Off, 1e-9, 20000, true);
  Run fast = Solve(backend, s, rte::IterationAcceleration::Synthetic, 1e-7, 2000, true);
  if (!plain.ok || !fast.ok)
    return;
  const double diff = rte::RelativeL2(fast.r.radiance.data, plain.r.radiance.data);
  std::size_t negative = 0;
  for (float v : plain.r.radiance.data)
    negative += v < 0.0f ? 1 : 0;
  RTE_REPORT("bootstrapped, dense ball beside the light, 40^3: plain %d iterations (to 1e-9), "
             "accelerated %d (to 1e-7, %s); %zu negative radiance values in the plain solution; "
             "relative L2 difference %.2e (tolerance 1e-5)",
             plain.r.report.iterations, fast.r.report.iterations,
             rte::StopReasonName(fast.r.report.reason), negative, diff);
  RTE_CHECK(fast.r.initial.bootstrapped, "the bootstrap did not run");
  RTE_CHECK(fast.r.report.reason == rte::StopReason::Converged, "bootstrapped, accelerated: %s",
            rte::StopReasonName(fast.r.report.reason));
  RTE_CHECK(diff <= 1e-5, "bootstrapped: accelerated and plain differ by %.2e", diff);
  RTE_CHECK(fast.r.report.iterations <= 100, "bootstrapped: %d accelerated iterations (at most 100)",
            fast.r.report.iterations);
}

void CheckSlabs(const rte::Scene& scene)
{
  rte::SlabRunOptions one;
  one.slabs = 1;
  one.pipeline.iteration.tolerance = 1e-7;
  one.pipeline.iteration.maxIterations = 5000;
  rte::SlabRunResult r1;
  rte::Status st = rte::RunSlabs(scene, one, r1);
  RTE_CHECK(st.Ok(), "1 slab: %s", st.message.c_str());
  for (const auto& cfg : { std::make_pair(2, 1), std::make_pair(3, 4) })
  {
    rte::SlabRunOptions o = one;
    o.slabs = cfg.first;
    o.pipeline.iteration.haloExchangePeriod = cfg.second;
    rte::SlabRunResult rs;
    st = rte::RunSlabs(scene, o, rs);
    RTE_CHECK(st.Ok(), "%d slabs: %s", cfg.first, st.message.c_str());
    if (!st)
      continue;
    const double diff = rte::RelativeL2(rs.mediaFluence, r1.mediaFluence);
    const double tol = cfg.second == 1 ? 1e-5 : 1e-5;
    RTE_REPORT("%d slabs, K = %d: %d iterations, %d corrections (1 slab: %d, %d); media fluence "
               "differs from 1 slab by %.2e (tolerance %.0e)",
               cfg.first, cfg.second, rs.report.iterations, rs.report.accelerationSolves,
               r1.report.iterations, r1.report.accelerationSolves, diff, tol);
    RTE_CHECK(rs.report.acceleration == rte::IterationAcceleration::Synthetic, "%d slabs: not accelerated",
              cfg.first);
    RTE_CHECK(rs.report.reason == rte::StopReason::Converged, "%d slabs: %s", cfg.first,
              rte::StopReasonName(rs.report.reason));
    RTE_CHECK(diff <= tol, "%d slabs, K = %d differ by %.2e", cfg.first, cfg.second, diff);
    if (cfg.second == 1)
      RTE_CHECK(rs.report.iterations == r1.report.iterations, "2 slabs at K = 1: %d iterations, 1 slab %d",
                rs.report.iterations, r1.report.iterations);
  }
}

} // namespace

// The correction solved on a GPU backend's device (SyntheticAcceleration::CorrectOn): Auto turns
// it on, and it reaches the CPU backend's plain fixed point within the same bounds as the CPU
// correction does (the case, albedo 1, the void with a 1e4 jump, and the bootstrap's
// negative source, where the correction is linear).
int DeviceSide(rte::BackendKind kind)
{
  std::string note;
  std::unique_ptr<rte::Backend> device = rte::CreateBackend(kind, &note);
  if (!device || device->Kind() != kind)
    return rtetest::BackendUnavailable(rte::BackendKindName(kind), note);
  std::printf("the correction on %s\n", device->Description().c_str());
  std::unique_ptr<rte::Backend> cpu = rte::CreateCpuBackend(0);
  // Auto where it uses the device-side correction; on CUDA, until kSyntheticAutoOnCuda,
  // Diffusion synthetic (what Auto would then choose is the same on these scenes)
  const rte::IterationAcceleration mode = kind == rte::BackendKind::CUDA && !rte::kSyntheticAutoOnCuda
    ? rte::IterationAcceleration::Synthetic : rte::IterationAcceleration::Auto;
  Compare(*cpu, *device, "albedo 0.99, 64^3", rtetest::Cube(64, 1.0, 0.99), 1e-7, 1e-9, 1e-5, 60, true,
          false, mode);
  Compare(*cpu, *device, "albedo 1, 40^3", rtetest::Cube(40, 1.0, 1.0), 1e-7, 1e-10, 1e-5, 60, true,
          false, mode);
  {
    rte::Scene s = rtetest::Cube(40, 0.1, 0.99);
    const int n = 40;
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
        {
          const std::size_t p = (static_cast<std::size_t>(k) * n + j) * n + i;
          if (i < n / 4)
            s.medium.extinction[p] = 0.0f;
          else if (i > n / 2)
            s.medium.extinction[p] = 1000.0f;
        }
    // with the midpoint rule, where Auto corrects this scene (ThickStep's plain sweeps need no
    // correction here: the CPU checks above)
    gQuadrature = rte::InScatterQuadrature::Midpoint;
    Compare(*cpu, *device, "void and a 1e4 jump, midpoint rule, 40^3", s, 1e-7, 1e-9, 1e-5, 200, true,
            false, mode);
    gQuadrature = rte::InScatterQuadrature::ThickStep;
  }
  Compare(*cpu, *device, "bootstrapped dense ball beside the light, 40^3", BootstrapBall(), 1e-7, 1e-9,
          1e-5, 100, true, true, mode);
  Compare(*cpu, *device, "thin (sigma_t h 0.2), 40^3", rtetest::Cube(40, 0.2, 0.9), 1e-7, 1e-7, 1e-5, 400, false,
          false, mode);
  // a device-side correction that fails (RTE_FAULT_INJECTION=Correction:0:3: the third one):
  // the acceleration turns off with the reason, plain sweeps reach the same solution
  {
    const rte::Scene s = rtetest::Cube(32, 1.0, 0.99);
    Run plain = Solve(*cpu, s, rte::IterationAcceleration::Off, 1e-9, 20000);
    setenv("RTE_FAULT_INJECTION", "Correction:0:3", 1);
    Run fast = Solve(*device, s, rte::IterationAcceleration::Synthetic, 1e-7, 20000);
    unsetenv("RTE_FAULT_INJECTION");
    if (plain.ok && fast.ok)
    {
      const double diff = rte::RelativeL2(fast.r.radiance.data, plain.r.radiance.data);
      RTE_REPORT("failed correction at the 3rd: turned off at iteration %d, %d iterations, %s, "
                 "%.2e from plain; %s", fast.r.report.accelerationTurnedOffAt, fast.r.report.iterations,
                 rte::StopReasonName(fast.r.report.reason), diff, fast.r.report.accelerationNote.c_str());
      RTE_CHECK(fast.r.report.accelerationTurnedOffAt == 3 &&
                  fast.r.report.accelerationNote.find("device-side correction failed at iteration 3") != std::string::npos &&
                  fast.r.report.accelerationNote.find("injected fault") != std::string::npos,
                "a failed device-side correction: turned off at %d (%s)", fast.r.report.accelerationTurnedOffAt,
                fast.r.report.accelerationNote.c_str());
      RTE_CHECK(fast.r.report.reason == rte::StopReason::Converged && diff <= 1e-5,
                "after a failed correction: %s, %.2e from plain", rte::StopReasonName(fast.r.report.reason), diff);
    }
  }
  return RTE_TEST_RESULT();
}

// The device-side correction's memory per point (SyntheticOperator::DeviceBytes, what the GPU
// backends check before the upload; docs/Memory.md quotes it): measured 127-129 bytes per point
// on 32^3-96^3 (albedo 0.99 cubes, every point corrected); the check keeps it in 100-140.
void CheckDeviceBytes()
{
  for (int n : { 32, 64, 96 })
  {
    const rte::Scene s = rtetest::Cube(n, 1.0, 0.99);
    rte::Problem problem;
    rte::Status st = rte::MakeProblem(s, rte::Slab(), problem);
    std::unique_ptr<rte::SyntheticAcceleration> accel;
    if (st)
      st = rte::SyntheticAcceleration::Create(problem, rte::InScatterQuadrature::Midpoint, 0, accel);
    const rte::SyntheticOperator* op = nullptr;
    if (st)
      st = accel->DeviceOperator(op);
    RTE_CHECK(st.Ok(), "%d^3: %s", n, st.message.c_str());
    if (!st)
      continue;
    const double perPoint = static_cast<double>(op->DeviceBytes()) / problem.StoredPoints();
    RTE_REPORT("device-side correction, %d^3: %zu coarse levels (coarsest %zu nodes), %.1f bytes per point",
               n, op->levels.size(), op->levels.empty() ? std::size_t(0) : op->levels.back().n, perPoint);
    RTE_CHECK(perPoint >= 100.0 && perPoint <= 140.0, "%d^3: %.1f bytes per point (100-140)", n, perPoint);
  }
}

// albedo 0.99 on 192^3 (sigma_t = 1 /mm, 1 mm voxels): at most 60 accelerated iterations (plain
// sweeps take 143 to 1e-5). With one CG step per correction the correction grew from iteration 5
// on, the safeguard turned it off at 7 and the polluted iterate took 543 sweeps; with three it
// shrinks for 20 corrections, then the safeguard still turns it off (a known limitation,
// docs/Acceleration.md) and 16 plain sweeps finish: 36 in all, on the CPU and on CUDA alike.
// No plain run (minutes on two cores): the iteration count is the check; the safeguard's
// iteration is printed.
int LargeGrid(const char* backendName)
{
  std::unique_ptr<rte::Backend> backend;
  if (backendName)
  {
    const rte::BackendKind kind = rte::BackendKind::CUDA;
    std::string note;
    backend = rte::CreateBackend(kind, &note);
    if (!backend || backend->Kind() != kind)
      return rtetest::BackendUnavailable(backendName, note);
  }
  else
    backend = rte::CreateCpuBackend(0);
  std::printf("albedo 0.99, 192^3 on %s\n", backend->Description().c_str());
  Run fast = Solve(*backend, rtetest::Cube(192, 1.0, 0.99), rte::IterationAcceleration::Synthetic, 1e-5, 2000);
  if (!fast.ok)
    return RTE_TEST_RESULT();
  const rte::IterationReport& r = fast.r.report;
  RTE_REPORT("albedo 0.99, 192^3: %d accelerated iterations (at most 60), %d corrections, %d CG "
             "iterations, %.1f s; safeguard at iteration %d (0: never); %s",
             r.iterations, r.accelerationSolves, r.accelerationCgIterations, r.seconds,
             r.accelerationTurnedOffAt, r.accelerationNote.c_str());
  RTE_CHECK(r.acceleration == rte::IterationAcceleration::Synthetic, "acceleration %s",
            rte::IterationAccelerationName(r.acceleration));
  RTE_CHECK(r.reason == rte::StopReason::Converged, "stopped: %s", rte::StopReasonName(r.reason));
  RTE_CHECK(r.iterations <= 60, "%d accelerated iterations (at most 60)", r.iterations);
  const std::size_t bad = Negatives(fast.r.radiance.data);
  RTE_CHECK(bad == 0, "%zu negative or non-finite radiance values", bad);
  return RTE_TEST_RESULT();
}

int main(int argc, char** argv)
{
  if (argc > 1 && !std::strcmp(argv[1], "large"))
  {
    if (argc > 2 && std::strcmp(argv[2], "CUDA"))
    {
      std::fprintf(stderr, "usage: rte_test_acceleration large [CUDA]\n");
      return 2;
    }
    return LargeGrid(argc > 2 ? argv[2] : nullptr);
  }
  if (argc > 1)
  {
    if (!std::strcmp(argv[1], "OpenCL"))
      return DeviceSide(rte::BackendKind::OpenCL);
    if (!std::strcmp(argv[1], "CUDA"))
      return DeviceSide(rte::BackendKind::CUDA);
    std::fprintf(stderr, "usage: rte_test_acceleration [OpenCL|CUDA] | large [CUDA]\n");
    return 2;
  }
  CheckCoefficient();
  CheckDeviceBytes();
  std::unique_ptr<rte::Backend> cpu = rte::CreateCpuBackend(0);
  // 2. the case: at most 60 iterations; plain run to 1e-9 (about 1100 sweeps)
  Compare(*cpu, "albedo 0.99, 64^3", rtetest::Cube(64, 1.0, 0.99), 1e-7, 1e-9, 1e-5, 60, true);
  // 3. albedo 1; a void beside a 1e4 jump in sigma_t; a thin medium (no correction)
  Compare(*cpu, "albedo 1, 40^3", rtetest::Cube(40, 1.0, 1.0), 1e-7, 1e-10, 1e-5, 60, true);
  {
    rte::Scene s = rtetest::Cube(40, 0.1, 0.99);
    const int n = 40;
    s.medium.uniformAlbedo = 0.99f;
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
        {
          const std::size_t p = (static_cast<std::size_t>(k) * n + j) * n + i;
          if (i < n / 4)
            s.medium.extinction[p] = 0.0f; // void
          else if (i > n / 2)
            s.medium.extinction[p] = 1000.0f; // 1e4 x the rest
        }
    // ThickStep's plain sweeps converge about as fast as the midpoint rule's accelerated ones
    // here (181 against 173 to 1e-7 on this VM), so Auto leaves the correction off; with the
    // midpoint rule it is on
    Compare(*cpu, "void and a 1e4 jump, 40^3", s, 1e-7, 1e-9, 1e-5, 250, false);
    gQuadrature = rte::InScatterQuadrature::Midpoint;
    Compare(*cpu, "void and a 1e4 jump, midpoint rule, 40^3", s, 1e-7, 1e-9, 1e-5, 200, true);
    gQuadrature = rte::InScatterQuadrature::ThickStep;
  }
  Compare(*cpu, "thin (sigma_t h 0.2), 40^3", rtetest::Cube(40, 0.2, 0.9), 1e-7, 1e-7, 1e-12, 400, false);
  // the range of anisotropy where the correction is stable (Acceleration.h): backward
  // scattering and forward scattering in a conservative medium get none (both diverged to 1e35
  // before the rule: an odd-even mode grows), forward scattering with some absorption does
  Compare(*cpu, "backward g -0.5, albedo 1, sigma_t h 3 (no correction), 20^3",
          rtetest::Cube(20, 3.0, 1.0, -0.5), 1e-7, 1e-7, 1e-12, 4000, false);
  // (at sigma_t h 30 the thick-step weight is at its floor, RTE_THICK_STEP_MIN_WEIGHT: about
  // 4600 plain sweeps in a conservative medium)
  Compare(*cpu, "forward g 0.2, albedo 1, sigma_t h 30 (no correction), 16^3",
          rtetest::Cube(16, 30.0, 1.0, 0.2), 1e-7, 1e-7, 1e-12, 6000, false);
  // ThickStep: plain sweeps, 63 to 1e-7 (the correction would take 61); midpoint: corrected
  Compare(*cpu, "forward g 0.3, albedo 0.97, sigma_t h 10, 20^3", rtetest::Cube(20, 10.0, 0.97, 0.3),
          1e-7, 1e-9, 1e-5, 120, false);
  gQuadrature = rte::InScatterQuadrature::Midpoint;
  Compare(*cpu, "forward g 0.3, albedo 0.97, sigma_t h 10, midpoint rule, 20^3",
          rtetest::Cube(20, 10.0, 0.97, 0.3), 1e-7, 1e-9, 1e-5, 40, true);
  gQuadrature = rte::InScatterQuadrature::ThickStep;
  Compare(*cpu, "forward g 0.9 (no correction), 32^3", rtetest::Cube(32, 5.0, 0.99, 0.9), 1e-7, 1e-7, 1e-12,
          4000, false);
  // 4. slabs
  CheckSlabs(rtetest::Cube(32, 1.0, 0.99));
  // 5. the convergence table's error estimate; 6. the bootstrap's negative source
  CheckErrorEstimate(*cpu, rtetest::Cube(40, 1.0, 0.99));
  CheckBootstrap(*cpu);
  return RTE_TEST_RESULT();
}
