// The per-decade stopping test (IterationOptions::stoppingTest Decades, issue 13): the global
// relative residual is dominated by the bright region around the light, so the dim far field
// can stop unconverged; Decades also asks the change per sweep to be small in every decade.
//  1. the decade bookkeeping (AccumulateDecades, DecadeResidual) on hand-made values;
//  2. the far field: a cube at albedo 0.5 (sigma_t 1 per spacing: the light's fluence falls by
//     more than 6 decades across it) solved from two different starting guesses (the diffusion
//     solve and the analytic guess), each stopped by the test. Per decade of the fluence below
//     the peak (an independent binning, by the total fluence relative to the peak, as the
//     analysis script does), the mean relative difference between the two answers is what the
//     stopping test leaves unconverged. Decades must bring every decade to <= 1e-3 and stop
//     with a measured per-decade residual <= the tolerance (1e-5); Global is printed beside it
//     (and must be 10x worse, or the scene does not exercise the test). Measured on 2026-12-22
//     (VM, CPU): Global 2.9e-2 in the sixth decade, Decades 1.3e-4 there (the test bounds the
//     change per sweep, like the global residual, not the remaining error, which is larger by
//     rho / (1 - rho) where the far field converges slowly);
//  3. slabs: 2 slabs at K = 1 and 4 with Decades against one rank, media fluence to 1e-4;
//  4. a StoppingTest value that does not exist is an error naming the property and the value.
#include "Check.h"
#include "rte/Backend.h"
#include "rte/Compare.h"
#include "rte/Pipeline.h"
#include "rte/Slabs.h"
#include "rte/Stages.h"

#include <cmath>
#include <cstdio>
#include <vector>

namespace
{
void Bookkeeping()
{
  // 10 points at 1.0 changed by 1e-6 (relative 1e-6), 10 at 1e-3 changed by 1e-7 (1e-4),
  // one at 0 and one NaN (skipped), one at 1e-50 (below the lowest bin: counted in it)
  std::vector<float> before, after;
  for (int i = 0; i < 10; ++i)
  {
    before.push_back(1.0f - 1e-6f);
    after.push_back(1.0f);
    before.push_back(1e-3f - 1e-7f);
    after.push_back(1e-3f);
  }
  before.push_back(0.5f);
  after.push_back(0.0f);
  before.push_back(0.5f);
  after.push_back(std::nanf(""));
  rte::DecadeSums sums;
  rte::AccumulateDecades(before.data(), after.data(), 0, after.size(), sums);
  const double r6 = rte::DecadeResidual(sums, 6, 1);
  const double r6two = rte::DecadeResidual(sums, 6, 2);
  const double r3 = rte::DecadeResidual(sums, 3, 1); // decades 1, 0.1, 0.01: not the 1e-3 bin
  std::printf("decade residual: 6 decades %.3e, over 2 sweeps %.3e, 3 decades %.3e\n", r6, r6two, r3);
  RTE_CHECK(std::fabs(r6 - 1e-4) <= 2e-6, "6 decades: %.3e, expected 1e-4 (the 1e-3 points)", r6);
  RTE_CHECK(std::fabs(r6two - 0.5e-4) <= 1e-6, "over 2 sweeps: %.3e, expected 5e-5", r6two);
  RTE_CHECK(std::fabs(r3 - 1e-6) <= 1e-7, "3 decades: %.3e, expected 1e-6 (the points at 1)", r3);
  rte::DecadeSums empty;
  RTE_CHECK(rte::DecadeResidual(empty, 6, 1) == 0.0, "no points: the residual is not 0");
}

// the mean relative difference of b from a per decade below a's peak (points >= 3 spacings from
// the light, a > 0), decades 1..6
std::vector<double> DecadeDifferences(const std::vector<double>& a, const std::vector<double>& b,
                                      int n, const double* light)
{
  double peak = 0.0;
  std::vector<char> use(a.size(), 0);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * n + j) * n + i;
        const double r = std::sqrt((i - light[0]) * (i - light[0]) + (j - light[1]) * (j - light[1]) +
                                   (k - light[2]) * (k - light[2]));
        if (r >= 3.0 && a[p] > 0.0)
        {
          use[p] = 1;
          peak = std::max(peak, a[p]);
        }
      }
  std::vector<double> sum(6, 0.0), count(6, 0.0);
  for (std::size_t p = 0; p < a.size(); ++p)
  {
    if (!use[p])
      continue;
    const int d = static_cast<int>(std::floor(-std::log10(a[p] / peak)));
    if (d < 0 || d >= 6)
      continue;
    sum[d] += std::fabs(b[p] - a[p]) / a[p];
    count[d] += 1.0;
  }
  for (int d = 0; d < 6; ++d)
    sum[d] = count[d] > 0.0 ? sum[d] / count[d] : 0.0;
  return sum;
}

struct Solved
{
  std::vector<double> total;
  rte::IterationReport report;
};

Solved Solve(rte::Backend& backend, const rte::Scene& scene, rte::StoppingTest test, rte::MediaGuess guess)
{
  rte::PipelineOptions po = rte::FilterDefaultOptions();
  po.iteration.stoppingTest = test;
  po.iteration.maxIterations = 5000;
  po.initial.guess = guess;
  rte::PipelineResult r;
  const rte::Status st = rte::RunPipeline(backend, scene, po, r);
  RTE_CHECK(st.Ok(), "RunPipeline: %s", st.message.c_str());
  Solved s;
  s.report = r.report;
  if (st)
    s.total = rte::TotalFluence(r);
  return s;
}

