// Physics tests of the solver core against closed forms and energy conservation. No VTK.
// Usage: rte_test_physics [backend]   (backend: CPU (default), OpenCL, CUDA)
#include "Check.h"

#include "rte/Backend.h"
#include "rte/PhaseTable.h"
#include "rte/Physics.h"
#include "rte/Pipeline.h"
#include "rte/Scenes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace
{
rte::BackendKind g_kind = rte::BackendKind::CPU;

std::unique_ptr<rte::Backend> MakeBackend()
{
  std::string note;
  std::unique_ptr<rte::Backend> b = rte::CreateBackend(g_kind, &note);
  return b;
}

// Fraction of an isotropic point source's unscattered power that leaves the box [lo, hi]:
// (1/4pi) int exp(-sigma_t d(omega)) domega, by a Fibonacci-sphere quadrature (independent of
// the solver's ray marching).
double DirectEscapeFraction(const double light[3], const double lo[3], const double hi[3],
                            double sigmaT, int samples)
{
  double sum = 0.0;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int s = 0; s < samples; ++s)
  {
    const double z = 1.0 - 2.0 * (s + 0.5) / samples;
    const double r = std::sqrt(1.0 - z * z);
    const double phi = golden * s;
    const double d[3] = { r * std::cos(phi), r * std::sin(phi), z };
    double t = 1e300;
    for (int a = 0; a < 3; ++a)
    {
      if (d[a] > 0)
        t = std::min(t, (hi[a] - light[a]) / d[a]);
      else if (d[a] < 0)
        t = std::min(t, (lo[a] - light[a]) / d[a]);
    }
    sum += std::exp(-sigmaT * t);
  }
  return sum / samples;
}

void TestPhaseTableMoments()
{
  double worstNorm = 0.0, worstMean = 0.0;
  const std::vector<float>& table = rte::PhaseTable();
  for (int s = 0; s <= 1000; ++s)
  {
    const float g = -0.999f + 1.998f * s / 1000.0f;
    float kappa[5];
    rtePhaseKernel(table.data(), g, kappa);
    double norm = 0.0, mean = 0.0;
    for (int k = 0; k < 5; ++k)
    {
      RTE_CHECK(kappa[k] >= 0.0f, "kappa[%d] = %g < 0 at g = %g", k, kappa[k], g);
      norm += rte::kDotClassMultiplicity[k] * kappa[k];
      mean += rte::kDotClassMultiplicity[k] * rte::kDotClassCosine[k] * kappa[k];
    }
    worstNorm = std::max(worstNorm, std::fabs(norm - 1.0));
    worstMean = std::max(worstMean, std::fabs(mean - g));
  }
  // float table: both moments to float rounding
  RTE_CHECK(worstNorm < 1e-5, "energy normalisation error %g", worstNorm);
  RTE_CHECK(worstMean < 1e-5, "mean cosine error %g", worstMean);
  RTE_REPORT("phase table: |sum m kappa - 1| <= %.2e, |mean cosine - g| <= %.2e (tolerance 1e-5)",
             worstNorm, worstMean);
  // the plain sampled kernel would not keep the mean cosine: the reason for the table
  RTE_REPORT("  (plain HG samples at g = 0.9 have mean cosine %.4f; moment-matched gamma = %.4f)",
             rte::SampledMeanCosine(0.9), rte::MomentMatchedKernel(0.9).gamma);
}

