// rte_study_timing -- the resolution study of docs/Accuracy.md without ParaView, for GPU
// machines: the same physical cube (32 unit voxels per side, voxel convention, sigma_t 0.2,
// albedo 0.9, g 0, light near the centre) at n = 16 .. 256 points per side, solved to a
// relative residual of 1e-6, timed per stage, and compared with the Monte Carlo reference of
// the study (its 32^3 voxel file) on 2 x 2 x 2 voxel blocks: the point-wise relative L2 error
// and the radial-profile error, as Examples/accuracy_study.py computes them.
//
//   rte_study_timing --mc mc_32_...bin [--backend CPU|OpenCL|CUDA] [--sizes 16,32,64,128,256]
//                    [--albedo 0.9] [--json out.json]
//   rte_study_timing --mc ... --slabs 1,2,4 [--periods 1,2,4,8,16] [--slab-size 32]
//     the halo-exchange period K on S slabs (threads, rte/Slabs.h) against the same reference
#include "BenchCommon.h"
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Slabs.h"
#include "rte/Stages.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace
{
const double kLight[3] = { 15.73, 15.38, 15.59 }; // = the study's light_r for NR = 32
const int kCells = 32, kBlocks = 16;

std::vector<double> BlockMean(const std::vector<double>& v, int n)
{
  const int per = n / kBlocks;
  std::vector<double> b(kBlocks * kBlocks * kBlocks, 0.0);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        b[((k / per) * kBlocks + j / per) * kBlocks + i / per] +=
          v[(static_cast<std::size_t>(k) * n + j) * n + i];
  for (double& x : b)
    x /= static_cast<double>(per) * per * per;
  return b;
}

// Point-wise and radial-profile errors of a whole-grid total fluence (n^3, world units)
// against the Monte Carlo's 16^3 block means.
void Errors(const std::vector<double>& total, int n, const std::vector<double>& ref,
            double& pointwise, double& profile)
{
    const std::vector<double> sol = BlockMean(total, n);
    double num = 0.0, den = 0.0;
    std::vector<double> shellSol(16, 0.0), shellRef(16, 0.0);
    std::vector<int> shellN(16, 0);
    for (int k = 0; k < kBlocks; ++k)
      for (int j = 0; j < kBlocks; ++j)
        for (int i = 0; i < kBlocks; ++i)
        {
          const std::size_t b = (static_cast<std::size_t>(k) * kBlocks + j) * kBlocks + i;
          const double dx = 2 * i + 0.5 - kLight[0], dy = 2 * j + 0.5 - kLight[1],
                       dz = 2 * k + 0.5 - kLight[2];
          const double rr = std::sqrt(dx * dx + dy * dy + dz * dz);
          if (rr < 3.0)
            continue;
          num += (sol[b] - ref[b]) * (sol[b] - ref[b]);
          den += ref[b] * ref[b];
          const int shell = static_cast<int>((rr - 3.0) / 2.0);
          if (3.0 + 2.0 * shell < 15.5 && shell < 16) // the shells [3 + 2q, 5 + 2q) starting inside r = 15.5
          {
            shellSol[shell] += sol[b];
            shellRef[shell] += ref[b];
            ++shellN[shell];
          }
        }
    double prof = 0.0;
    int shells = 0;
    for (int q = 0; q < 16; ++q)
      if (shellN[q] > 0 && shellRef[q] > 0)
      {
        const double e = shellSol[q] / shellRef[q] - 1.0;
        prof += e * e;
        ++shells;
      }
  pointwise = std::sqrt(num / den);
  profile = std::sqrt(prof / std::max(shells, 1));
}

rte::Scene Cube(int n, double albedo)
{
  rte::Scene s;
  const double h = static_cast<double>(kCells) / n;
  s.grid.dims = { { n, n, n } };
  s.grid.spacing = { { h, h, h } };
  s.grid.origin = { { -0.5 + 0.5 * h, -0.5 + 0.5 * h, -0.5 + 0.5 * h } };
  s.medium.extinction.assign(static_cast<std::size_t>(n) * n * n, 0.2f);
  s.medium.uniformAlbedo = static_cast<float>(albedo);
  rte::PointLight l;
  l.position = { { kLight[0], kLight[1], kLight[2] } };
  l.power = 1.0;
  s.lights.push_back(l);
  return s;
}

std::vector<int> Ints(const std::string& list)
{
  std::vector<int> v;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ','))
    v.push_back(std::atoi(item.c_str()));
  return v;
}
} // namespace

