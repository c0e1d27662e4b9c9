// rte_warm_start -- where FCCIteration should start after a scene edit (issue 15): iterations to
// the same relative residual from the new initial approximation (cold), from the previous
// solution (warm: what the filter's StartFrom Auto does) and from the previous solution plus the
// change of the initial approximation (warm + delta), and each one's distance from a run to
// 1e-9. Edits: the light moved by 1, 4 and 16 spacings, its power doubled, sigma_t x 1.2.
//
//   rte_warm_start [--json out.json]
#include "rte/Compare.h"
#include "rte/Pipeline.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>

int main(int argc, char** argv)
{
  std::string json;
  for (int i = 1; i < argc; ++i)
    if (!std::strcmp(argv[i], "--json") && i + 1 < argc)
      json = argv[++i];
  auto cpu = rte::CreateCpuBackend(0);
  struct Case
  {
    const char* name;
    rte::SceneKind kind;
    int dims[3];
    double sigma, albedo, g;
  };
  const Case cases[] = {
    { "cloud 64x64x32", rte::SceneKind::Cloud, { 64, 64, 32 }, 0, 0, 0 },
    { "cube 48^3, sigma_t h 1, albedo 0.9", rte::SceneKind::HomogeneousCube, { 48, 48, 48 }, 1.0, 0.9, 0.0 },
    { "cube 40^3, sigma_t h 0.2, albedo 0.9, g 0.5", rte::SceneKind::HomogeneousCube, { 40, 40, 40 }, 0.2, 0.9, 0.5 },
    { "cube 40^3, sigma_t h 1, albedo 0.99 (accelerated)", rte::SceneKind::HomogeneousCube, { 40, 40, 40 }, 1.0, 0.99, 0.0 },
  };
  std::ostringstream out;
  out << "{\"backend\": \"" << cpu->Description() << "\", \"tolerance\": 1e-5, \"runs\": [\n";
  bool first = true;
  std::printf("%-48s %-14s %6s %9s %6s %9s %6s %9s\n", "scene", "edit", "cold", "error", "warm", "error",
              "w+d", "error");
  for (const Case& c : cases)
  {
    rte::SceneOptions o;
    o.dims = { { c.dims[0], c.dims[1], c.dims[2] } };
    if (c.kind == rte::SceneKind::HomogeneousCube)
    {
      o.extinction = c.sigma;
      o.albedo = c.albedo;
      o.anisotropy = c.g;
    }
    const rte::Scene s = rte::MakeScene(c.kind, o);
    rte::PipelineOptions po;
    po.iteration.tolerance = 1e-5;
    po.iteration.maxIterations = 20000;
    rte::PipelineResult r0;
    rte::RunPipeline(*cpu, s, po, r0);
    for (int edit = 0; edit < 5; ++edit)
    {
      rte::Scene s2 = s;
      const char* what = "";
      switch (edit)
      {
        case 0: s2.lights[0].position[0] += 1 * s.grid.spacing[0]; what = "light +1"; break;
        case 1: s2.lights[0].position[0] += 4 * s.grid.spacing[0]; what = "light +4"; break;
        case 2: s2.lights[0].position[0] += 16 * s.grid.spacing[0]; what = "light +16"; break;
        case 3: s2.lights[0].power *= 2.0; what = "power x2"; break;
        default:
          for (auto& v : s2.medium.extinction)
            v *= 1.2f;
          what = "sigma_t x1.2";
      }
      rte::PipelineResult cold, ref;
      rte::RunPipeline(*cpu, s2, po, cold);
      rte::PipelineOptions pr = po;
      pr.iteration.tolerance = 1e-9;
      rte::RunPipeline(*cpu, s2, pr, ref);
      rte::RadianceField warm = r0.radiance;
      rte::IterationReport a;
      rte::RunFCCIteration(*cpu, cold.problem, cold.initial.source, warm, po.iteration, a);
      rte::RadianceField delta = r0.radiance;
      for (std::size_t i = 0; i < delta.data.size(); ++i)
        delta.data[i] += cold.initial.mediaRadiance.data[i] - r0.initial.mediaRadiance.data[i];
      rte::IterationReport b;
      rte::RunFCCIteration(*cpu, cold.problem, cold.initial.source, delta, po.iteration, b);
      const double eCold = rte::RelativeL2(cold.radiance.data, ref.radiance.data);
      const double eWarm = rte::RelativeL2(warm.data, ref.radiance.data);
      const double eDelta = rte::RelativeL2(delta.data, ref.radiance.data);
      std::printf("%-48s %-14s %6d %9.1e %6d %9.1e %6d %9.1e\n", c.name, what, cold.report.iterations,
                  eCold, a.iterations, eWarm, b.iterations, eDelta);
      out << (first ? "" : ",\n") << "  {\"scene\": \"" << c.name << "\", \"edit\": \"" << what
          << "\", \"cold_iterations\": " << cold.report.iterations << ", \"cold_error\": " << eCold
          << ", \"warm_iterations\": " << a.iterations << ", \"warm_error\": " << eWarm
          << ", \"warm_delta_iterations\": " << b.iterations << ", \"warm_delta_error\": " << eDelta << "}";
      first = false;
    }
  }
  out << "\n]}\n";
  if (!json.empty())
  {
    if (FILE* f = std::fopen(json.c_str(), "w"))
    {
      std::fputs(out.str().c_str(), f);
      std::fclose(f);
      std::printf("wrote %s\n", json.c_str());
    }
  }
  return 0;
}
