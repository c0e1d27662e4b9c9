#include "rte/Effects.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <chrono>
#include <limits>

namespace rte
{
namespace
{
std::string Fmt(const char* fmt, double a, double b = 0.0, double c = 0.0)
{
  const int n = std::snprintf(nullptr, 0, fmt, a, b, c);
  if (n <= 0)
    return std::string();
  std::string out(static_cast<std::size_t>(n) + 1, '\0');
  std::snprintf(&out[0], out.size(), fmt, a, b, c);
  out.resize(static_cast<std::size_t>(n));
  return out;
}

// Optical depth along the segment from `from` to `to` (world units), nearest-point sampling at
// a quarter of the smallest spacing: an estimate for the analysis, not the direct term.
double OpticalDepthAlong(const Scene& s, const double from[3], const double to[3])
{
  const GridGeometry& g = s.grid;
  const double h = g.SmallestSpacing();
  const double d[3] = { to[0] - from[0], to[1] - from[1], to[2] - from[2] };
  const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (!(len > 0.0))
    return 0.0;
  const int steps = static_cast<int>(std::min(1.0e6, std::ceil(len / (0.25 * h))));
  const double dt = len / steps;
  double tau = 0.0;
  for (int n = 0; n < steps; ++n)
  {
    const double t = (n + 0.5) / steps;
    int idx[3];
    bool inside = true;
    for (int c = 0; c < 3; ++c)
    {
      const double x = (from[c] + t * d[c] - g.origin[c]) / g.spacing[c];
      idx[c] = static_cast<int>(std::lround(x));
      inside = inside && idx[c] >= 0 && idx[c] < g.dims[c];
    }
    if (inside)
    {
      const std::size_t p = (static_cast<std::size_t>(idx[2]) * g.dims[1] + idx[1]) * g.dims[0] + idx[0];
      tau += s.medium.extinction[p] * dt;
    }
  }
  return tau;
}
} // namespace

const char* EffectsName(Effects e)
{
  switch (e)
  {
    case Effects::Auto: return "Auto";
    case Effects::DirectOnly: return "DirectOnly";
    case Effects::SingleScattering: return "SingleScattering";
    case Effects::MultipleScattering: return "MultipleScattering";
    case Effects::Nothing: return "Nothing";
  }
  return "?";
}

namespace
{
// The medium's statistics: occupied points and their bounding box, albedo and g ranges, the
// largest optical thickness per step, and the largest optical (and transport optical) extent
// along any grid line
void AnalyzeMedium(const Scene& s, SceneAnalysis& a)
{
  const GridGeometry& g = s.grid;
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const double h = g.SmallestSpacing();
  a.albedoMin = a.anisotropyMin = std::numeric_limits<double>::max();
  a.albedoMax = a.anisotropyMax = -std::numeric_limits<double>::max();
  int box[6] = { nx, -1, ny, -1, nz, -1 };
  std::vector<double> lineX(static_cast<std::size_t>(ny) * nz, 0.0),
    lineY(static_cast<std::size_t>(nx) * nz, 0.0), lineZ(static_cast<std::size_t>(nx) * ny, 0.0);
  std::vector<double> trX(lineX.size(), 0.0), trY(lineY.size(), 0.0), trZ(lineZ.size(), 0.0);
  std::size_t p = 0;
  float maxSigma = 0.0f;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i, ++p)
      {
        const float sigma = s.medium.extinction[p];
        if (!(sigma > 0.0f))
          continue;
        ++a.occupiedPoints;
        maxSigma = std::max(maxSigma, sigma);
        const double alb = s.medium.albedo.empty() ? s.medium.uniformAlbedo : s.medium.albedo[p];
        const double an =
          s.medium.anisotropy.empty() ? s.medium.uniformAnisotropy : s.medium.anisotropy[p];
        a.albedoMin = std::min(a.albedoMin, alb);
        a.albedoMax = std::max(a.albedoMax, alb);
        a.anisotropyMin = std::min(a.anisotropyMin, an);
        a.anisotropyMax = std::max(a.anisotropyMax, an);
        box[0] = std::min(box[0], i);
        box[1] = std::max(box[1], i);
        box[2] = std::min(box[2], j);
        box[3] = std::max(box[3], j);
        box[4] = std::min(box[4], k);
        box[5] = std::max(box[5], k);
        lineX[static_cast<std::size_t>(k) * ny + j] += sigma * g.spacing[0];
        lineY[static_cast<std::size_t>(k) * nx + i] += sigma * g.spacing[1];
        lineZ[static_cast<std::size_t>(j) * nx + i] += sigma * g.spacing[2];
        const double sigmaTr = sigma * (1.0 - alb * an);
        trX[static_cast<std::size_t>(k) * ny + j] += sigmaTr * g.spacing[0];
        trY[static_cast<std::size_t>(k) * nx + i] += sigmaTr * g.spacing[1];
        trZ[static_cast<std::size_t>(j) * nx + i] += sigmaTr * g.spacing[2];
      }
  if (a.occupiedPoints == 0)
  {
    a.albedoMin = a.albedoMax = a.anisotropyMin = a.anisotropyMax = 0.0;
  }
  std::copy(box, box + 6, a.occupiedBox);
  a.maxOpticalThicknessPerStep = maxSigma * h;
  for (double v : lineX)
    a.opticalExtent = std::max(a.opticalExtent, v);
  for (double v : lineY)
    a.opticalExtent = std::max(a.opticalExtent, v);
  for (double v : lineZ)
    a.opticalExtent = std::max(a.opticalExtent, v);
  for (const std::vector<double>* line : { &trX, &trY, &trZ })
    for (double v : *line)
      a.transportOpticalExtent = std::max(a.transportOpticalExtent, v);
  a.multipleScatteringEstimate =
    a.occupiedPoints ? std::max(0.0, a.albedoMax) * (1.0 - std::exp(-a.opticalExtent)) : 0.0;
}

// Per light: the nearest occupied point (over the occupied points; a grid of 10^7 points and a
// few lights is a fraction of a second), the optical depth to it, and the fluence bounds
LightAnalysis AnalyzeLight(const Scene& s, const SceneAnalysis& a, const PointLight& l)
{
  const GridGeometry& g = s.grid;
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const double h = g.SmallestSpacing();
  LightAnalysis la;
  la.power = l.power;
  double best = std::numeric_limits<double>::max();
  double nearest[3] = { 0, 0, 0 };
  std::size_t p = 0;
  for (int k = 0; k < nz && a.occupiedPoints; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i, ++p)
      {
        if (!(s.medium.extinction[p] > 0.0f))
          continue;
        const double x[3] = { g.origin[0] + i * g.spacing[0], g.origin[1] + j * g.spacing[1],
          g.origin[2] + k * g.spacing[2] };
        const double d2 = (x[0] - l.position[0]) * (x[0] - l.position[0]) +
          (x[1] - l.position[1]) * (x[1] - l.position[1]) +
          (x[2] - l.position[2]) * (x[2] - l.position[2]);
        if (d2 < best)
        {
          best = d2;
          std::copy(x, x + 3, nearest);
        }
      }
  if (a.occupiedPoints)
  {
    la.distanceToMedium = std::sqrt(best);
    la.opticalDepthToMedium = OpticalDepthAlong(s, l.position.data(), nearest);
    const double r = std::max(la.distanceToMedium, 0.5 * h);
    la.fluenceUpperBound = l.power / (4.0 * M_PI * r * r);
    la.fluenceEstimate = la.fluenceUpperBound * std::exp(-la.opticalDepthToMedium);
  }
  return la;
}
} // namespace

