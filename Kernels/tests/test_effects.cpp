// Effects: every shortcut Auto takes gives the full multiple-scattering solve's answer within
// the accuracy Auto claims for it, and the table of docs/Effects.md (scene, effects chosen,
// time against the full solve, error against the full solve) is printed from the same runs.
//
//   no medium / no light  -> nothing solved; the full solve's media term and image are 0
//   albedo 0              -> direct term only; exact (the full solve's media term is 0)
//   optically thin        -> single scattering; image error <= the estimate Auto reports,
//                            which is < kSingleScatteringThreshold (5%)
//   a small medium in a large grid -> iteration cropped to its box; media term inside the box
//                            equal to the full solve's (relative L2 1e-5), image 1e-5
//   a negligible far light -> dropped; total fluence differs by <= 1e-4 of its maximum
//   thicker media          -> multiple scattering (the estimate is >= 5% and is checked to be
//                            an upper bound of the single-scattering error there too)
// Usage: rte_test_effects [CPU|OpenCL|CUDA] [--table file.md]
#include "Check.h"

#include "rte/Compare.h"
#include "rte/Backend.h"
#include "rte/Effects.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace
{
std::unique_ptr<rte::Backend> g_backend;
std::string g_table;

using rte::RelativeL2;

using rtetest::Cube;

// The rendered radiance of a run: single scattering of the direct term, plus the media term
// when the run computed one.
std::vector<float> Render(const rte::EffectsRun& run)
{
  const rte::PipelineResult& r = run.result;
  rte::RenderInputs in;
  in.opticalDepth = &r.initial.opticalDepth;
  in.mediaRadiance = run.decision.mediaTerm ? &r.radiance : nullptr;
  const double dir[3] = { 0.3, -1.0, 0.4 }, up[3] = { 0, 0, 1 };
  rte::CameraSpec cam = rte::AutoCamera(r.problem.grid, dir, up, 30.0, 64, 64);
  rte::RenderImage image;
  rte::Status st = rte::RunVolumeRender(*g_backend, r.problem, in, cam, image);
  RTE_CHECK(st.Ok(), "render: %s", st.message.c_str());
  // in world units, so that runs with different light sets compare
  for (float& v : image.radiance)
    v = static_cast<float>(v * r.problem.FluenceScale());
  return image.radiance;
}

std::vector<float> TotalFluence(const rte::EffectsRun& run)
{
  const rte::PipelineResult& r = run.result;
  std::vector<float> m = rte::MediaFluence(r.problem, r.radiance);
  for (std::size_t p = 0; p < m.size(); ++p)
    m[p] = static_cast<float>((m[p] + r.initial.directFluence[p]) * r.problem.FluenceScale());
  return m;
}

struct Compared
{
  rte::EffectsRun autoRun, fullRun;
  double imageError = 0.0, fluenceError = 0.0, speedup = 1.0;
};

Compared Compare(const char* name, const rte::Scene& scene, int iterations = 400)
{
  Compared c;
  rte::PipelineOptions po;
  po.iteration.maxIterations = iterations;
  po.iteration.tolerance = 1e-6;
  rte::Status st = rte::RunPipelineWithEffects(*g_backend, scene, po, rte::Effects::Auto, c.autoRun);
  RTE_CHECK(st.Ok(), "%s, Auto: %s", name, st.message.c_str());
  st = rte::RunPipelineWithEffects(*g_backend, scene, po, rte::Effects::MultipleScattering,
    c.fullRun);
  RTE_CHECK(st.Ok(), "%s, full: %s", name, st.message.c_str());
  if (!st)
    return c;
  const std::vector<float> a = Render(c.autoRun), f = Render(c.fullRun);
  c.imageError = RelativeL2(a, f);
  c.fluenceError = RelativeL2(TotalFluence(c.autoRun), TotalFluence(c.fullRun));
  c.speedup = c.fullRun.totalSeconds / std::max(1e-9, c.autoRun.totalSeconds);
  const rte::EffectsDecision& d = c.autoRun.decision;
  std::string shortcuts = rte::EffectsName(d.chosen);
  if (d.crop)
    shortcuts += ", cropped";
  if (!d.droppedLights.empty())
    shortcuts += ", " + std::to_string(d.droppedLights.size()) + " light(s) dropped";
  if (d.iterate && d.isotropicKernel)
    shortcuts += ", isotropic kernel";
  char row[512];
  std::snprintf(row, sizeof row, "| %s | %s | %.3f s | %.3f s | %.1fx | %.2e | %.2e | %.3g |\n",
    name, shortcuts.c_str(), c.autoRun.totalSeconds, c.fullRun.totalSeconds, c.speedup,
    c.imageError, c.fluenceError, c.autoRun.analysis.multipleScatteringEstimate);
  g_table += row;
  RTE_REPORT("%-40s %-40s auto %.3f s, full %.3f s (%.1fx), image error %.2e, fluence error "
             "%.2e, multiple-scattering estimate %.3g",
    name, shortcuts.c_str(), c.autoRun.totalSeconds, c.fullRun.totalSeconds, c.speedup,
    c.imageError, c.fluenceError, c.autoRun.analysis.multipleScatteringEstimate);
  return c;
}
} // namespace