void FarField(rte::Backend& backend)
{
  const int n = 40;
  const rte::Scene scene = rtetest::Cube(n, 1.0, 0.5);
  const double* light = scene.lights[0].position.data();
  double worst[2] = { 0.0, 0.0 };
  int its[2][2] = { { 0, 0 }, { 0, 0 } };
  const rte::StoppingTest tests[2] = { rte::StoppingTest::Global, rte::StoppingTest::Decades };
  for (int t = 0; t < 2; ++t)
  {
    const Solved a = Solve(backend, scene, tests[t], rte::MediaGuess::Diffusion);
    const Solved b = Solve(backend, scene, tests[t], rte::MediaGuess::Analytic);
    if (a.total.empty() || b.total.empty())
      return;
    its[t][0] = a.report.iterations;
    its[t][1] = b.report.iterations;
    const std::vector<double> diff = DecadeDifferences(a.total, b.total, n, light);
    std::printf("%-7s iterations %d / %d; mean difference per decade:", rte::StoppingTestName(tests[t]),
                its[t][0], its[t][1]);
    for (double d : diff)
    {
      std::printf(" %.1e", d);
      worst[t] = std::max(worst[t], d);
    }
    std::printf("\n");
    for (const Solved* s : { &a, &b })
    {
      RTE_CHECK(s->report.reason == rte::StopReason::Converged, "%s: stopped by %s",
                rte::StoppingTestName(tests[t]), rte::StopReasonName(s->report.reason));
      RTE_CHECK(s->report.stoppingTest == tests[t], "the report says %s",
                rte::StoppingTestName(s->report.stoppingTest));
      if (tests[t] == rte::StoppingTest::Decades)
      {
        RTE_CHECK(s->report.decadeChecks >= 1 && s->report.decadeResidual >= 0.0 &&
                    s->report.decadeResidual <= 1e-5,
                  "Decades: %d checks, last per-decade residual %.3e (tolerance 1e-5)",
                  s->report.decadeChecks, s->report.decadeResidual);
        RTE_CHECK(!s->report.history.empty() && s->report.history.back().decadeResidual >= 0.0,
                  "the convergence record of the stop has no per-decade residual");
      }
      else
        RTE_CHECK(s->report.decadeChecks == 0 && s->report.decadeResidual < 0.0,
                  "Global measured a per-decade residual");
    }
  }
  RTE_CHECK(worst[1] <= 1e-3, "Decades: the two starts differ by %.2e in a decade (bound 1e-3)", worst[1]);
  RTE_CHECK(worst[0] > 10.0 * worst[1], "Global (%.2e) is not clearly worse than Decades (%.2e): the "
            "scene does not exercise the test", worst[0], worst[1]);
  RTE_CHECK(its[1][0] >= its[0][0] && its[1][1] >= its[0][1], "Decades stopped before Global");
}

void Slabs()
{
  rte::Scene scene = rtetest::Cube(24, 1.0, 0.5);
  rte::SlabRunOptions one;
  one.pipeline = rte::FilterDefaultOptions();
  one.pipeline.iteration.maxIterations = 5000;
  rte::SlabRunResult r1;
  rte::Status st = rte::RunSlabs(scene, one, r1);
  RTE_CHECK(st.Ok(), "1 slab: %s", st.message.c_str());
  if (!st)
    return;
  for (int period : { 1, 4 })
  {
    rte::SlabRunOptions o = one;
    o.slabs = 2;
    o.pipeline.iteration.haloExchangePeriod = period;
    rte::SlabRunResult r;
    st = rte::RunSlabs(scene, o, r);
    RTE_CHECK(st.Ok(), "2 slabs, K = %d: %s", period, st.message.c_str());
    if (!st)
      continue;
    const double diff = rte::RelativeL2(r.mediaFluence, r1.mediaFluence);
    std::printf("2 slabs, K = %d: %d iterations (1 slab: %d), per-decade residual %.2e, media fluence "
                "differs by %.2e\n", period, r.report.iterations, r1.report.iterations,
                r.report.decadeResidual, diff);
    RTE_CHECK(diff <= 1e-4, "2 slabs, K = %d: %.2e from 1 slab (bound 1e-4)", period, diff);
    for (const rte::IterationReport& rep : r.slabReports)
      RTE_CHECK(rep.reason == rte::StopReason::Converged && rep.stoppingTest == rte::StoppingTest::Decades &&
                  rep.decadeResidual >= 0.0 && rep.decadeResidual <= 1e-5 &&
                  rep.iterations == r.report.iterations,
                "2 slabs, K = %d: a slab stopped by %s at %d (per-decade residual %.2e)", period,
                rte::StopReasonName(rep.reason), rep.iterations, rep.decadeResidual);
  }
}

void BadValue(rte::Backend& backend)
{
  const rte::Scene scene = rtetest::Cube(8, 1.0, 0.5);
  rte::PipelineOptions po;
  po.iteration.stoppingTest = static_cast<rte::StoppingTest>(5);
  rte::PipelineResult r;
  const rte::Status st = rte::RunPipeline(backend, scene, po, r);
  RTE_CHECK(!st.Ok() && st.code == rte::ErrorCode::InvalidProperty &&
              st.message.find("StoppingTest is 5") != std::string::npos,
            "StoppingTest 5: %s", st.Ok() ? "accepted" : st.message.c_str());
}
} // namespace

int main()
{
  std::unique_ptr<rte::Backend> backend = rte::CreateCpuBackend(0);
  Bookkeeping();
  FarField(*backend);
  Slabs();
  BadValue(*backend);
  return RTE_TEST_RESULT();
}