SceneAnalysis AnalyzeScene(const Scene& s)
{
  SceneAnalysis a;
  a.points = s.grid.PointCount();
  AnalyzeMedium(s, a);
  for (const PointLight& l : s.lights)
    a.lights.push_back(AnalyzeLight(s, a, l));
  double strongest = 0.0;
  for (const LightAnalysis& la : a.lights)
    strongest = std::max(strongest, la.fluenceEstimate);
  for (LightAnalysis& la : a.lights)
    la.negligible = strongest > 0.0 && la.fluenceUpperBound < kNegligibleLight * strongest;
  return a;
}

std::string EffectsDecision::Report() const
{
  std::string r = std::string("Effects: ") + EffectsName(chosen) +
    (requested == Effects::Auto ? " (Auto)" : " (requested)");
  for (const std::string& n : notes)
    r += "\n  " + n;
  return r;
}

namespace
{
// what the analysis found: the medium, and each light's distance and optical depth to it
void DescribeScene(const SceneAnalysis& a, EffectsDecision& d)
{
  d.notes.push_back(Fmt("medium: %.0f of %.0f points occupied; albedo %.3g..", static_cast<double>(a.occupiedPoints),
                      static_cast<double>(a.points), a.albedoMin) +
    Fmt("%.3g, anisotropy %.3g..", a.albedoMax, a.anisotropyMin) +
    Fmt("%.3g; optical extent %.3g, per step up to %.3g", a.anisotropyMax, a.opticalExtent,
      a.maxOpticalThicknessPerStep));
  for (std::size_t l = 0; l < a.lights.size(); ++l)
  {
    const LightAnalysis& la = a.lights[l];
    d.notes.push_back("light " + std::to_string(l) +
      Fmt(": power %.3g, %.3g world units and optical depth %.3g from the medium", la.power,
        la.distanceToMedium, la.opticalDepthToMedium));
  }
}

// the effects Auto takes for this scene, and why (one sentence)
Effects AutoEffects(const SceneAnalysis& a, double totalPower, std::string& why)
{
  Effects choice = Effects::MultipleScattering;
  if (a.occupiedPoints == 0)
  {
    choice = Effects::Nothing;
    why = "no medium: sigma_t is 0 everywhere, nothing to solve";
  }
  else if (!(totalPower > 0.0))
  {
    choice = Effects::Nothing;
    why = "no light: every light has power 0, nothing to solve";
  }
  else if (a.albedoMax <= 0.0)
  {
    choice = Effects::DirectOnly;
    why = "albedo 0 everywhere: nothing scatters, the direct term is the whole answer (exact)";
  }
  else if (a.multipleScatteringEstimate < kSingleScatteringThreshold)
  {
    choice = Effects::SingleScattering;
    why = Fmt("optically thin: multiply-scattered share estimated at %.3g (albedo %.3g x (1 - "
              "exp(-optical extent))) < %.3g: single scattering, no iteration",
      a.multipleScatteringEstimate, a.albedoMax, kSingleScatteringThreshold);
  }
  else
  {
    why = Fmt("multiply-scattered share estimated at %.3g >= %.3g: the full multiple-scattering "
              "solve",
      a.multipleScatteringEstimate, kSingleScatteringThreshold);
  }
  return choice;
}

// which stages the chosen effects run, and what they leave out
void ApplyChoice(const SceneAnalysis& a, bool autoMode, EffectsDecision& d)
{
  switch (d.chosen)
  {
    case Effects::Nothing:
      d.diffusionGuess = d.iterate = d.mediaTerm = false;
      break;
    case Effects::DirectOnly:
      d.diffusionGuess = d.iterate = d.mediaTerm = false;
      d.estimatedError = a.albedoMax > 0.0 ? 1.0 : 0.0; // all scattered light is left out
      if (!autoMode && a.albedoMax > 0.0)
        d.notes.push_back("direct term only: the scattered light (all of the rendered radiance) "
                          "is left out");
      break;
    case Effects::SingleScattering:
      d.diffusionGuess = d.iterate = d.mediaTerm = false;
      d.estimatedError = a.multipleScatteringEstimate;
      d.notes.push_back(Fmt("single scattering: the render scatters the direct term once towards "
                            "the eye; left out: multiple scattering, estimated %.3g of the "
                            "rendered radiance; MediaFluence is not computed (0)",
        a.multipleScatteringEstimate));
      break;
    default:
      d.chosen = Effects::MultipleScattering;
      break;
  }
}

// for the full solve: the regime's note, the isotropic kernel where g = 0 everywhere, and (Auto
// only) the crop to the medium's bounding box
void ChooseIterationShortcuts(const Scene& scene, const SceneAnalysis& a, bool autoMode,
                              EffectsDecision& d)
{
  // which media term the measured regime favours (MCX scenes, docs/Accuracy.md): a note only
  if (a.transportOpticalExtent >= kDiffusiveTransportExtent)
    d.notes.push_back(Fmt("transport optical extent %.3g >= %.0f (diffusive): the diffusion solve "
                          "alone (FCCIteration NumberOfIterations = 0) was measured closer to Monte "
                          "Carlo than the converged iteration on every such reference scene "
                          "(extents 12.8-64: L2 1.1-11 %% against 3.2-18 %%, with the transport correction where g >= 0.7, "
                          "near-light scattering and the thick-step rule)",
      a.transportOpticalExtent, kDiffusiveTransportExtent));
  else if (a.transportOpticalExtent < kThinTransportExtent)
    d.notes.push_back(Fmt("transport optical extent %.3g < %.0f (thin): iterate; the diffusion solve "
                          "alone was measured wrong on such reference scenes (absorbed power +51 %% "
                          "at extent 1.5, +5.5 %% at 3.2; the iteration: +4.5 %%, +0.85 %%)",
      a.transportOpticalExtent, kThinTransportExtent));
  d.isotropicKernel = a.anisotropyMin == 0.0 && a.anisotropyMax == 0.0;
  if (d.isotropicKernel)
    d.notes.push_back("g = 0 everywhere: the isotropic kernel (no phase matrix; exact)");
  const int* b = a.occupiedBox;
  int box[6];
  for (int c = 0; c < 3; ++c)
  {
    box[2 * c] = std::max(0, b[2 * c] - 1);
    box[2 * c + 1] = std::min(scene.grid.dims[c] - 1, b[2 * c + 1] + 1);
  }
  const double boxPoints = static_cast<double>(box[1] - box[0] + 1) * (box[3] - box[2] + 1) *
    (box[5] - box[4] + 1);
  if (autoMode && boxPoints <= kCropFraction * static_cast<double>(a.points))
  {
    d.crop = true;
    std::copy(box, box + 6, d.cropBox);
    d.notes.push_back(Fmt("the medium fills %.1f%% of the grid: the iteration runs on its "
                          "bounding box plus one layer (exact inside; the media term outside "
                          "the box, in vacuum, is not computed: 0)",
      100.0 * boxPoints / a.points));
  }
}

// Auto only: lights whose direct fluence in the medium is negligible (never all of them)
void DropNegligibleLights(const SceneAnalysis& a, EffectsDecision& d)
{
  for (std::size_t l = 0; l < a.lights.size(); ++l)
  {
    if (a.lights[l].negligible && d.droppedLights.size() + 1 < a.lights.size())
    {
      d.droppedLights.push_back(static_cast<int>(l));
      d.notes.push_back("light " + std::to_string(l) +
        Fmt(" dropped: its direct fluence in the medium is at most %.3g, below %.0e of the "
            "strongest light's (about %.3g)",
          a.lights[l].fluenceUpperBound, kNegligibleLight,
          a.lights[l].fluenceUpperBound / kNegligibleLight));
    }
  }
}
} // namespace

