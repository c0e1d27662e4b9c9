// rte_optical_depth_bench -- InitialApproximation with the optical depths marched exactly from
// the light to every point (O(N^(4/3))) against propagated outward from the light (O(N),
// OpticalDepthMethod Propagated), on the Cloud at several sizes, in one run: the stage's time
// for each (the two alternated, the best of --repeats), and the propagated result's error
// against the exact one (relative L2 of the direct fluence and of the source). Prints a table
// and writes JSON.
//   rte_optical_depth_bench [--sizes 64x64x32,128x128x64,...] [--repeats 2] [--json out.json]
//                           [--only exact|propagated]   (one method: for profiling; no error)
#include "BenchCommon.h"
#include "rte/Compare.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

int main(int argc, char** argv)
{
  std::string sizes = "64x64x32,128x128x64,256x256x128", jsonPath = "optical_depth_bench.json";
  int repeats = 2;
  std::string only;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    const std::string v = i + 1 < argc ? argv[i + 1] : "";
    if (a == "--sizes")
      sizes = v, ++i;
    else if (a == "--repeats")
      repeats = std::max(1, std::atoi(v.c_str())), ++i;
    else if (a == "--json")
      jsonPath = v, ++i;
    else if (a == "--only" && (v == "exact" || v == "propagated"))
      only = v, ++i;
    else
    {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  int exitCode = 0;
  std::unique_ptr<rte::Backend> cpu = rtebench::RequireBackend("CPU", &exitCode);
  if (!cpu)
    return exitCode;
  std::printf("backend: %s\n", cpu->Description().c_str());
  std::printf("%-14s %12s %14s %9s %12s %12s\n", "grid", "exact s", "propagated s", "speedup",
              "direct L2", "source L2");
  std::ostringstream json;
  json << "{\"backend\": \"" << cpu->Description() << "\", \"scene\": \"Cloud\", \"runs\": [";
  std::stringstream list(sizes);
  std::string item;
  bool first = true;
  while (std::getline(list, item, ','))
  {
    rte::SceneOptions o;
    if (std::sscanf(item.c_str(), "%dx%dx%d", &o.dims[0], &o.dims[1], &o.dims[2]) != 3)
    {
      std::fprintf(stderr, "--sizes: '%s' is not NXxNYxNZ\n", item.c_str());
      return 2;
    }
    rte::Problem problem;
    rte::Status st = rte::MakeProblem(rte::MakeScene(rte::SceneKind::Cloud, o), rte::Slab(), problem);
    if (!st)
    {
      std::fprintf(stderr, "%s\n", st.message.c_str());
      return 1;
    }
    const std::vector<float> march = rte::BuildMarchField(problem);
    double best[2] = { 1e300, 1e300 };
    rte::InitialApproximationResult result[2];
    const rte::OpticalDepthMethod methods[2] = { rte::OpticalDepthMethod::Exact,
                                                 rte::OpticalDepthMethod::Propagated };
    for (int r = 0; r < repeats; ++r)
      for (int m = 0; m < 2; ++m)
      {
        if (!only.empty() && (m == 0) != (only == "exact"))
          continue;
        rte::InitialApproximationOptions options;
        options.opticalDepth = methods[m];
        const auto t0 = std::chrono::steady_clock::now();
        st = rte::RunInitialApproximation(*cpu, problem, march, options, result[m]);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!st || result[m].opticalDepthUsed != methods[m])
        {
          std::fprintf(stderr, "%s: %s\n", item.c_str(), st ? "another method ran" : st.message.c_str());
          return 1;
        }
        best[m] = std::min(best[m], s);
      }
    const double direct = only.empty() ? rte::RelativeL2(result[1].directFluence, result[0].directFluence) : 0.0;
    const double source = only.empty() ? rte::RelativeL2(result[1].source.data, result[0].source.data) : 0.0;
    if (only.empty())
      std::printf("%-14s %12.3f %14.3f %8.1fx %12.2e %12.2e\n", item.c_str(), best[0], best[1],
                  best[0] / best[1], direct, source);
    else
      std::printf("%-14s %12.3f %14.3f\n", item.c_str(), only == "exact" ? best[0] : 0.0,
                  only == "propagated" ? best[1] : 0.0);
    std::fflush(stdout);
    json << (first ? "" : ", ") << "{\"grid\": \"" << item << "\"";
    if (only != "propagated")
      json << ", \"exact_seconds\": " << best[0];
    if (only != "exact")
      json << ", \"propagated_seconds\": " << best[1];
    if (only.empty())
      json << ", \"direct_fluence_l2\": " << direct << ", \"source_l2\": " << source;
    json << "}";
    first = false;
  }
  json << "], \"repeats\": " << repeats << "}\n";
  std::ofstream(jsonPath) << json.str();
  std::printf("wrote %s\n", jsonPath.c_str());
  return 0;
}