void TestBallAverage()
{
  // closed form against a direct numerical integral over the ball in spherical coordinates
  // (midpoint rule in radius and cosine; independent of the closed form's derivation)
  const double b = 1.0;
  double worst = 0.0;
  for (double r : { 0.0, 0.3, 0.7, 1.5, 2.0, 3.0, 4.5, 10.0 })
  {
    const int n = 2000;
    double sum = 0.0;
    for (int a = 0; a < n; ++a)
    {
      const double rho = (a + 0.5) * b / n;
      if (r < b)
      {
        // the light inside the ball: the cosine integral is singular at rho = r, so take the
        // mean over the sphere of radius rho in closed form, (1/(2 r rho)) ln((r+rho)/|r-rho|)
        // (or 1/rho^2 at r = 0), and integrate over rho numerically
        const double shell = r == 0.0
          ? 1.0 / (rho * rho)
          : std::log((r + rho) / std::fabs(r - rho)) / (2.0 * r * rho);
        sum += 4.0 * M_PI * rho * rho * shell * (b / n);
        continue;
      }
      for (int c = 0; c < n; ++c)
      {
        const double mu = -1.0 + (c + 0.5) * 2.0 / n;
        const double d2 = r * r + rho * rho + 2.0 * r * rho * mu;
        sum += 2.0 * M_PI * rho * rho / d2 * (b / n) * (2.0 / n);
      }
    }
    const double numeric = sum / (4.0 / 3.0 * M_PI * b * b * b);
    const double formula =
      rteInverseSquareBallAverage(static_cast<float>(r), static_cast<float>(b));
    const double err = std::fabs(formula - numeric) / numeric;
    worst = std::max(worst, err);
  }
  RTE_CHECK(worst < 2e-3, "ball average relative error %g", worst);
  RTE_REPORT("ball-averaged 1/r^2: worst relative error %.2e (tolerance 2e-3)", worst);
}

// Pure absorber, light at the centre: fluence = P exp(-sigma_t r) / (4 pi r^2).
void TestPureAbsorber()
{
  rte::SceneOptions o;
  o.dims = { { 41, 41, 41 } };
  o.extinction = 0.1;
  o.albedo = 0.0;
  o.lightPower = 3.0;
  rte::Scene scene = rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
  auto backend = MakeBackend();
  rte::PipelineOptions po;
  po.iteration.maxIterations = 5;
  rte::PipelineResult res;
  rte::Status st = rte::RunPipeline(*backend, scene, po, res);
  RTE_CHECK(st.Ok(), "%s", st.message.c_str());
  if (!st)
    return;
  const double scale = res.problem.FluenceScale();
  const std::vector<float> media = rte::MediaFluence(res.problem, res.radiance);
  double worst = 0.0, mediaMax = 0.0;
  for (int k = 0; k < 41; ++k)
    for (int j = 0; j < 41; ++j)
      for (int i = 0; i < 41; ++i)
      {
        const double dx = i - 20.0, dy = j - 20.0, dz = k - 20.0;
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
        const std::size_t p = (static_cast<std::size_t>(k) * 41 + j) * 41 + i;
        mediaMax = std::max(mediaMax, static_cast<double>(media[p]));
        if (r < 2.0)
          continue;
        const double exact = 3.0 * std::exp(-0.1 * r) / (4.0 * M_PI * r * r);
        const double got = (res.initial.directFluence[p] + media[p]) * scale;
        worst = std::max(worst, std::fabs(got - exact) / exact);
      }
  RTE_CHECK(worst < 0.01, "pure absorber worst relative error %g", worst);
  RTE_CHECK(mediaMax == 0.0, "albedo 0 must give no media fluence, got %g", mediaMax);
  RTE_REPORT("pure absorber: worst relative error %.2e at r >= 2 voxels (tolerance 1e-2)", worst);
}

