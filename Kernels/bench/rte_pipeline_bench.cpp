// rte_pipeline_bench -- scene to converged image, and a light move to the updated image, end to
// end through the solver core (no VTK), per stage, on one backend (issue 15's benchmark).
//
//   rte_pipeline_bench [--backend CPU|OpenCL|CUDA] [--size NXxNYxNZ] [--moves M] [--repeat R]
//                      [--render WxH] [--json out.json]
//
// The demo's cloud (default 128x128x64), with the filters' defaults where they differ from the
// core's: near-light scattering on (NearLightCells 0), the per-decade stopping test, tolerance
// 1e-5 (the demo's preset), at most 2000 iterations, Acceleration Auto. "Scene to image" (run R
// times, default 3): the problem from the scene, InitialApproximation, FCCIteration from its guess,
// VolumeRender. "Light move" (M moves, default 3, after the first solve): the light 3 grid
// spacings along +x, the problem rebuilt, InitialApproximation, FCCIteration from the previous
// solution (the filter's StartFrom Auto), VolumeRender. Each stage's wall time in milliseconds
// (InitialApproximation also by part), the iterations, printed and written to JSON.
#include "BenchCommon.h"
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace
{
using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b)
{
  return 1000.0 * std::chrono::duration<double>(b - a).count();
}

struct StageTimes
{
  double problem = 0, init = 0, march = 0, collided = 0, guess = 0, iterate = 0, render = 0;
  double session = 0, decades = 0, download = 0; // inside iterate
  double faces = 0, virtualMarch = 0, shares = 0; // inside collided
  int iterations = 0, decadeChecks = 0;
  std::string stop;
  double Total() const { return problem + init + iterate + render; }
};

// One pass: problem -> InitialApproximation -> FCCIteration (from `radiance` when warm, else
// from the guess; the result left in `radiance`) -> VolumeRender.
rte::Status RunOnce(rte::Backend& backend, const rte::Scene& scene, bool warm,
                    rte::RadianceField& radiance, int width, int height, StageTimes& t)
{
  auto t0 = Clock::now();
  rte::Problem problem;
  rte::Status st = rte::MakeProblem(scene, rte::Slab(), problem);
  if (!st)
    return st;
  const std::vector<float> march = rte::BuildMarchField(problem);
  auto t1 = Clock::now();
  t.problem = Ms(t0, t1);
  rte::InitialApproximationOptions io;
  io.nearLightCells = 0; // RTEInitialApproximation's NearLightCells default
  rte::InitialApproximationResult init;
  st = rte::RunInitialApproximation(backend, problem, march, io, init);
  auto t2 = Clock::now();
  if (!st)
    return st;
  t.init = Ms(t1, t2);
  t.march = 1000.0 * init.marchSeconds;
  t.collided = 1000.0 * init.collidedSeconds;
  t.guess = 1000.0 * init.guessSeconds;
  t.faces = 1000.0 * init.collidedFacesSeconds;
  t.virtualMarch = 1000.0 * init.collidedVirtualMarchSeconds;
  t.shares = 1000.0 * init.collidedSharesSeconds;
  rte::IterationOptions it;
  it.maxIterations = 2000;
  it.tolerance = 1e-5;
  it.stoppingTest = rte::StoppingTest::Decades; // FCCIteration's StoppingTest default
  if (!warm || radiance.points != problem.StoredPoints())
    radiance = init.mediaRadiance;
  rte::IterationReport report;
  st = rte::RunFCCIteration(backend, problem, init.source, radiance, it, report);
  auto t3 = Clock::now();
  if (!st)
    return st;
  t.iterate = Ms(t2, t3);
  t.decadeChecks = report.decadeChecks;
  t.session = 1000.0 * report.sessionSeconds;
  t.decades = 1000.0 * report.decadeSeconds;
  t.download = 1000.0 * report.downloadSeconds;
  t.iterations = report.iterations;
  t.stop = rte::StopReasonName(report.reason);
  rte::RenderInputs inputs;
  inputs.opticalDepth = &init.opticalDepth;
  inputs.mediaRadiance = &radiance;
  const double dir[3] = { 1.0, -1.4, 0.9 }, up[3] = { 0.0, 0.0, 1.0 };
  const rte::CameraSpec cam = rte::AutoCamera(problem.grid, dir, up, 30.0, width, height);
  rte::RenderImage image;
  st = rte::RunVolumeRender(backend, problem, inputs, cam, image);
  auto t4 = Clock::now();
  t.render = Ms(t3, t4);
  return st;
}