EffectsDecision DecideEffects(const Scene& scene, const SceneAnalysis& a, Effects requested)
{
  EffectsDecision d;
  d.requested = requested;
  const bool autoMode = requested == Effects::Auto;
  double totalPower = 0.0;
  for (const PointLight& l : scene.lights)
    totalPower += l.power;
  DescribeScene(a, d);
  std::string why;
  const Effects autoChoice = AutoEffects(a, totalPower, why);
  d.chosen = autoMode ? autoChoice : requested;
  if (autoMode)
    d.notes.push_back(why);
  else
    d.notes.push_back(std::string("requested ") + EffectsName(requested) + "; Auto would take " +
      EffectsName(autoChoice) + " (" + why + ")");
  ApplyChoice(a, autoMode, d);
  if (d.iterate)
    ChooseIterationShortcuts(scene, a, autoMode, d);
  if (autoMode && d.chosen != Effects::Nothing)
    DropNegligibleLights(a, d);
  return d;
}

EffectsDecision FixedEffects(Effects requested, const std::string& note)
{
  EffectsDecision d;
  d.requested = requested;
  d.chosen = requested == Effects::Auto ? Effects::MultipleScattering : requested;
  const bool multiple = d.chosen == Effects::MultipleScattering;
  d.diffusionGuess = d.iterate = d.mediaTerm = multiple;
  if (!note.empty())
    d.notes.push_back(note);
  return d;
}

