// rte_solve -- the solver core on a medium from files, without ParaView: the Monte Carlo
// scene checks (Testing/Python/check_mcx_scenes.py) and their GPU runs use it.
//
//   rte_solve --dims NX NY NZ --medium medium.f32 --light X Y Z [--power P] [--spacing H]
//             [--backend CPU|OpenCL|CUDA] [--iterations N] [--tolerance T]
//             [--out fluence.f32] [--json result.json]
//             [--guess analytic|diffusion] [--bootstrap] [--refine F]
//             [--optical-depth auto|exact|propagated] [--march-step S] [--transport-correction auto|off|on]
//             [--near-light N] [--quadrature midpoint|upstream|thick] [--stopping global|decades]
// --stopping picks the stopping test (rte::StoppingTest, FCCIteration's StoppingTest): decades
// (the default, as the filter's: also per decade of magnitude) or global (the grid's residual).
// --quadrature picks the in-scatter rule of the update (rte::InScatterQuadrature, FCCIteration's
// InScatterQuadrature): thick (ThickStep, the default), midpoint, upstream (the paper's).
// --near-light N scatters the first collisions of the cells within N + 1/2 grid steps of the light
// (per axis) by virtual point lights (InitialApproximationOptions::nearLightCells); default 0, as
// RTEInitialApproximation's NearLightCells; -1 off.
// --slabs N [--halo-period K] runs N slabs in threads exchanging every K iterations (rte::RunSlabs,
// the distributed algorithm; the direct term and its bookkeeping are one rank's).
// --refine F solves on the grid refined F times per axis (rte::ResampleScene: the same box,
// spacing h / F) and writes the fluence of the refined grid ((F nx) x (F ny) x (F nz) values).
//
// medium.f32: little-endian float32 [sigma_t][albedo][g], NX*NY*NZ values each, x fastest;
// point (i, j, k) at (i, j, k) * H (origin 0). The light position is in the same world units.
// fluence.f32: float32 [total fluence][direct fluence] per point (world units). The JSON holds
// the iterations, the stop reason, the stage times and the energy bookkeeping.
#include "BenchCommon.h"
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Scenes.h"
#include "rte/Slabs.h"
#include "rte/Stages.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

// a string as JSON text (quotes, backslashes and control characters escaped)
static std::string JsonText(const std::string& in)
{
  std::string o;
  for (char c : in)
  {
    if (c == '"' || c == '\\')
      o += '\\';
    if (static_cast<unsigned char>(c) < 0x20)
      o += ' ';
    else
      o += c;
  }
  return o;
}

