// rte_accel_bench -- plain against accelerated FCC iteration (issue 14): iterations, seconds and
// the distance from the converged solution at a ladder of tolerances, per scene, in one run.
//
//   rte_accel_bench --backend CPU --json out.json [--scenes a050,a090,a099,a100,cloud,cloud256,cloud512,tissue,smoke,cube128,cube256]
//
// For every scene: InitialApproximation once; a reference iteration (plain, tolerance 1e-10);
// then plain at 1e-4 ... 1e-8 and accelerated (Acceleration = Diffusion synthetic) at
// 1e-4 ... 1e-7, each from the same initial approximation. The error is the relative L2 distance
// of the media radiance from the reference. "Time to the same error": the least plain time whose
// error is at most the accelerated run's (at tolerance 1e-5), over the accelerated run's time.
// --quick: the reference to 1e-8 and each method at 1e-5 only (large grids in a short lease);
// --trace: the accelerated runs' residual and change every 10 iterations. Each accelerated run
// prints its corrections, CG iterations and the acceleration's note (the safeguard's too).
// --setup: only the host-side correction's own costs, per scene: building the operator and its
// multigrid (SyntheticAcceleration::Create) and one correction (Correct, from a smooth change),
// each the median of 5 runs; no iteration.
#include "BenchCommon.h"

#include "rte/Acceleration.h"
#include "rte/Compare.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace
{
struct Entry
{
  std::string method;
  double tolerance = 0.0;
  int iterations = 0;
  double seconds = 0.0;
  double accelerationSeconds = 0.0;
  double error = 0.0;
  std::string stop;
};

rte::Scene SceneByName(const std::string& name, std::string& label)
{
  rte::SceneOptions o;
  if (name == "cloud")
  {
    label = "Cloud 128x128x64 (demo scene)";
    return rte::MakeScene(rte::SceneKind::Cloud, o);
  }
  if (name == "mixed")
  {
    // 64^3, albedo 0.99: sigma_t 1 with a void ball, a ball of sigma_t 20 and thin (0.1) layers,
    // so that the correction covers part of the grid (its operator's rows meet inactive points)
    const int n = 64;
    o.dims = { { n, n, n } };
    o.extinction = 1.0;
    o.albedo = 0.99;
    rte::Scene scene = rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
    scene.medium.extinction.assign(static_cast<std::size_t>(n) * n * n, 1.0f);
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
        {
          float& st = scene.medium.extinction[(static_cast<std::size_t>(k) * n + j) * n + i];
          const double v = (i - 20.0) * (i - 20.0) + (j - 40.0) * (j - 40.0) + (k - 30.0) * (k - 30.0);
          const double w = (i - 44.0) * (i - 44.0) + (j - 20.0) * (j - 20.0) + (k - 36.0) * (k - 36.0);
          if (v < 100.0)
            st = 0.0f;
          else if (w < 64.0)
            st = 20.0f;
          else if (k % 16 == 5 || k % 16 == 6)
            st = 0.1f;
        }
    label = "mixed 64^3: void ball, dense ball, thin layers, albedo 0.99";
    return scene;
  }
  if (name == "tissue" || name == "smoke")
  {
    // 128x128x64 like the cloud: three tissue layers with an absorbing inclusion, or a plume
    label = name == "tissue" ? "Tissue phantom 128x128x64" : "Smoke plume 128x128x64";
    return rte::MakeScene(name == "tissue" ? rte::SceneKind::TissuePhantom : rte::SceneKind::SmokePlume, o);
  }
  if (name == "cloud256" || name == "cloud512")
  {
    const int n = name == "cloud256" ? 256 : 512;
    o.dims = { { n, n, n } };
    label = "Cloud " + std::to_string(n) + "^3";
    return rte::MakeScene(rte::SceneKind::Cloud, o);
  }
  o.extinction = 1.0;
  o.dims = { { 64, 64, 64 } };
  if (name.size() > 4 && name.compare(0, 4, "cube") == 0 &&
      name.find_first_not_of("0123456789", 4) == std::string::npos)
  {
    const int n = std::atoi(name.c_str() + 4); // cube128, cube256, any cubeN
    if (n < 8 || n > 2048)
    {
      std::fprintf(stderr, "rte_accel_bench: scene '%s': N must be 8 to 2048\n", name.c_str());
      std::exit(2);
    }
    o.dims = { { n, n, n } };
    o.albedo = 0.99;
    label = "cube " + std::to_string(n) + "^3, sigma_t h = 1, albedo 0.99";
    return rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
  }
  if (name != "a050" && name != "a090" && name != "a099" && name != "a100")
  {
    std::fprintf(stderr, "rte_accel_bench: unknown scene '%s' (a050, a090, a099, a100, cloud, cloud256, "
                 "cloud512, tissue, smoke, mixed, cubeN for N = 8 ... 2048, e.g. cube128)\n", name.c_str());
    std::exit(2);
  }
  const double a = name == "a050" ? 0.5 : name == "a090" ? 0.9 : name == "a099" ? 0.99 : 1.0;
  o.albedo = a;
  std::ostringstream s;
  s << "cube 64^3, sigma_t h = 1, albedo " << a;
  label = s.str();
  return rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
}
} // namespace

