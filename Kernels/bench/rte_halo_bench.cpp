// rte_halo_bench -- the halo-exchange trade-off of the slab decomposition, without ParaView.
//
// For each grid size, slab count S and halo-exchange period K, the built-in cloud is split into
// S z slabs, one thread (and one backend instance) per slab, and the FCC iteration runs to a
// fixed relative residual, exchanging the boundary layers every K iterations (rte/Slabs.h: the
// same RunFCCIteration and Communicator protocol the distributed filters run over MPI). On one
// device the slabs share it: the figures measure the cost of the exchange logic itself
// (device-host copies of the boundary layers, synchronisation, reductions), not an interconnect.
// The initial approximation is computed once per slab count and reused for every K.
//
//   rte_halo_bench [--backend CPU|OpenCL|CUDA] [--sizes 128x128x64,...] [--slabs 1,2,4]
//                  [--periods 1,2,4,8,16] [--tolerance 1e-5] [--max-iterations 5000]
//                  [--threads N] [--spread-gpus] [--json out.json]
// --spread-gpus (CUDA): slab s on GPU s % (number of GPUs), one slab per GPU when there are
// as many; without it every slab shares RTE_CUDA_DEVICE (default 0).
//
// Per run: iterations and wall time to the tolerance, ms per iteration, communication time
// (the least any slab spent exchanging: the slowest slab hardly waits; the most, waits for
// slower slabs included, is in the JSON) and its share, and the relative L2 error of the media
// fluence against the one-slab solution at the same tolerance.
#include "rte/Compare.h"
#include "rte/Scenes.h"
#include "rte/Slabs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace
{
std::vector<std::string> Split(const std::string& s)
{
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty())
      out.push_back(item);
  return out;
}

using rte::RelativeL2;

} // namespace