// Energy balance on a homogeneous scattering cube (albedo 0.9), light off-grid near the centre.
void TestEnergyBalance()
{
  rte::SceneOptions o;
  o.dims = { { 32, 32, 32 } };
  o.extinction = 0.1;
  o.albedo = 0.9;
  rte::Scene scene = rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
  scene.lights[0].position = { { 15.3, 15.6, 16.2 } };
  auto backend = MakeBackend();
  rte::PipelineOptions po;
  po.iteration.maxIterations = 2000;
  po.iteration.tolerance = 1e-7;
  rte::PipelineResult res;
  rte::Status st = rte::RunPipeline(*backend, scene, po, res);
  RTE_CHECK(st.Ok(), "%s", st.message.c_str());
  if (!st)
    return;
  const rte::EnergyBalance eb =
    rte::ComputeEnergyBalance(res.problem, res.initial.opticalDepth, res.initial.source, res.radiance);
  const double lo[3] = { -0.5, -0.5, -0.5 }, hi[3] = { 31.5, 31.5, 31.5 };
  const double light[3] = { 15.3, 15.6, 16.2 };
  const double directEscaped = eb.emitted * DirectEscapeFraction(light, lo, hi, 0.1, 400000);
  const double total = eb.directAbsorbed + eb.mediaAbsorbed + eb.mediaEscaped + directEscaped;
  const double err = std::fabs(total - eb.emitted) / eb.emitted;
  const double mediaErr = std::fabs(eb.directScattered - eb.mediaAbsorbed - eb.mediaEscaped) /
    eb.directScattered;
  RTE_REPORT("energy balance (albedo 0.9, %d iterations, residual %.1e): emitted %.6f, absorbed "
             "%.6f (direct %.6f, media %.6f), escaped %.6f (direct %.6f, media %.6f)",
             res.report.iterations, res.report.residual, eb.emitted,
             eb.directAbsorbed + eb.mediaAbsorbed, eb.directAbsorbed, eb.mediaAbsorbed,
             directEscaped + eb.mediaEscaped, directEscaped, eb.mediaEscaped);
  RTE_REPORT("  relative imbalance %.2e (tolerance 2e-2); media-term bookkeeping %.2e (tolerance 1e-4)",
             err, mediaErr);
  RTE_CHECK(err < 0.02, "energy imbalance %g", err);
  RTE_CHECK(mediaErr < 1e-4, "discrete media balance %g", mediaErr);
}

// Residual non-increasing after the first few iterations; outputs finite and non-negative.
void TestMonotoneAndFinite(rte::SceneKind kind, const char* name, double g)
{
  rte::SceneOptions o;
  o.dims = { { 24, 24, 24 } };
  o.extinction = 0.3;
  o.albedo = 0.95;
  o.anisotropy = g;
  rte::Scene scene = rte::MakeScene(kind, o);
  auto backend = MakeBackend();
  rte::PipelineOptions po;
  po.iteration.maxIterations = 150;
  po.iteration.tolerance = 0.0;
  rte::PipelineResult res;
  rte::Status st = rte::RunPipeline(*backend, scene, po, res);
  RTE_CHECK(st.Ok(), "%s", st.message.c_str());
  if (!st)
    return;
  int increases = 0;
  double worstRise = 0.0;
  const auto& h = res.report.history;
  for (std::size_t i = 5; i < h.size(); ++i)
  {
    // below a relative residual of 1e-6 the change is float rounding of a converged field
    // (each value carries a relative error of 6e-8), which is not a trend to test
    if (h[i].residual < 1e-6)
      break;
    // the absolute L1 change is provably non-increasing (the transport operator's column sums
    // are 1 - alpha(1 - a) <= 1); allow float rounding only
    const double rise = (h[i].change - h[i - 1].change) / std::max(h[i - 1].change, 1e-300);
    if (rise > 1e-5)
    {
      ++increases;
      worstRise = std::max(worstRise, rise);
    }
  }
  RTE_CHECK(increases == 0, "%s: residual increased %d times (worst %g)", name, increases, worstRise);
  bool finite = true, nonNegative = true;
  for (float v : res.radiance.data)
  {
    finite = finite && std::isfinite(v);
    nonNegative = nonNegative && v >= 0.0f;
  }
  for (float v : res.initial.directFluence)
  {
    finite = finite && std::isfinite(v);
    nonNegative = nonNegative && v >= 0.0f;
  }
  RTE_CHECK(finite, "%s: non-finite output", name);
  RTE_CHECK(nonNegative, "%s: negative output", name);
  RTE_REPORT("%s: %zu residuals, change %.3e -> %.3e, increases after 5: %d; finite %d, >= 0 %d",
             name, h.size(), h.front().change, h.back().change, increases, finite, nonNegative);
}