int main(int argc, char** argv)
{
  int dims[3] = { 0, 0, 0 };
  double light[3] = { 0, 0, 0 }, power = 1.0, spacing = 1.0, tolerance = 1e-5;
  rte::IterationAcceleration acceleration = rte::IterationAcceleration::Auto;
  int iterations = 2000;
  bool bootstrap = false;
  rte::InScatterQuadrature quadrature = rte::InScatterQuadrature::ThickStep;
  rte::StoppingTest stoppingTest = rte::StoppingTest::Decades; // as FCCIteration's StoppingTest
  rte::TransportCorrection transportCorrection = rte::TransportCorrection::Auto;
  int refine = 1, slabs = 1, haloPeriod = 1;
  rte::MediaGuess guess = rte::MediaGuess::Diffusion;
  rte::OpticalDepthMethod opticalDepth = rte::OpticalDepthMethod::Auto;
  double marchStep = 0.5;
  int nearLight = 0; // as RTEInitialApproximation's NearLightCells
  std::string medium, out, json, backendName = "CPU";
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto need = [&](int n) {
      if (i + n >= argc)
      {
        std::fprintf(stderr, "%s needs %d value(s)\n", a.c_str(), n);
        std::exit(2);
      }
    };
    if (a == "--dims")
    {
      need(3);
      for (int c = 0; c < 3; ++c)
        dims[c] = std::atoi(argv[++i]);
    }
    else if (a == "--light")
    {
      need(3);
      for (int c = 0; c < 3; ++c)
        light[c] = std::atof(argv[++i]);
    }
    else if (a == "--medium")
      need(1), medium = argv[++i];
    else if (a == "--out")
      need(1), out = argv[++i];
    else if (a == "--json")
      need(1), json = argv[++i];
    else if (a == "--backend")
      need(1), backendName = argv[++i];
    else if (a == "--power")
      need(1), power = std::atof(argv[++i]);
    else if (a == "--spacing")
      need(1), spacing = std::atof(argv[++i]);
    else if (a == "--iterations")
      need(1), iterations = std::atoi(argv[++i]);
    else if (a == "--slabs")
      need(1), slabs = std::atoi(argv[++i]);
    else if (a == "--halo-period")
      need(1), haloPeriod = std::atoi(argv[++i]);
    else if (a == "--refine")
      need(1), refine = std::atoi(argv[++i]);
    else if (a == "--transport-correction")
    {
      need(1);
      const std::string t = argv[++i];
      if (t != "auto" && t != "off" && t != "on")
      {
        std::fprintf(stderr, "--transport-correction is '%s': it must be auto, off or on\n", t.c_str());
        return 2;
      }
      transportCorrection = t == "on" ? rte::TransportCorrection::On
        : t == "off" ? rte::TransportCorrection::Off : rte::TransportCorrection::Auto;
    }
    else if (a == "--bootstrap")
      bootstrap = true;
    else if (a == "--quadrature")
    {
      need(1);
      if (!rtebench::ParseQuadrature(argv[++i], quadrature))
        return 2;
    }
    else if (a == "--stopping")
    {
      need(1);
      const std::string sname = argv[++i];
      if (sname != "global" && sname != "decades")
      {
        std::fprintf(stderr, "--stopping is '%s': it must be global or decades\n", sname.c_str());
        return 2;
      }
      stoppingTest = sname == "decades" ? rte::StoppingTest::Decades : rte::StoppingTest::Global;
    }
    else if (a == "--near-light")
      need(1), nearLight = std::atoi(argv[++i]);
    else if (a == "--guess")
    {
      need(1);
      const std::string gname = argv[++i];
      if (gname != "analytic" && gname != "diffusion")
      {
        std::fprintf(stderr, "--guess is '%s': it must be analytic or diffusion\n", gname.c_str());
        return 2;
      }
      guess = gname == "analytic" ? rte::MediaGuess::Analytic : rte::MediaGuess::Diffusion;
    }
    else if (a == "--tolerance")
      need(1), tolerance = std::atof(argv[++i]);
    else if (a == "--march-step")
      need(1), marchStep = std::atof(argv[++i]);
    else if (a == "--optical-depth")
    {
      need(1);
      const std::string oname = argv[++i];
      if (oname != "auto" && oname != "exact" && oname != "propagated")
      {
        std::fprintf(stderr, "--optical-depth is '%s': it must be auto, exact or propagated\n", oname.c_str());
        return 2;
      }
      opticalDepth = oname == "auto" ? rte::OpticalDepthMethod::Auto
        : (oname == "exact" ? rte::OpticalDepthMethod::Exact : rte::OpticalDepthMethod::Propagated);
    }
    else if (a == "--acceleration")
    {
      need(1);
      const std::string aname = argv[++i];
      if (aname != "off" && aname != "synthetic" && aname != "auto")
      {
        std::fprintf(stderr, "--acceleration is '%s': it must be off, synthetic or auto\n", aname.c_str());
        return 2;
      }
      acceleration = aname == "off" ? rte::IterationAcceleration::Off
        : (aname == "synthetic" ? rte::IterationAcceleration::Synthetic : rte::IterationAcceleration::Auto);
    }
    else
    {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  const std::size_t n = static_cast<std::size_t>(dims[0]) * dims[1] * dims[2];
  if (n == 0 || medium.empty())
  {
    std::fprintf(stderr, "usage: rte_solve --dims NX NY NZ --medium medium.f32 --light X Y Z ...\n");
    return 2;
  }
  std::vector<float> m(3 * n);
  std::ifstream f(medium, std::ios::binary);
  if (!f.read(reinterpret_cast<char*>(m.data()), static_cast<std::streamsize>(m.size() * 4)))
  {
    std::fprintf(stderr, "%s: cannot read %zu float32 values\n", medium.c_str(), m.size());
    return 2;
  }
  int exitCode = 0;
  std::unique_ptr<rte::Backend> backend = rtebench::RequireBackend(backendName, &exitCode);
  if (!backend)
    return exitCode;

  rte::Scene scene;
  for (int c = 0; c < 3; ++c)
  {
    scene.grid.dims[c] = dims[c];
    scene.grid.spacing[c] = spacing;
  }
  scene.medium.extinction.assign(m.begin(), m.begin() + n);
  scene.medium.albedo.assign(m.begin() + n, m.begin() + 2 * n);
  scene.medium.anisotropy.assign(m.begin() + 2 * n, m.end());
  rte::PointLight l;
  l.position = { { light[0], light[1], light[2] } };
  l.power = power;
  scene.lights.push_back(l);

  // as RTEInitialApproximation's TransportCorrection does (rte_solve always computes the media term)
  const bool corrected = rte::PrepareFilterScene(scene, transportCorrection);
  if (refine < 1 || refine > 16)
  {
    std::fprintf(stderr, "--refine is %d: it must be 1 to 16\n", refine);
    return 2;
  }
  if (refine > 1)
    scene = rte::ResampleScene(scene, rte::RefinedDims(scene.grid.dims, refine));
  const std::size_t points = scene.grid.PointCount();
  rte::PipelineOptions po;
  po.iteration.maxIterations = iterations;
  po.iteration.tolerance = tolerance;
  po.iteration.acceleration = acceleration;
  po.iteration.quadrature = quadrature;
  po.iteration.stoppingTest = stoppingTest;
  po.initial.bootstrap = bootstrap;
  po.initial.bootstrapQuadrature = quadrature;
  po.initial.guess = guess;
  po.initial.opticalDepth = opticalDepth;
  po.initial.rayMarchStep = marchStep;
  po.initial.nearLightCells = nearLight;
  if (slabs < 1 || haloPeriod < 1)
  {
    std::fprintf(stderr, "--slabs %d and --halo-period %d must both be >= 1\n", slabs, haloPeriod);
    return 2;
  }
  // one rank's pipeline; with slabs, the slabs' media fluence replaces its (the direct term and
  // its bookkeeping do not depend on the slabs, so one rank's are reported)
  rte::PipelineOptions once = po;
  if (slabs > 1)
    once.iteration.maxIterations = 0;
  rte::PipelineResult r;
  auto t0 = std::chrono::steady_clock::now();
  rte::Status st = rte::RunPipeline(*backend, scene, once, r);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!st)
  {
    std::fprintf(stderr, "%s\n", st.message.c_str());
    return 1;
  }
  std::vector<float> media =
    rte::OutputMediaFluence(r.problem, r.radiance, r.report.iterations, &r.initial.diffusionFluence,
                            &r.initial.nearLightFluence, quadrature);
  const double scale = r.problem.FluenceScale();
  std::string description = backend->Description();
  rte::IterationReport report = r.report;
  if (slabs > 1)
  {
    rte::SlabRunOptions so;
    so.slabs = slabs;
    so.backend = backend->Kind();
    so.pipeline = po;
    so.pipeline.iteration.haloExchangePeriod = haloPeriod;
    rte::SlabRunResult sr;
    t0 = std::chrono::steady_clock::now();
    st = rte::RunSlabs(scene, so, sr);
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!st)
    {
      std::fprintf(stderr, "%s\n", st.message.c_str());
      return 1;
    }
    for (std::size_t p = 0; p < points; ++p)
      media[p] = static_cast<float>(sr.mediaFluence[p] / scale);
    report = sr.report;
    description += " x " + std::to_string(slabs) + " slabs, K = " + std::to_string(haloPeriod);
  }
  std::vector<float> fluence(2 * points);
  for (std::size_t p = 0; p < points; ++p)
  {
    fluence[p] = static_cast<float>((static_cast<double>(media[p]) + r.initial.directFluence[p]) * scale);
    fluence[points + p] = static_cast<float>(r.initial.directFluence[p] * scale);
  }
  if (!out.empty())
  {
    std::ofstream o(out, std::ios::binary);
    o.write(reinterpret_cast<const char*>(fluence.data()),
            static_cast<std::streamsize>(fluence.size() * 4));
  }
  rte::EnergyBalance b =
    rte::ComputeEnergyBalance(r.problem, r.initial.opticalDepth, r.initial.source, r.radiance, quadrature);
  b.mediaAbsorbedFromFluence = rte::MediaAbsorbedPower(r.problem, media);
  if (r.initial.guessUsed == rte::MediaGuess::Diffusion)
    std::printf("media guess: diffusion solve, %d CG iterations, %.3f s%s\n",
                r.initial.diffusionIterations, r.initial.diffusionSeconds,
                r.initial.bootstrapped ? ", bootstrapped" : "");
  else if (!r.initial.guessNote.empty())
    std::printf("media guess: %s\n", r.initial.guessNote.c_str());
  if (r.initial.nearLightVirtualLights > 0 || !r.initial.nearLightNote.empty())
    std::printf("near-light scattering: %d virtual lights, %.1f %% of the scattered power%s%s\n",
                r.initial.nearLightVirtualLights, 100.0 * r.initial.nearLightScatteredFraction,
                r.initial.nearLightNote.empty() ? "" : "; ", r.initial.nearLightNote.c_str());
  std::printf("%s: %d iterations (%s, residual %.2e), initial %.3f s, total %.3f s\n",
              description.c_str(), report.iterations, rte::StopReasonName(report.reason),
              report.residual, r.initialSeconds, seconds);
  std::printf("acceleration: %s (%s), %d corrections, %d CG iterations, %.3f s\n",
              rte::IterationAccelerationName(report.acceleration), report.accelerationNote.c_str(),
              report.accelerationSolves, report.accelerationCgIterations, report.accelerationSeconds);
  if (!json.empty())
  {
    // with slabs, media_absorbed (the discrete bookkeeping) and media_escaped are one rank's guess's
    std::ofstream j(json);
    j << "{\"backend\": \"" << description << "\", \"iterations\": " << report.iterations
      << ", \"transport_correction\": " << (corrected ? "true" : "false")
      << ", \"stop\": \"" << rte::StopReasonName(report.reason) << "\", \"stopping_test\": \""
      << rte::StoppingTestName(report.stoppingTest) << "\", \"decade_residual\": " << report.decadeResidual
      << ", \"residual\": "
      << report.residual << ", \"initial_seconds\": " << r.initialSeconds
      << ", \"iteration_seconds\": " << report.seconds << ", \"seconds\": " << seconds
      << ", \"acceleration\": \"" << rte::IterationAccelerationName(report.acceleration)
      << "\", \"acceleration_note\": \"" << JsonText(report.accelerationNote)
      << "\", \"acceleration_solves\": " << report.accelerationSolves
      << ", \"acceleration_cg_iterations\": " << report.accelerationCgIterations
      << ", \"acceleration_seconds\": " << report.accelerationSeconds
      << ", \"emitted\": " << b.emitted << ", \"direct_absorbed\": " << b.directAbsorbed
      << ", \"direct_scattered\": " << b.directScattered << ", \"direct_collided\": "
      << b.directCollided << ", \"media_absorbed\": " << b.mediaAbsorbed
      << ", \"media_absorbed_from_fluence\": " << b.mediaAbsorbedFromFluence
      << ", \"media_escaped\": " << b.mediaEscaped << ", \"optical_depth\": \""
      << rte::OpticalDepthMethodName(r.initial.opticalDepthUsed) << "\", \"guess\": \""
      << rte::MediaGuessName(r.initial.guessUsed) << "\", \"bootstrapped\": "
      << (r.initial.bootstrapped ? "true" : "false") << ", \"diffusion_iterations\": "
      << r.initial.diffusionIterations << ", \"diffusion_seconds\": " << r.initial.diffusionSeconds
      << ", \"near_light_cells\": " << nearLight << ", \"near_light_virtual_lights\": "
      << r.initial.nearLightVirtualLights << ", \"near_light_scattered_fraction\": "
      << r.initial.nearLightScatteredFraction << "}\n";
  }
  return 0;
}