int main(int argc, char** argv)
{
  std::string mcPath, backendName = "CUDA", sizes = "16,32,64,128,256", json = "study_timing.json";
  std::string slabList, periodList = "1,2,4,8,16";
  int slabSize = 32;
  double albedo = 0.9;
  for (int i = 1; i + 1 < argc; i += 2)
  {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--mc")
      mcPath = v;
    else if (a == "--backend")
      backendName = v;
    else if (a == "--sizes")
      sizes = v;
    else if (a == "--albedo")
      albedo = std::atof(v.c_str());
    else if (a == "--json")
      json = v;
    else if (a == "--slabs")
      slabList = v;
    else if (a == "--periods")
      periodList = v;
    else if (a == "--slab-size")
      slabSize = std::atoi(v.c_str());
    else
    {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  const std::size_t c = static_cast<std::size_t>(kCells) * kCells * kCells;
  std::vector<double> mc(3 * c);
  {
    std::ifstream f(mcPath, std::ios::binary);
    if (!f.read(reinterpret_cast<char*>(mc.data()), static_cast<std::streamsize>(mc.size() * 8)))
    {
      std::fprintf(stderr, "cannot read the Monte Carlo file %s (32^3 voxels)\n", mcPath.c_str());
      return 1;
    }
  }
  std::vector<double> mcTotal(c);
  for (std::size_t p = 0; p < c; ++p)
    mcTotal[p] = mc[p] + mc[2 * c + p];
  const std::vector<double> ref = BlockMean(mcTotal, kCells);
  int exitCode = 0;
  std::unique_ptr<rte::Backend> backend = rtebench::RequireBackend(backendName, &exitCode);
  if (!backend)
    return exitCode;
  const rte::BackendKind kind = backend->Kind();
  if (!slabList.empty())
  {
    // the halo-exchange period against the independent reference: the slab decomposition
    // (rte/Slabs.h, the distributed algorithm in threads) at n = slabSize, tolerance 1e-6
    std::ofstream out(json);
    out << "{\"backend\": \"" << backend->Description() << "\", \"n\": " << slabSize
        << ", \"runs\": [\n";
    std::printf("%-6s %4s %8s %10s %10s %12s %12s\n", "slabs", "K", "iters", "iter s", "comm s",
      "point-wise", "profile");
    bool firstRun = true;
    for (int slabs : Ints(slabList))
      for (int period : Ints(periodList))
      {
        if (slabs == 1 && period != 1)
          continue;
        rte::SlabRunOptions so;
        so.slabs = slabs;
        so.backend = kind;
        so.pipeline = rte::FilterDefaultOptions();
        so.pipeline.iteration.maxIterations = 100000;
        so.pipeline.iteration.tolerance = 1e-6;
        so.pipeline.iteration.haloExchangePeriod = period;
        rte::SlabRunResult r;
        rte::Scene cube = Cube(slabSize, albedo);
        rte::PrepareFilterScene(cube);
        rte::Status st = rte::RunSlabs(cube, so, r);
        if (!st)
        {
          std::fprintf(stderr, "%d slabs, K %d: %s\n", slabs, period, st.message.c_str());
          return 1;
        }
        std::vector<double> total(r.mediaFluence.size());
        for (std::size_t p = 0; p < total.size(); ++p)
          total[p] = static_cast<double>(r.mediaFluence[p]) + r.directFluence[p];
        double pointwise = 0.0, profile = 0.0, seconds = 0.0, comm = 1e300;
        Errors(total, slabSize, ref, pointwise, profile);
        for (const rte::SlabTimes& t : r.slabs)
        {
          seconds = std::max(seconds, t.iterationSeconds);
          comm = std::min(comm, t.communicationSeconds);
        }
        std::printf("%-6d %4d %8d %10.3f %10.3f %12.3e %12.3e\n", slabs, period,
          r.report.iterations, seconds, comm, pointwise, profile);
        out << (firstRun ? "" : ",\n") << "  {\"slabs\": " << slabs << ", \"K\": " << period
            << ", \"iterations\": " << r.report.iterations << ", \"iteration_seconds\": "
            << seconds << ", \"communication_seconds\": " << comm
            << ", \"pointwise_error\": " << pointwise << ", \"profile_error\": " << profile << "}";
        firstRun = false;
      }
    out << "\n]}\n";
    return 0;
  }
  std::ofstream out(json);
  out << "{\"backend\": \"" << backend->Description() << "\", \"albedo\": " << albedo
      << ", \"runs\": [\n";
  std::printf("%-6s %10s %8s %10s %12s %12s %12s  (%s)\n", "n", "init s", "iters", "iter s",
    "ms/iter", "point-wise", "profile", backend->Description().c_str());
  std::stringstream ss(sizes);
  std::string item;
  bool first = true;
  while (std::getline(ss, item, ','))
  {
    const int n = std::atoi(item.c_str());
    if (n < kBlocks || n % kBlocks)
    {
      std::fprintf(stderr, "size %d: must be a multiple of %d\n", n, kBlocks);
      return 2;
    }
    rte::Scene s = Cube(n, albedo);
    rte::PrepareFilterScene(s); // as the filters run by default (what the study measures)
    const double h = static_cast<double>(kCells) / n;
    rte::PipelineOptions po = rte::FilterDefaultOptions();
    po.iteration.maxIterations = 100000;
    po.iteration.tolerance = 1e-6;
    rte::PipelineResult r;
    rte::Status st = rte::RunPipeline(*backend, s, po, r);
    if (!st)
    {
      std::fprintf(stderr, "n = %d: %s\n", n, st.message.c_str());
      return 1;
    }
    const std::vector<double> total = rte::TotalFluence(r);
    double pointwise = 0.0, profile = 0.0;
    Errors(total, n, ref, pointwise, profile);

    std::printf("%-6d %10.3f %8d %10.3f %12.4f %12.3e %12.3e\n", n, r.initialSeconds,
      r.report.iterations, r.report.seconds, 1000.0 * r.report.seconds / std::max(1, r.report.iterations),
      pointwise, profile);
    std::fflush(stdout);
    out << (first ? "" : ",\n") << "  {\"n\": " << n << ", \"spacing\": " << h
        << ", \"initial_approximation_seconds\": " << r.initialSeconds
        << ", \"iterations\": " << r.report.iterations << ", \"iteration_seconds\": "
        << r.report.seconds << ", \"pointwise_error\": " << pointwise
        << ", \"profile_error\": " << profile << "}";
    first = false;
  }
  out << "\n]}\n";
  return 0;
}