int main(int argc, char** argv)
{
  rte::BackendKind kind = rte::BackendKind::CPU;
  std::string tablePath;
  for (int i = 1; i < argc; ++i)
  {
    if (!std::strcmp(argv[i], "OpenCL"))
      kind = rte::BackendKind::OpenCL;
    else if (!std::strcmp(argv[i], "CUDA"))
      kind = rte::BackendKind::CUDA;
    else if (!std::strcmp(argv[i], "--table") && i + 1 < argc)
      tablePath = argv[++i];
  }
  std::string note;
  g_backend = rte::CreateBackend(kind, &note);
  if (!g_backend || g_backend->Kind() != kind)
  {
    return rtetest::BackendUnavailable(rte::BackendKindName(kind), note);
  }
  RTE_REPORT("backend: %s", g_backend->Description().c_str());

  // the regime note on the media term: transport optical extent sigma_t (1 - a g) x 32 voxels
  {
    struct Regime
    {
      double sigma, albedo, g;
    };
    const Regime regimes[] = { { 1.0, 0.9, 0.0 },    // extent 32: diffusive
                               { 0.5, 0.99, 0.9 },   // 32 x 0.5 x 0.109 = 1.74: thin
                               { 0.05, 0.9, 0.6 },   // 0.74: thin
                               { 0.2, 0.9, 0.0 } };  // 6.4: between, no note
    for (const Regime& r : regimes)
    {
      rte::Scene s = Cube(32, r.sigma, r.albedo, r.g);
      const rte::SceneAnalysis a = rte::AnalyzeScene(s);
      const std::string report = rte::DecideEffects(s, a, rte::Effects::MultipleScattering).Report();
      const double extent = 32.0 * r.sigma * (1.0 - r.albedo * r.g);
      const bool diffusive = extent >= rte::kDiffusiveTransportExtent;
      const bool thin = extent < rte::kThinTransportExtent;
      const bool hasDiffusive = report.find("(diffusive)") != std::string::npos;
      const bool hasThin = report.find("(thin)") != std::string::npos;
      RTE_REPORT("regime note: sigma_t %.2g, albedo %.2g, g %.2g: transport extent %.3g (analysis %.3g): %s",
                 r.sigma, r.albedo, r.g, extent, a.transportOpticalExtent,
                 hasDiffusive ? "diffusive" : hasThin ? "thin" : "no note");
      RTE_CHECK(std::fabs(a.transportOpticalExtent - extent) <= 1e-4 * extent,
                "transport optical extent %.6g, expected %.6g", a.transportOpticalExtent, extent);
      RTE_CHECK(hasDiffusive == diffusive && hasThin == thin,
                "extent %.3g: the report says diffusive %d thin %d", extent, hasDiffusive, hasThin);
    }
  }

  // no medium
  {
    rte::Scene s = Cube(24, 0.0, 0.9);
    Compared c = Compare("no medium (sigma_t = 0)", s);
    RTE_CHECK(c.autoRun.decision.chosen == rte::Effects::Nothing, "no medium: Auto chose %s",
      rte::EffectsName(c.autoRun.decision.chosen));
    double full = 0.0;
    for (float v : Render(c.fullRun))
      full = std::max(full, static_cast<double>(v));
    RTE_CHECK(full == 0.0, "no medium: the full solve renders %g", full);
    RTE_CHECK(c.fluenceError < 1e-6, "no medium: the fluence (the direct term in vacuum) "
      "differs from the full solve's by %.3e", c.fluenceError);
  }
  // no light power
  {
    rte::Scene s = Cube(24, 0.3, 0.9);
    s.lights[0].power = 0.0;
    Compared c = Compare("no light (power 0)", s);
    RTE_CHECK(c.autoRun.decision.chosen == rte::Effects::Nothing, "no light: Auto chose %s",
      rte::EffectsName(c.autoRun.decision.chosen));
  }
  // albedo 0: direct only, exact
  {
    Compared c = Compare("absorber (albedo 0), 32^3, tau 0.3/voxel", Cube(32, 0.3, 0.0));
    RTE_CHECK(c.autoRun.decision.chosen == rte::Effects::DirectOnly, "albedo 0: Auto chose %s",
      rte::EffectsName(c.autoRun.decision.chosen));
    RTE_CHECK(c.fluenceError == 0.0 && c.imageError == 0.0,
      "albedo 0: direct only differs from the full solve (fluence %g, image %g)", c.fluenceError,
      c.imageError);
  }
  // optically thin and thicker media: the estimate against the measured single-scattering error
  const double taus[] = { 0.0002, 0.0005, 0.001, 0.002, 0.005, 0.02, 0.2 };
  const double albedos[] = { 0.5, 0.99 };
  for (double a : albedos)
    for (double tauVoxel : taus)
      for (double g : { 0.0, 0.9 })
      {
        const int n = 32;
        char name[128];
        std::snprintf(name, sizeof name, "cube 32^3, optical extent %.2g, albedo %.2f, g %.1f",
          tauVoxel * (n - 1), a, g);
        Compared c = Compare(name, Cube(n, tauVoxel, a, g));
        const rte::EffectsDecision& d = c.autoRun.decision;
        if (d.chosen == rte::Effects::SingleScattering)
        {
          RTE_CHECK(c.imageError <= d.estimatedError && d.estimatedError < rte::kSingleScatteringThreshold,
            "%s: single-scattering image error %.3e above the estimate %.3e", name, c.imageError,
            d.estimatedError);
        }
        else
        {
          RTE_CHECK(d.chosen == rte::Effects::MultipleScattering, "%s: Auto chose %s", name,
            rte::EffectsName(d.chosen));
          // the estimate also bounds what single scattering would have cost here
          rte::EffectsRun single;
          rte::PipelineOptions po;
          rte::Status st = rte::RunPipelineWithEffects(*g_backend, Cube(n, tauVoxel, a, g), po,
            rte::Effects::SingleScattering, single);
          RTE_CHECK(st.Ok(), "%s single: %s", name, st.message.c_str());
          const double e = RelativeL2(Render(single), Render(c.fullRun));
          const double estimate = c.autoRun.analysis.multipleScatteringEstimate;
          RTE_REPORT("    single scattering there: image error %.3e, estimate %.3e", e, estimate);
          RTE_CHECK(e <= estimate, "%s: the estimate %.3e does not bound the single-scattering "
            "error %.3e", name, estimate, e);
          RTE_CHECK(c.imageError < 1e-5, "%s: multiple scattering differs from itself? %.3e",
            name, c.imageError);
        }
      }
  // a small medium in a large grid: the iteration cropped to its box (exact inside)
  {
    rte::Scene s = Cube(64, 0.0, 0.9);
    const int lo = 24, hi = 40;
    for (int k = lo; k < hi; ++k)
      for (int j = lo; j < hi; ++j)
        for (int i = lo; i < hi; ++i)
          s.medium.extinction[(static_cast<std::size_t>(k) * 64 + j) * 64 + i] = 0.4f;
    s.lights[0].position = { { 31.5, 31.5, 31.5 } };
    Compared c = Compare("16^3 medium in a 64^3 grid, albedo 0.9", s);
    RTE_CHECK(c.autoRun.decision.crop, "small medium: Auto did not crop");
    RTE_CHECK(c.imageError < 1e-5, "cropped: image differs by %.3e", c.imageError);
    // the media term inside the box is the full solve's
    const int* b = c.autoRun.decision.cropBox;
    const rte::RadianceField ca = rte::CropField(c.autoRun.result.radiance, s.grid.dims, b);
    const rte::RadianceField cf = rte::CropField(c.fullRun.result.radiance, s.grid.dims, b);
    const double inside = RelativeL2(ca.data, cf.data);
    RTE_REPORT("    media term inside the box vs the full solve: %.3e", inside);
    RTE_CHECK(inside < 1e-5, "cropped: media term inside the box differs by %.3e", inside);
  }
  // a negligible light: dropped, the answer unchanged within 1e-4 of its maximum
  {
    rte::Scene s = Cube(32, 0.2, 0.9);
    rte::PointLight weak;
    weak.position = { { 15.5, 15.5, -2000.0 } };
    weak.power = 1.0;
    s.lights.push_back(weak);
    Compared c = Compare("cube 32^3 + a weak light 2000 voxels away", s);
    RTE_CHECK(c.autoRun.decision.droppedLights.size() == 1, "weak light: %zu dropped",
      c.autoRun.decision.droppedLights.size());
    const std::vector<float> fa = TotalFluence(c.autoRun), ff = TotalFluence(c.fullRun);
    double maxDiff = 0.0, maxVal = 0.0;
    for (std::size_t p = 0; p < ff.size(); ++p)
    {
      maxDiff = std::max(maxDiff, std::fabs(static_cast<double>(fa[p]) - ff[p]));
      maxVal = std::max(maxVal, static_cast<double>(ff[p]));
    }
    RTE_REPORT("    largest fluence change %.3e of the maximum", maxDiff / maxVal);
    RTE_CHECK(maxDiff <= 1e-4 * maxVal, "dropped light changes the fluence by %.3e of its max",
      maxDiff / maxVal);
  }
  if (!tablePath.empty())
  {
    std::ofstream f(tablePath);
    f << "| scene | effects chosen by Auto | Auto | full solve | speed-up | image error | "
         "total fluence error | multiple-scattering share estimated |\n|---|---|---|---|---|---|---|---|\n"
      << g_table;
  }
  return RTE_TEST_RESULT();
}