void Print(const char* what, int index, const StageTimes& t)
{
  std::printf("%-13s %2d  problem %7.1f  InitialApproximation %8.1f (march %7.1f, collided %7.1f "
              "[faces %6.1f, virtual march %5.1f, shares %5.1f], guess %7.1f)  FCCIteration %8.1f (%4d its, session %6.1f, %2d decade checks %6.1f, "
              "download %6.1f, %s)  render %7.1f  total %8.1f ms\n", what, index, t.problem, t.init,
              t.march, t.collided, t.faces, t.virtualMarch, t.shares, t.guess, t.iterate, t.iterations, t.session, t.decadeChecks,
              t.decades, t.download, t.stop.c_str(), t.render, t.Total());
}

void Json(std::ostream& o, const StageTimes& t)
{
  o << "{\"problem_ms\": " << t.problem << ", \"initial_approximation_ms\": " << t.init
    << ", \"march_ms\": " << t.march << ", \"collided_source_ms\": " << t.collided
    << ", \"collided_faces_ms\": " << t.faces << ", \"collided_virtual_march_ms\": " << t.virtualMarch
    << ", \"collided_shares_ms\": " << t.shares << ", \"media_guess_ms\": " << t.guess << ", \"fcc_iteration_ms\": " << t.iterate
    << ", \"iterations\": " << t.iterations << ", \"decade_checks\": " << t.decadeChecks
    << ", \"session_ms\": " << t.session << ", \"decade_check_ms\": " << t.decades
    << ", \"download_ms\": " << t.download
    << ", \"stop\": \"" << t.stop
    << "\", \"render_ms\": " << t.render << ", \"total_ms\": " << t.Total() << "}";
}
} // namespace

int main(int argc, char** argv)
{
  std::string backendName = "CPU", json = "pipeline.json";
  int nx = 128, ny = 128, nz = 64, moves = 3, repeat = 3, width = 512, height = 512;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--backend")
      backendName = next();
    else if (a == "--size" && std::sscanf(next().c_str(), "%dx%dx%d", &nx, &ny, &nz) == 3)
      continue;
    else if (a == "--moves")
      moves = std::atoi(next().c_str());
    else if (a == "--repeat")
      repeat = std::atoi(next().c_str());
    else if (a == "--render" && std::sscanf(next().c_str(), "%dx%d", &width, &height) == 2)
      continue;
    else if (a == "--json")
      json = next();
    else
    {
      std::fprintf(stderr, "usage: rte_pipeline_bench [--backend CPU|OpenCL|CUDA] [--size NXxNYxNZ] "
                           "[--moves M] [--repeat R] [--render WxH] [--json FILE]\n");
      return 2;
    }
  }
  if (nx < 2 || ny < 2 || nz < 2 || moves < 0 || repeat < 1 || width < 1 || height < 1)
  {
    std::fprintf(stderr, "--size %dx%dx%d, --moves %d, --repeat %d, --render %dx%d: sizes >= 2, "
                 "moves >= 0, repeat >= 1, image >= 1x1\n", nx, ny, nz, moves, repeat, width, height);
    return 2;
  }
  int exitCode = 0;
  std::unique_ptr<rte::Backend> backend = rtebench::RequireBackend(backendName, &exitCode);
  if (!backend)
    return exitCode;
  std::printf("%s, cloud %dx%dx%d, image %dx%d\n", backend->Description().c_str(), nx, ny, nz,
              width, height);
  rte::SceneOptions so;
  so.dims = { { nx, ny, nz } };
  rte::Scene scene = rte::MakeScene(rte::SceneKind::Cloud, so);
  std::ostringstream out;
  out << "{\"backend\": \"" << backend->Description() << "\", \"grid\": [" << nx << ", " << ny
      << ", " << nz << "], \"image\": [" << width << ", " << height << "], \"scene_to_image\": [";
  rte::RadianceField radiance;
  for (int r = 0; r < repeat; ++r)
  {
    StageTimes t;
    const rte::Status st = RunOnce(*backend, scene, false, radiance, width, height, t);
    if (!st)
    {
      std::fprintf(stderr, "scene to image: %s\n", st.message.c_str());
      return 1;
    }
    Print("scene->image", r + 1, t);
    out << (r ? ", " : "");
    Json(out, t);
  }
  out << "], \"light_moves\": [";
  for (int m = 0; m < moves; ++m)
  {
    scene.lights[0].position[0] += 3.0 * scene.grid.spacing[0];
    StageTimes t;
    const rte::Status st = RunOnce(*backend, scene, true, radiance, width, height, t);
    if (!st)
    {
      std::fprintf(stderr, "light move %d: %s\n", m + 1, st.message.c_str());
      return 1;
    }
    Print("light move", m + 1, t);
    out << (m ? ", " : "");
    Json(out, t);
  }
  out << "]}\n";
  std::ofstream f(json);
  f << out.str();
  std::printf("wrote %s\n", json.c_str());
  return f ? 0 : 1;
}