Scene CropScene(const Scene& s, const int box[6])
{
  Scene c;
  c.lights = s.lights;
  const GridGeometry& g = s.grid;
  for (int a = 0; a < 3; ++a)
  {
    c.grid.dims[a] = box[2 * a + 1] - box[2 * a] + 1;
    c.grid.spacing[a] = g.spacing[a];
    c.grid.origin[a] = g.origin[a] + box[2 * a] * g.spacing[a];
  }
  c.medium.uniformAlbedo = s.medium.uniformAlbedo;
  c.medium.uniformAnisotropy = s.medium.uniformAnisotropy;
  for (int k = box[4]; k <= box[5]; ++k)
    for (int j = box[2]; j <= box[3]; ++j)
      for (int i = box[0]; i <= box[1]; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * g.dims[1] + j) * g.dims[0] + i;
        c.medium.extinction.push_back(s.medium.extinction[p]);
        if (!s.medium.albedo.empty())
          c.medium.albedo.push_back(s.medium.albedo[p]);
        if (!s.medium.anisotropy.empty())
          c.medium.anisotropy.push_back(s.medium.anisotropy[p]);
      }
  return c;
}

RadianceField CropField(const RadianceField& f, const std::array<int, 3>& dims, const int box[6])
{
  RadianceField c;
  const std::size_t n = static_cast<std::size_t>(box[1] - box[0] + 1) * (box[3] - box[2] + 1) *
    (box[5] - box[4] + 1);
  c.Resize(n);
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    const float* from = f.Direction(d);
    float* to = c.Direction(d);
    std::size_t q = 0;
    for (int k = box[4]; k <= box[5]; ++k)
      for (int j = box[2]; j <= box[3]; ++j)
        for (int i = box[0]; i <= box[1]; ++i)
          to[q++] = from[(static_cast<std::size_t>(k) * dims[1] + j) * dims[0] + i];
  }
  return c;
}

