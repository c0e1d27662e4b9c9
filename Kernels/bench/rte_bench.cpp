// rte_bench -- benchmark harness of the solver core (no VTK).
//
// Times InitialApproximation, one FCC iteration and a render on the built-in cloud scene for
// the requested grid sizes and backends, measures the practical memory bandwidth of the same
// device (a large copy) in the same run, and writes JSON.
//
//   rte_bench [--backend CPU|OpenCL|CUDA|all] [--sizes 128x128x64,256x256x256,...]
//             [--iterations N] [--render WxH] [--json out.json] [--threads N]
//             [--quadrature thick|midpoint|upstream]  (the in-scatter rule; default thick, the
//             solver's default: the bare sweep and RunFCCIteration both run it)
//             [--near-light-cells N]  (InitialApproximation's near-light scattering: default -1,
//             off, the core's default; the filters and rte_solve default to 0)
//
// Bytes moved per iteration are counted as the minimum traffic of one Jacobi sweep: every
// radiance value read once and written once, the source read once and the medium read once
// (see docs/Memory.md); effective bandwidth = bytes / time.
#include "BenchCommon.h"
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <algorithm>
#include <fstream>
#include <unistd.h>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace
{
using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b)
{
  return std::chrono::duration<double>(b - a).count();
}

struct Size
{
  int nx, ny, nz;
};

std::vector<Size> ParseSizes(const std::string& s)
{
  std::vector<Size> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
  {
    Size z{};
    if (std::sscanf(item.c_str(), "%dx%dx%d", &z.nx, &z.ny, &z.nz) == 3)
    {
      out.push_back(z);
    }
  }
  return out;
}

double BytesPerIteration(const rte::Problem& p)
{
  const double n = static_cast<double>(p.StoredPoints());
  const double medium = p.uniformAnisotropy ? 2.0 : 3.0; // sigma_t, albedo (, g)
  return n * 4.0 * (12.0 /*read L*/ + 12.0 /*write L*/ + 12.0 /*read Q*/ + medium);
}
} // namespace