int main(int argc, char** argv)
{
  bool spreadGpus = false;
  std::string backendName = "CPU", sizes = "128x128x64", slabList = "1,2,4",
              periodList = "1,2,4,8,16", json = "halo_bench.json";
  double tolerance = 1e-5;
  int maxIterations = 5000, threads = 0;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc)
      {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--spread-gpus")
      spreadGpus = true;
    else if (a == "--backend")
      backendName = next();
    else if (a == "--sizes")
      sizes = next();
    else if (a == "--slabs")
      slabList = next();
    else if (a == "--periods")
      periodList = next();
    else if (a == "--tolerance")
      tolerance = std::atof(next().c_str());
    else if (a == "--max-iterations")
      maxIterations = std::atoi(next().c_str());
    else if (a == "--threads")
      threads = std::atoi(next().c_str());
    else if (a == "--json")
      json = next();
    else
    {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  rte::BackendKind kind = rte::BackendKind::CPU;
  if (backendName == "OpenCL")
    kind = rte::BackendKind::OpenCL;
  else if (backendName == "CUDA")
    kind = rte::BackendKind::CUDA;
  else if (backendName != "CPU")
  {
    std::fprintf(stderr, "unknown backend %s\n", backendName.c_str());
    return 2;
  }

  std::ofstream out(json);
  const int gpus = kind == rte::BackendKind::CUDA ? rte::CudaDeviceCount() : 0;
  if (spreadGpus && kind != rte::BackendKind::CUDA)
  {
    std::fprintf(stderr, "--spread-gpus needs --backend CUDA\n");
    return 2;
  }
  out << "{\n  \"backend\": \"" << backendName << "\", \"spread_over_gpus\": "
      << (spreadGpus ? "true" : "false") << ", \"cuda_devices\": " << gpus
      << ", \"tolerance\": " << tolerance
      << ", \"scene\": \"Cloud\",\n  \"runs\": [\n";
  bool first = true;
  std::printf("%-14s %5s %3s %6s %10s %9s %9s %7s %10s %s\n", "grid", "slabs", "K", "iters",
    "total s", "ms/iter", "comm s", "comm %", "error", "device");
  for (const std::string& sz : Split(sizes))
  {
    int nx = 0, ny = 0, nz = 0;
    if (std::sscanf(sz.c_str(), "%dx%dx%d", &nx, &ny, &nz) != 3)
    {
      std::fprintf(stderr, "bad size %s\n", sz.c_str());
      return 2;
    }
    rte::SceneOptions so;
    so.dims = { { nx, ny, nz } };
    const rte::Scene scene = rte::MakeScene(rte::SceneKind::Cloud, so);
    std::vector<float> reference; // one slab, the same tolerance
    for (const std::string& sl : Split(slabList))
    {
      const int slabs = std::atoi(sl.c_str());
      rte::SlabRunOptions opt;
      opt.slabs = slabs;
      opt.backend = kind;
      opt.cpuThreadsPerSlab = threads > 0 ? std::max(1, threads / slabs) : 0;
      opt.spreadOverGpus = spreadGpus;
      std::vector<rte::SlabState> states;
      rte::SlabRunResult prepared;
      rte::Status st = rte::PrepareSlabs(scene, opt, states, prepared);
      if (!st)
      {
        std::fprintf(stderr, "%s, %d slabs: %s\n", sz.c_str(), slabs, st.message.c_str());
        return 1;
      }
      double initSeconds = 0.0;
      for (const rte::SlabTimes& t : prepared.slabs)
        initSeconds = std::max(initSeconds, t.initialSeconds);
      const std::vector<std::string> periods =
        slabs == 1 ? std::vector<std::string>{ "1" } : Split(periodList);
      for (const std::string& pk : periods)
      {
        rte::IterationOptions io;
        io.maxIterations = maxIterations;
        io.tolerance = tolerance;
        io.haloExchangePeriod = std::atoi(pk.c_str());
        rte::SlabRunResult r;
        st = rte::IterateSlabs(states, io, r);
        if (!st)
        {
          std::fprintf(stderr, "%s, %d slabs, K %s: %s\n", sz.c_str(), slabs, pk.c_str(),
            st.message.c_str());
          return 1;
        }
        // comm: the least any slab spent in exchanges and reductions (the slowest slab waits
        // least, so this is closest to the cost of the exchange itself); commMax includes the
        // waits of the faster slabs for the slower ones (load imbalance)
        double total = 0.0, comm = 1e300, commMax = 0.0;
        for (const rte::SlabTimes& t : r.slabs)
        {
          total = std::max(total, t.iterationSeconds);
          comm = std::min(comm, t.communicationSeconds);
          commMax = std::max(commMax, t.communicationSeconds);
        }
        if (slabs == 1)
          reference = r.mediaFluence;
        const double error = reference.empty() ? -1.0 : RelativeL2(r.mediaFluence, reference);
        const int its = r.report.iterations;
        std::printf("%-14s %5d %3d %6d %10.3f %9.4f %9.3f %6.1f%% %10.2e %s\n", sz.c_str(), slabs,
          io.haloExchangePeriod, its, total, 1000.0 * total / std::max(its, 1), comm,
          100.0 * comm / std::max(total, 1e-12), error, prepared.backendDescriptions[0].c_str());
        std::fflush(stdout);
        out << (first ? "" : ",\n") << "    {\"grid\": [" << nx << ", " << ny << ", " << nz
            << "], \"slabs\": " << slabs << ", \"K\": " << io.haloExchangePeriod
            << ", \"iterations\": " << its << ", \"stop\": \""
            << rte::StopReasonName(r.report.reason) << "\", \"residual\": " << r.report.residual
            << ", \"seconds\": " << total << ", \"ms_per_iteration\": "
            << 1000.0 * total / std::max(its, 1) << ", \"communication_seconds\": " << comm
            << ", \"communication_seconds_max\": " << commMax
            << ", \"initial_approximation_seconds\": " << initSeconds
            << ", \"gpus_used\": " << (spreadGpus ? std::min(slabs, gpus) : (gpus > 0 ? 1 : 0))
            << ", \"error_vs_one_slab\": " << error << ", \"device\": \""
            << prepared.backendDescriptions[0] << "\"}";
        first = false;
      }
    }
  }
  out << "\n  ]\n}\n";
  std::printf("wrote %s\n", json.c_str());
  return 0;
}