// Scenes whose derived quantities would leave the float range are refused with a message that
// names the property (found by the fuzzer: a spacing of 6.6e28 next to 2.4 gave NaN sources).
void TestValidationRanges()
{
  rte::Scene base;
  base.grid.dims = { { 4, 4, 4 } };
  base.medium.extinction.assign(64, 1.0f);
  rte::PointLight light;
  light.position = { { 1.5, 1.5, 1.5 } };
  base.lights.push_back(light);
  RTE_CHECK(rte::ValidateScene(base).Ok(), "a plain scene must validate");

  rte::Scene s = base;
  s.grid.spacing = { { 2.87, 6.57e28, 2.39 } };
  rte::Status st = rte::ValidateScene(s);
  RTE_CHECK(!st.Ok() && st.code == rte::ErrorCode::InvalidSpacing &&
              st.message.find("ratio") != std::string::npos,
    "spacing ratio 2.7e28 must be refused, got: %s", st.message.c_str());

  s = base;
  s.grid.spacing = { { 1.0, 1.0, 1000.0 } };
  RTE_CHECK(rte::ValidateScene(s).Ok(), "spacing ratio 1000 is allowed");

  s = base;
  s.lights[0].position = { { 1.0e16, 0.0, 0.0 } };
  st = rte::ValidateScene(s);
  RTE_CHECK(!st.Ok() && st.code == rte::ErrorCode::InvalidLight &&
              st.message.find("position[0]") != std::string::npos,
    "a light 1e16 grid steps away must be refused, got: %s", st.message.c_str());
}

// The convergence table's iteration-error estimate against the true distance of an iterate
// from the converged solution (L1, relative), on the cloud and a homogeneous cube.
void TestIterationErrorEstimate()
{
  for (int kind = 0; kind < 2; ++kind)
  {
    rte::SceneOptions o;
    o.dims = { { 32, 32, 24 } };
    o.albedo = 0.95;
    const rte::Scene scene = rte::MakeScene(
      kind == 0 ? rte::SceneKind::Cloud : rte::SceneKind::HomogeneousCube, o);
    auto backend = MakeBackend();
    rte::PipelineOptions po;
    po.iteration.tolerance = 0.0;
    po.iteration.maxIterations = 3000;
    rte::PipelineResult converged;
    rte::Status st = rte::RunPipeline(*backend, scene, po, converged);
    RTE_CHECK(st.Ok(), "%s", st.message.c_str());
    for (int its : { 10, 30, 60 })
    {
      po.iteration.maxIterations = its;
      rte::PipelineResult r;
      st = rte::RunPipeline(*backend, scene, po, r);
      RTE_CHECK(st.Ok(), "%s", st.message.c_str());
      double num = 0.0, den = 0.0;
      for (std::size_t i = 0; i < r.radiance.data.size(); ++i)
      {
        num += std::fabs(static_cast<double>(r.radiance.data[i]) - converged.radiance.data[i]);
        den += std::fabs(static_cast<double>(converged.radiance.data[i]));
      }
      const double truth = num / den;
      const double estimate = r.report.history.back().iterationError;
      RTE_REPORT("%s after %d iterations: true iteration error %.3e, estimate %.3e (ratio %.2f)",
        kind == 0 ? "cloud" : "cube", its, truth, estimate, estimate / truth);
      // (an estimate needs a settled rate: not at the float floor, where the cloud is after 60
      // iterations with the thick-step rule, 2e-6)
      if (its == 60 && truth > 1e-5)
        RTE_CHECK(estimate > 0.0, "no iteration-error estimate after 60 iterations (true error %.1e)", truth);
      if (truth > 1e-5 && estimate > 0.0) // -1: not yet estimated (the rate has not settled)
        RTE_CHECK(estimate > 0.3 * truth && estimate < 3.0 * truth,
          "iteration-error estimate %.3e vs true %.3e after %d iterations", estimate, truth, its);
    }
  }
}

// A progress callback that asks to stop (a GUI abort) stops the iteration with Aborted.
// The built-in cloud of `dims` on one rank and its initial approximation on `backend`.
void CloudInitial(rte::Backend& backend, std::array<int, 3> dims, rte::Problem& problem,
                  rte::InitialApproximationResult& init)
{
  rte::SceneOptions o;
  o.dims = dims;
  const rte::Scene scene = rte::MakeScene(rte::SceneKind::Cloud, o);
  rte::Status st = rte::MakeProblem(scene, rte::Slab(), problem);
  if (st)
    st = rte::RunInitialApproximation(backend, problem, rte::BuildMarchField(problem),
      rte::InitialApproximationOptions(), init);
  RTE_CHECK(st.Ok(), "%s", st.message.c_str());
}