int main(int argc, char** argv)
{
  std::string backendArg = "CPU", sizesArg = "128x128x64", jsonPath = "bench.json";
  int iterations = 20, renderW = 512, renderH = 512, threads = 0;
  double maxCpuPoints = 2.0e7; // the CPU backends skip larger grids (minutes of ray marching)
  rte::InScatterQuadrature quadrature = rte::IterationOptions().quadrature;
  std::string quadratureName = "thick";
  rte::InitialApproximationOptions initOptions; // the core's defaults (near-light scattering off)
  for (int i = 1; i < argc; ++i)
  {
    std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--backend")
      backendArg = next();
    else if (a == "--sizes")
      sizesArg = next();
    else if (a == "--iterations")
      iterations = std::atoi(next().c_str());
    else if (a == "--render")
      std::sscanf(next().c_str(), "%dx%d", &renderW, &renderH);
    else if (a == "--json")
      jsonPath = next();
    else if (a == "--threads")
      threads = std::atoi(next().c_str());
    else if (a == "--near-light-cells")
      initOptions.nearLightCells = std::atoi(next().c_str());
    else if (a == "--max-cpu-points")
      maxCpuPoints = std::atof(next().c_str());
    else if (a == "--quadrature")
    {
      quadratureName = next();
      if (!rtebench::ParseQuadrature(quadratureName, quadrature))
        return 2;
    }
    else
    {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  std::vector<rte::BackendKind> kinds;
  if (backendArg == "all")
  {
    kinds = rte::CompiledBackends();
  }
  else if (backendArg == "CPU")
    kinds = { rte::BackendKind::CPU };
  else if (backendArg == "OpenCL")
    kinds = { rte::BackendKind::OpenCL };
  else if (backendArg == "CUDA")
    kinds = { rte::BackendKind::CUDA };

  std::ostringstream json;
  std::string cpuModel = "unknown";
  {
    std::ifstream info("/proc/cpuinfo");
    std::string line;
    while (std::getline(info, line))
    {
      if (line.rfind("model name", 0) == 0)
      {
        cpuModel = line.substr(line.find(':') + 2);
        break;
      }
    }
  }
  char host[256] = "unknown";
  gethostname(host, sizeof(host) - 1);
  json << "{\n  \"host\": \"" << host << "\", \"cpu\": \"" << cpuModel << "\", \"cpu_threads\": "
       << std::thread::hardware_concurrency() << ", \"iterations_timed\": " << iterations
       << ", \"quadrature\": \"" << quadratureName << "\",\n  \"runs\": [\n";
  std::printf("in-scatter rule: %s\n", quadratureName.c_str());
  bool first = true;
  std::printf("%-8s %-14s %10s %10s %10s %10s %10s %10s %12s %10s %8s\n", "backend", "grid", "init ms",
              "iter ms", "+resid ms", "fcc ms", "fcc/10 ms", "render ms", "Gupd/s", "GB/s", "of peak");
  for (rte::BackendKind kind : kinds)
  {
    std::string note;
    std::unique_ptr<rte::Backend> backend = rte::CreateBackend(kind, &note, threads);
    if (!backend || backend->Kind() != kind)
    {
      std::printf("%s: not available (%s)\n", rte::BackendKindName(kind), note.c_str());
      continue;
    }
    const double peak = backend->MeasureCopyBandwidth();
    std::printf("%s: %s, measured copy bandwidth %.1f GB/s (read + write)\n",
                rte::BackendKindName(kind), backend->Description().c_str(), peak / 1e9);
    for (const Size& z : ParseSizes(sizesArg))
    {
      const bool cpuLike = kind == rte::BackendKind::CPU ||
        backend->Description().find("pthread") != std::string::npos;
      if (cpuLike && static_cast<double>(z.nx) * z.ny * z.nz > maxCpuPoints)
      {
        std::printf("%-8s %4dx%4dx%4d skipped (more than --max-cpu-points %.0f on a CPU device)\n",
                    rte::BackendKindName(kind), z.nx, z.ny, z.nz, maxCpuPoints);
        continue;
      }
      rte::SceneOptions o;
      o.dims = { { z.nx, z.ny, z.nz } };
      rte::Scene scene = rte::MakeScene(rte::SceneKind::Cloud, o);
      rte::Problem problem;
      rte::Status st = rte::MakeProblem(scene, rte::Slab(), problem);
      if (!st)
      {
        std::printf("%s\n", st.message.c_str());
        return 1;
      }
      const std::vector<float> march = rte::BuildMarchField(problem);
      rte::InitialApproximationResult init;
      auto t0 = Clock::now();
      st = rte::RunInitialApproximation(*backend, problem, march, initOptions, init);
      auto t1 = Clock::now();
      if (!st)
      {
        std::printf("%s\n", st.message.c_str());
        return 1;
      }
      const double initMs = 1000.0 * Seconds(t0, t1);
      // the stage's outputs' bits, to compare two builds
      rtebench::Fnv1a initHash;
      initHash.Mix(init.directFluence);
      initHash.Mix(init.opticalDepth);
      initHash.Mix(init.source.data);
      initHash.Mix(init.mediaRadiance.data);
      initHash.Mix(init.scatteredPower);
      initHash.Mix(init.diffusionFluence);
      std::printf("%-8s %4dx%4dx%4d InitialApproximation: march %.1f ms, collided source %.1f ms, "
                  "media guess %.1f ms (diffusion solve %.1f ms, %d CG iterations), other %.1f ms; "
                  "outputs' hash %016llx\n",
                  rte::BackendKindName(kind), z.nx, z.ny, z.nz, 1000.0 * init.marchSeconds,
                  1000.0 * init.collidedSeconds, 1000.0 * init.guessSeconds,
                  1000.0 * init.diffusionSeconds, init.diffusionIterations,
                  initMs - 1000.0 * (init.marchSeconds + init.collidedSeconds + init.guessSeconds),
                  initHash.value);

      std::unique_ptr<rte::IterationSession> session;
      st = backend->CreateIteration(problem, init.source, init.mediaRadiance,
                                    quadrature, session);
      if (!st)
      {
        std::printf("%s\n", st.message.c_str());
        return 1;
      }
      session->Iterate(2, nullptr); // warm-up
      rte::ResidualNorms norms;
      // the sweep alone: `iterations` sweeps, the residual of the last one
      t0 = Clock::now();
      session->Iterate(iterations, &norms);
      t1 = Clock::now();
      const double iterMs = 1000.0 * Seconds(t0, t1) / iterations;
      // as FCCIteration runs by default: the residual every iteration (a reduction and a sync)
      const int withResidual = std::max(1, iterations / 2);
      t0 = Clock::now();
      for (int it = 0; it < withResidual; ++it)
      {
        session->Iterate(1, &norms);
      }
      t1 = Clock::now();
      const double iterResidualMs = 1000.0 * Seconds(t0, t1) / withResidual;

      // inside rte::RunFCCIteration (what the filter runs): the same sweeps with the loop's
      // bookkeeping, the residual every iteration (the default) and every 10th; plain sweeps
      auto fccMs = [&](int interval) {
        rte::IterationOptions io;
        io.maxIterations = iterations;
        io.tolerance = 0.0;
        io.residualInterval = interval;
        io.acceleration = rte::IterationAcceleration::Off;
        io.quadrature = quadrature;
        rte::RadianceField field = init.mediaRadiance;
        rte::IterationReport report;
        const rte::Status s = rte::RunFCCIteration(*backend, problem, init.source, field, io, report);
        // between the first and the last residual of the convergence table: without the
        // session's set-up (uploads) and the final download
        if (!s || report.history.size() < 2)
          return -1.0;
        const rte::ConvergenceRecord& a = report.history.front();
        const rte::ConvergenceRecord& b = report.history.back();
        return 1000.0 * (b.seconds - a.seconds) / (b.iteration - a.iteration);
      };
      const double fccResidualEach = fccMs(1);
      const double fccResidual10 = fccMs(10);

      rte::RadianceField radiance;
      session->Download(radiance);
      rte::RenderInputs inputs;
      inputs.opticalDepth = &init.opticalDepth;
      inputs.mediaRadiance = &radiance;
      const double dir[3] = { 1.0, -1.4, 0.9 }, up[3] = { 0.0, 0.0, 1.0 };
      rte::CameraSpec cam = rte::AutoCamera(problem.grid, dir, up, 30.0, renderW, renderH);
      rte::RenderImage image;
      t0 = Clock::now();
      st = rte::RunVolumeRender(*backend, problem, inputs, cam, image);
      t1 = Clock::now();
      const double renderMs = 1000.0 * Seconds(t0, t1);

      const double points = static_cast<double>(problem.StoredPoints());
      const double bytes = BytesPerIteration(problem);
      const double bw = bytes / (iterMs * 1e-3);
      std::printf("%-8s %4dx%4dx%4d %10.1f %10.3f %10.3f %10.3f %10.3f %10.1f %12.3f %10.2f %7.1f%%\n",
                  rte::BackendKindName(kind), z.nx, z.ny, z.nz, initMs, iterMs, iterResidualMs,
                  fccResidualEach, fccResidual10, renderMs,
                  points / (iterMs * 1e-3) / 1e9, bw / 1e9, peak > 0 ? 100.0 * bw / peak : 0.0);
      if (!first)
        json << ",\n";
      first = false;
      json << "    {\"backend\": \"" << rte::BackendKindName(kind) << "\", \"device\": \""
           << backend->Description() << "\", \"grid\": [" << z.nx << ", " << z.ny << ", " << z.nz
           << "], \"initial_approximation_ms\": " << initMs
           << ", \"initial_approximation_parts_ms\": {\"march\": " << 1000.0 * init.marchSeconds
           << ", \"collided_source\": " << 1000.0 * init.collidedSeconds
           << ", \"media_guess\": " << 1000.0 * init.guessSeconds
           << ", \"diffusion_solve\": " << 1000.0 * init.diffusionSeconds
           << ", \"diffusion_iterations\": " << init.diffusionIterations << "}"
           << ", \"initial_approximation_hash\": \"" << std::hex << initHash.value << std::dec << "\""
           << ", \"iteration_ms\": " << iterMs
           << ", \"iteration_with_residual_ms\": " << iterResidualMs
           << ", \"fcc_iteration_ms\": " << fccResidualEach
           << ", \"fcc_iteration_residual10_ms\": " << fccResidual10
           << ", \"render_ms\": " << renderMs << ", \"render_size\": [" << renderW << ", "
           << renderH << "], \"point_updates_per_second\": " << points / (iterMs * 1e-3)
           << ", \"bytes_per_iteration\": " << bytes << ", \"effective_bandwidth_GBps\": "
           << bw / 1e9 << ", \"copy_bandwidth_GBps\": " << peak / 1e9
           << ", \"fraction_of_copy_bandwidth\": " << (peak > 0 ? bw / peak : 0.0) << "}";
    }
  }
  json << "\n  ]\n}\n";
  if (FILE* f = std::fopen(jsonPath.c_str(), "w"))
  {
    std::fputs(json.str().c_str(), f);
    std::fclose(f);
    std::printf("wrote %s\n", jsonPath.c_str());
  }
  return 0;
}