void PasteField(const RadianceField& c, const std::array<int, 3>& dims, const int box[6],
                RadianceField& whole, float fill)
{
  whole.Resize(static_cast<std::size_t>(dims[0]) * dims[1] * dims[2], fill);
  for (int d = 0; d < RTE_NUM_DIRS; ++d)
  {
    const float* from = c.Direction(d);
    float* to = whole.Direction(d);
    std::size_t q = 0;
    for (int k = box[4]; k <= box[5]; ++k)
      for (int j = box[2]; j <= box[3]; ++j)
        for (int i = box[0]; i <= box[1]; ++i)
          to[(static_cast<std::size_t>(k) * dims[1] + j) * dims[0] + i] = from[q++];
  }
}

} // namespace rte

namespace rte
{
Scene WithoutDroppedLights(const Scene& scene, const EffectsDecision& d)
{
  Scene s = scene;
  s.lights.clear();
  for (std::size_t l = 0; l < scene.lights.size(); ++l)
  {
    if (std::find(d.droppedLights.begin(), d.droppedLights.end(), static_cast<int>(l)) ==
      d.droppedLights.end())
      s.lights.push_back(scene.lights[l]);
  }
  return s;
}

Status RunFCCIterationCropped(Backend& backend, const Scene& scene, const RadianceField& source,
                              RadianceField& radiance, const IterationOptions& options,
                              const int box[6], IterationReport& report,
                              const ProgressFunction& progress)
{
  const Scene cropped = CropScene(scene, box);
  Problem problem;
  Status st = MakeProblem(cropped, Slab(), problem);
  if (!st)
    return st;
  // the solver units of the cropped problem must be those of the whole one (same spacing,
  // same lights): the fields move over unchanged
  const RadianceField q = CropField(source, scene.grid.dims, box);
  RadianceField l = CropField(radiance, scene.grid.dims, box);
  st = RunFCCIteration(backend, problem, q, l, options, report, nullptr, progress);
  if (!st)
    return st;
  PasteField(l, scene.grid.dims, box, radiance, 0.0f);
  return Status::Success();
}

Status RunPipelineWithEffects(Backend& backend, const Scene& sceneIn, const PipelineOptions& options,
                              Effects effects, EffectsRun& run)
{
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  Status st = ValidateScene(sceneIn);
  if (!st)
    return st;
  run.analysis = AnalyzeScene(sceneIn);
  run.decision = DecideEffects(sceneIn, run.analysis, effects);
  run.analysisSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
  const EffectsDecision& d = run.decision;
  const Scene scene = WithoutDroppedLights(sceneIn, d);
  PipelineResult& r = run.result;
  st = MakeProblem(scene, Slab(), r.problem);
  if (!st)
    return st;
  const std::size_t n = r.problem.StoredPoints();
  double power = 0.0;
  for (const PointLight& l : scene.lights)
    power += l.power;
  if (d.chosen == Effects::Nothing && !(power > 0.0))
  {
    // no light: every field is 0
    r.initial.directFluence.assign(n, 0.0f);
    r.initial.opticalDepth.assign(n * r.problem.lights.size(), 0.0f);
    r.initial.source.Resize(n);
    r.initial.mediaRadiance.Resize(n);
    r.radiance.Resize(n);
    r.report.reason = StopReason::ZeroSolution;
    run.totalSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
    return Status::Success();
  }
  // (no medium: the direct term is still the fluence in the vacuum)
  InitialApproximationOptions io = options.initial;
  io.diffusionGuess = io.diffusionGuess && d.diffusionGuess;
  const Clock::time_point ti = Clock::now();
  const std::vector<float> march = BuildMarchField(r.problem);
  st = RunInitialApproximation(backend, r.problem, march, io, r.initial);
  r.initialSeconds = std::chrono::duration<double>(Clock::now() - ti).count();
  if (!st)
    return st;
  if (!d.iterate)
  {
    r.initial.source.Resize(n);
    r.initial.mediaRadiance.Resize(n);
    r.radiance.Resize(n);
    r.report = IterationReport();
  }
  else
  {
    r.radiance = r.initial.mediaRadiance;
    st = d.crop ? RunFCCIterationCropped(backend, scene, r.initial.source, r.radiance,
                    options.iteration, d.cropBox, r.report)
                : RunFCCIteration(backend, r.problem, r.initial.source, r.radiance,
                    options.iteration, r.report);
    if (!st)
      return st;
  }
  run.totalSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return Status::Success();
}
} // namespace rte