void TestAbort()
{
  auto backend = MakeBackend();
  rte::Problem problem;
  rte::InitialApproximationResult init;
  CloudInitial(*backend, { { 24, 24, 16 } }, problem, init);
  rte::Status st;
  rte::IterationOptions io;
  io.maxIterations = 1000;
  io.tolerance = 0.0;
  int calls = 0;
  rte::RadianceField radiance = init.mediaRadiance;
  rte::IterationReport report;
  st = rte::RunFCCIteration(*backend, problem, init.source, radiance, io, report, nullptr,
    [&calls](double) { return ++calls < 10; });
  RTE_REPORT("abort: status %s after %d iterations (%s)", rte::ErrorCodeName(st.code),
    report.iterations, rte::StopReasonName(report.reason));
  RTE_CHECK(st.code == rte::ErrorCode::Aborted && report.reason == rte::StopReason::Aborted &&
              report.iterations == 10,
    "abort after 10 progress calls: %s, %d iterations", st.message.c_str(), report.iterations);
}

// Bit-reproducible on one backend and thread count (issue 18): the same problem iterated three
// times (new sessions; the CPU backend with 2 threads, whose pool hands tiles out dynamically)
// gives the same residuals to the last bit, the same stop iteration and the same radiance.
void TestReproducible()
{
  std::string note;
  std::unique_ptr<rte::Backend> backend = rte::CreateBackend(g_kind, &note, 5);
  rte::Problem problem;
  rte::InitialApproximationResult init;
  CloudInitial(*backend, { { 40, 36, 28 } }, problem, init);
  rte::Status st;
  std::vector<double> first;
  std::vector<float> firstRadiance;
  int firstIterations = 0, differing = 0;
  for (int run = 0; run < 3; ++run)
  {
    rte::IterationOptions io;
    io.maxIterations = 400;
    io.tolerance = 1e-6;
    io.acceleration = rte::IterationAcceleration::Off;
    rte::RadianceField radiance = init.mediaRadiance;
    rte::IterationReport report;
    st = rte::RunFCCIteration(*backend, problem, init.source, radiance, io, report);
    RTE_CHECK(st.Ok(), "%s", st.message.c_str());
    std::vector<double> residuals;
    for (const rte::ConvergenceRecord& r : report.history)
      residuals.push_back(r.change);
    if (run == 0)
    {
      first = residuals;
      firstRadiance = radiance.data;
      firstIterations = report.iterations;
      continue;
    }
    differing += (residuals != first || radiance.data != firstRadiance ||
                  report.iterations != firstIterations) ? 1 : 0;
  }
  RTE_REPORT("reproducible: %d iterations, %zu residuals; %d of 2 repeated runs differ in a bit "
             "(residual, stop iteration or radiance)", firstIterations, first.size(), differing);
  RTE_CHECK(differing == 0, "%d of 2 repeated runs differ from the first", differing);
}
} // namespace

int main(int argc, char** argv)
{
  if (argc > 1)
  {
    if (!std::strcmp(argv[1], "OpenCL"))
      g_kind = rte::BackendKind::OpenCL;
    else if (!std::strcmp(argv[1], "CUDA"))
      g_kind = rte::BackendKind::CUDA;
  }
  std::string probeNote;
  auto probe = rte::CreateBackend(g_kind, &probeNote);
  if (!probe || probe->Kind() != g_kind)
  {
    return rtetest::BackendUnavailable(rte::BackendKindName(g_kind), probeNote);
  }
  RTE_REPORT("backend: %s", probe->Description().c_str());
  TestValidationRanges();
  TestIterationErrorEstimate();
  TestAbort();
  TestReproducible();
  TestPhaseTableMoments();
  TestBallAverage();
  TestPureAbsorber();
  TestEnergyBalance();
  TestMonotoneAndFinite(rte::SceneKind::HomogeneousCube, "homogeneous g=0", 0.0);
  TestMonotoneAndFinite(rte::SceneKind::HomogeneousCube, "homogeneous g=0.8", 0.8);
  TestMonotoneAndFinite(rte::SceneKind::Cloud, "cloud", 0.0);
  return RTE_TEST_RESULT();
}
