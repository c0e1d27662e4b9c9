#include "rte/Pipeline.h"

#include <chrono>

namespace rte
{

Status RunPipeline(Backend& backend, const Scene& scene, const PipelineOptions& options,
                   PipelineResult& result)
{
  Status st = ValidateScene(scene);
  if (!st)
  {
    return st;
  }
  st = MakeProblem(scene, Slab(), result.problem);
  if (!st)
  {
    return st;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<float> march = BuildMarchField(result.problem);
  st = RunInitialApproximation(backend, result.problem, march, options.initial, result.initial);
  result.initialSeconds =
    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!st)
  {
    return st;
  }
  result.radiance = result.initial.mediaRadiance;
  return RunFCCIteration(backend, result.problem, result.initial.source, result.radiance,
                         options.iteration, result.report);
}

PipelineOptions FilterDefaultOptions()
{
  PipelineOptions options;
  options.initial.nearLightCells = 0;
  options.iteration.stoppingTest = StoppingTest::Decades;
  return options;
}

bool PrepareFilterScene(Scene& scene, TransportCorrection mode)
{
  const double gMax = MaxForwardAnisotropy(scene.medium);
  const bool corrected = TransportCorrectionApplies(mode, gMax > 0.0,
    gMax >= kTransportCorrectionAnisotropy, /*mediaTerm=*/true);
  if (corrected)
  {
    ApplyTransportCorrection(scene.medium);
  }
  return corrected;
}

std::vector<double> TotalFluence(const PipelineResult& r, InScatterQuadrature quadrature)
{
  const std::vector<float> media = OutputMediaFluence(r.problem, r.radiance, r.report.iterations,
    &r.initial.diffusionFluence, &r.initial.nearLightFluence, quadrature);
  const double scale = r.problem.FluenceScale();
  std::vector<double> total(media.size());
  for (std::size_t p = 0; p < media.size(); ++p)
  {
    total[p] = (static_cast<double>(media[p]) + r.initial.directFluence[p]) * scale;
  }
  return total;
}

} // namespace rte