int main(int argc, char** argv)
{
  std::string backendName = "CPU", json, scenes = "a050,a090,a099,a100,cloud";
  bool quick = false; // reference to 1e-8, each method at 1e-5 only (a large grid in a short lease)
  bool trace = false; // the accelerated runs' residual every 10 iterations
  bool setupOnly = false; // the correction's set-up and one correction, timed
  double referenceTol = 0.0; // 0: 1e-10 (1e-8 with --quick)
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    if (a == "--backend" && i + 1 < argc)
      backendName = argv[++i];
    else if (a == "--json" && i + 1 < argc)
      json = argv[++i];
    else if (a == "--scenes" && i + 1 < argc)
      scenes = argv[++i];
    else if (a == "--quick")
      quick = true;
    else if (a == "--trace")
      trace = true;
    else if (a == "--setup")
      setupOnly = true;
    else if (a == "--reference-tolerance" && i + 1 < argc)
      referenceTol = std::atof(argv[++i]);
    else
    {
      std::fprintf(stderr, "usage: rte_accel_bench [--backend CPU|OpenCL|CUDA] [--json FILE] [--scenes LIST] "
                           "[--quick] [--trace] [--setup] [--reference-tolerance T]\n");
      return 2;
    }
  }
  int exitCode = 0;
  std::unique_ptr<rte::Backend> backend = rtebench::RequireBackend(backendName, &exitCode);
  if (!backend)
    return exitCode;
  std::ostringstream out;
  out << "{\"backend\": \"" << backend->Description() << "\", \"scenes\": [";
  std::stringstream list(scenes);
  std::string name;
  bool firstScene = true;
  while (std::getline(list, name, ','))
  {
    std::string label;
    const rte::Scene scene = SceneByName(name, label);
    rte::Problem problem;
    rte::Status st = rte::MakeProblem(scene, rte::Slab(), problem);
    if (st && setupOnly)
    {
      // the set-up and one correction (a smooth change: one period of a cosine per axis)
      std::vector<double> create, correct;
      std::size_t active = 0;
      rtebench::Fnv1a hash; // of the operator's flat arrays
      int cgSteps = 0;
      for (int run = 0; run < 5 && st; ++run)
      {
        std::unique_ptr<rte::SyntheticAcceleration> accel;
        const auto t0 = std::chrono::steady_clock::now();
        st = rte::SyntheticAcceleration::Create(problem, rte::IterationOptions().quadrature, 0, accel);
        create.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (!st)
          break;
        active = accel->ActivePoints();
        cgSteps = accel->MaxIterations;
        if (run == 0)
        {
          // the operator's bits, to compare two builds (DeviceOperator's copy of every level)
          const rte::SyntheticOperator* op = nullptr;
          if (accel->DeviceOperator(op))
          {
            hash.Mix(op->G);
            hash.Mix(op->diag);
            hash.Mix(op->active);
            for (const auto& c : op->levels)
            {
              hash.Mix(c.rowStart);
              hash.Mix(c.col);
              hash.Mix(c.cond);
              hash.Mix(c.diag);
              hash.Mix(c.members);
            }
            hash.Mix(op->coarsestInverse);
          }
        }
        const int* d = problem.grid.dims.data();
        std::vector<double> change(accel->Points());
        for (std::size_t p = 0; p < change.size(); ++p)
        {
          const double x = static_cast<double>(p % d[0]) / d[0];
          const double y = static_cast<double>((p / d[0]) % d[1]) / d[1];
          const double z = static_cast<double>(p / (static_cast<std::size_t>(d[0]) * d[1])) / d[2];
          change[p] = 1.0 + std::cos(6.2831853 * x) * std::cos(6.2831853 * y) * std::cos(6.2831853 * z);
        }
        std::vector<float> correction;
        const auto t1 = std::chrono::steady_clock::now();
        st = accel->Correct(change, correction, nullptr);
        correct.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count());
      }
      if (!st)
      {
        std::fprintf(stderr, "%s: %s\n", name.c_str(), st.message.c_str());
        return 1;
      }
      std::sort(create.begin(), create.end());
      std::sort(correct.begin(), correct.end());
      std::printf("%s: %zu points (%zu with the correction), set-up %.4f s (%.4f-%.4f), one correction "
                  "(%d CG step%s) %.4f s (%.4f-%.4f), medians of 5; operator hash %016llx\n", label.c_str(),
                  problem.StoredPoints(), active, create[2], create.front(), create.back(), cgSteps,
                  cgSteps == 1 ? "" : "s", correct[2], correct.front(), correct.back(), hash.value);
      out << (firstScene ? "" : ", ") << "{\"scene\": \"" << name << "\", \"label\": \"" << label
          << "\", \"points\": " << problem.StoredPoints() << ", \"setup_seconds_median\": " << create[2]
          << ", \"setup_seconds_min\": " << create.front() << ", \"correct_seconds_median\": " << correct[2]
          << ", \"correct_seconds_min\": " << correct.front() << ", \"cg_steps\": " << cgSteps
          << ", \"operator_hash\": \"" << std::hex << hash.value << std::dec << "\"}";
      firstScene = false;
      continue;
    }
    rte::InitialApproximationResult initial;
    if (st)
      st = rte::RunInitialApproximation(*backend, problem, rte::BuildMarchField(problem),
                                        rte::InitialApproximationOptions(), initial);
    if (!st)
    {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), st.message.c_str());
      return 1;
    }
    auto iterate = [&](rte::IterationAcceleration a, double tol, rte::IterationReport& report,
                       rte::RadianceField& radiance) {
      rte::IterationOptions io;
      io.acceleration = a;
      io.tolerance = tol;
      io.maxIterations = 100000;
      radiance = initial.mediaRadiance;
      const rte::Status s = rte::RunFCCIteration(*backend, problem, initial.source, radiance, io, report);
      if (!s)
      {
        std::fprintf(stderr, "%s: %s\n", name.c_str(), s.message.c_str());
        std::exit(1);
      }
    };
    rte::IterationReport refReport;
    rte::RadianceField reference;
    if (!(referenceTol > 0.0))
      referenceTol = quick ? 1e-8 : 1e-10;
    iterate(rte::IterationAcceleration::Off, referenceTol, refReport, reference);
    std::printf("%s: reference %d plain iterations to %.0e (%.2f s)\n", label.c_str(),
                refReport.iterations, referenceTol, refReport.seconds);
    std::vector<Entry> entries;
    const double plainTols[] = { 1e-4, 1e-5, 1e-6, 1e-7, 1e-8 };
    const double fastTols[] = { 1e-4, 1e-5, 1e-6, 1e-7 };
    const double quickTols[] = { 1e-5 };
    for (int m = 0; m < 2; ++m)
    {
      const bool fast = m == 1;
      const double* tols = quick ? quickTols : fast ? fastTols : plainTols;
      const int count = quick ? 1 : fast ? 4 : 5;
      for (int t = 0; t < count; ++t)
      {
        rte::IterationReport report;
        rte::RadianceField radiance;
        iterate(fast ? rte::IterationAcceleration::Synthetic : rte::IterationAcceleration::Off, tols[t],
                report, radiance);
        Entry e;
        e.method = fast ? "accelerated" : "plain";
        e.tolerance = tols[t];
        e.iterations = report.iterations;
        e.seconds = report.seconds;
        e.accelerationSeconds = report.accelerationSeconds;
        e.error = rte::RelativeL2(radiance.data, reference.data);
        e.stop = rte::StopReasonName(report.reason);
        entries.push_back(e);
        std::printf("  %-11s tol %.0e: %6d iterations, %8.3f s (acceleration %.3f s), error %.2e (%s)\n",
                    e.method.c_str(), e.tolerance, e.iterations, e.seconds, e.accelerationSeconds,
                    e.error, e.stop.c_str());
        if (fast)
          std::printf("    %d corrections, %d CG iterations; %s%s\n", report.accelerationSolves,
                      report.accelerationCgIterations, report.accelerationNote.c_str(),
                      report.accelerationTurnedOffAt ? " (the safeguard intervened)" : "");
        if (fast && trace)
          for (const rte::ConvergenceRecord& r : report.history)
            if (r.iteration % 10 == 0 || r.iteration < 10)
              std::printf("    iteration %5d: residual %.3e, change %.3e%s\n", r.iteration, r.residual,
                          r.change, r.accelerated ? " (corrected)" : "");
      }
    }
    // what Auto (the default) does on this scene at 1e-5
    rte::IterationReport autoReport;
    {
      rte::RadianceField radiance;
      iterate(rte::IterationAcceleration::Auto, 1e-5, autoReport, radiance);
      std::printf("  Auto at 1e-5: %s, %d iterations, %.3f s (%s)\n",
                  rte::IterationAccelerationName(autoReport.acceleration), autoReport.iterations,
                  autoReport.seconds, autoReport.accelerationNote.c_str());
    }
    // time to the same error as the accelerated run at 1e-5
    const Entry* fast5 = nullptr;
    for (const Entry& e : entries)
      if (e.method == "accelerated" && e.tolerance == 1e-5)
        fast5 = &e;
    const Entry* plainMatch = nullptr;
    for (const Entry& e : entries)
      if (e.method == "plain" && e.error <= fast5->error && (!plainMatch || e.seconds < plainMatch->seconds))
        plainMatch = &e;
    const Entry* plain5 = nullptr;
    for (const Entry& e : entries)
      if (e.method == "plain" && e.tolerance == 1e-5)
        plain5 = &e;
    const double iterRatio = static_cast<double>(plain5->iterations) / std::max(1, fast5->iterations);
    double timeRatio = -1.0;
    if (plainMatch)
      timeRatio = plainMatch->seconds / fast5->seconds;
    if (plainMatch)
      std::printf("  iterations at tolerance 1e-5: plain / accelerated = %.1f; time to the accelerated "
                  "error %.2e: plain (tol %.0e) / accelerated = %.1f\n",
                  iterRatio, fast5->error, plainMatch->tolerance, timeRatio);
    else
      std::printf("  iterations at tolerance 1e-5: plain / accelerated = %.1f; no plain run reached the "
                  "accelerated error %.2e (the plain run at 1e-5: %.1fx the time)\n",
                  iterRatio, fast5->error, plain5->seconds / fast5->seconds);
    out << (firstScene ? "" : ", ") << "{\"scene\": \"" << name << "\", \"label\": \"" << label
        << "\", \"reference_iterations\": " << refReport.iterations
        << ", \"reference_seconds\": " << refReport.seconds
        << ", \"iteration_ratio_at_1e-5\": " << iterRatio
        << ", \"time_ratio_to_same_error\": " << timeRatio << ", \"auto\": \""
        << rte::IterationAccelerationName(autoReport.acceleration) << "\", \"auto_iterations\": "
        << autoReport.iterations << ", \"auto_seconds\": " << autoReport.seconds
        << ", \"accelerated_fraction\": " << autoReport.acceleratedFraction << ", \"runs\": [";
    for (std::size_t i = 0; i < entries.size(); ++i)
    {
      const Entry& e = entries[i];
      out << (i ? ", " : "") << "{\"method\": \"" << e.method << "\", \"tolerance\": " << e.tolerance
          << ", \"iterations\": " << e.iterations << ", \"seconds\": " << e.seconds
          << ", \"acceleration_seconds\": " << e.accelerationSeconds << ", \"error\": " << e.error
          << ", \"stop\": \"" << e.stop << "\"}";
    }
    out << "]}";
    firstScene = false;
  }
  out << "]}\n";
  if (!json.empty())
  {
    std::ofstream f(json);
    f << out.str();
  }
  return 0;
}
