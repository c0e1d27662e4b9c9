// rte_scene_study -- the scene table of docs/Accuracy.md without ParaView, for GPU machines:
// the same scenes as Examples/accuracy_study.py (33^3 points, spacing 1, light near the centre:
// the pure absorber against the closed form, homogeneous cubes of albedo 0.5 / 0.9 / 0.99 with
// g = 0 and 0.9, a two-layer medium and a medium with a void), each solved three times from its
// initial approximation (no iteration; 20 iterations; to a relative residual of 1e-6), timed,
// and compared with the study's Monte Carlo files (its work folder, which the study writes) by
// the study's two metrics: the point-wise relative L2 error over the points at least 3 from the
// light, and the RMS of the relative error of the means over radial shells of width 2.
//
//   rte_scene_study --work docs/accuracy/work [--backend CPU|OpenCL|CUDA] [--json out.json]
//                   [--repeat 3]
// The times are the best of --repeat runs (the first run on a GPU includes its warm-up).
#include "BenchCommon.h"
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Stages.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace
{
const int N = 33;
const double kLight[3] = { N / 2 + 0.23, N / 2 - 0.18, N / 2 + 0.11 }; // the study's light
const double kPi = 3.14159265358979323846;

struct Reference
{
  std::vector<double> total, sem;
  double seconds = 0.0;
  bool ok = false;
};

std::string Num(double v)
{
  // Python's "%g"
  char b[64];
  std::snprintf(b, sizeof(b), "%g", v);
  return b;
}

Reference ReadMonteCarlo(const std::string& path)
{
  Reference r;
  const std::size_t c = static_cast<std::size_t>(N) * N * N;
  std::vector<double> m(3 * c);
  std::ifstream f(path, std::ios::binary);
  if (!f.read(reinterpret_cast<char*>(m.data()), static_cast<std::streamsize>(m.size() * 8)))
  {
    std::fprintf(stderr, "cannot read the Monte Carlo file %s (33^3 voxels; run "
                         "Examples/accuracy_study.py once to write it)\n", path.c_str());
    return r;
  }
  r.total.resize(c);
  r.sem.assign(m.begin() + c, m.begin() + 2 * c);
  for (std::size_t p = 0; p < c; ++p)
    r.total[p] = m[p] + m[2 * c + p];
  std::ifstream s(path + ".seconds");
  s >> r.seconds;
  r.ok = true;
  return r;
}

double Radius(int i, int j, int k)
{
  const double dx = i - kLight[0], dy = j - kLight[1], dz = k - kLight[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// the study's rel_l2 over r >= rmin and profile_error over shells [3 + 2q, 5 + 2q) below 16
void Errors(const std::vector<double>& a, const std::vector<double>& b, double rmin,
            double& pointwise, double& profile)
{
  double num = 0.0, den = 0.0;
  const int shells = 7; // lo = 3, 5, ..., 15 < (N - 1) / 2 = 16
  std::vector<double> sa(shells, 0.0), sb(shells, 0.0);
  std::vector<int> count(shells, 0);
  for (int k = 0; k < N; ++k)
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * N + j) * N + i;
        const double r = Radius(i, j, k);
        if (r >= rmin)
        {
          num += (a[p] - b[p]) * (a[p] - b[p]);
          den += b[p] * b[p];
        }
        if (r >= 3.0)
        {
          const int q = static_cast<int>((r - 3.0) / 2.0);
          if (q < shells)
          {
            sa[q] += a[p];
            sb[q] += b[p];
            ++count[q];
          }
        }
      }
  double e2 = 0.0;
  int used = 0;
  for (int q = 0; q < shells; ++q)
    if (count[q] > 0 && sb[q] > 0.0)
    {
      const double e = sa[q] / sb[q] - 1.0; // the ratio of the means = the ratio of the sums
      e2 += e * e;
      ++used;
    }
  pointwise = std::sqrt(num / den);
  profile = std::sqrt(e2 / std::max(used, 1));
}

double Noise(const Reference& r)
{
  double num = 0.0, den = 0.0;
  for (int k = 0; k < N; ++k)
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * N + j) * N + i;
        if (Radius(i, j, k) >= 3.0)
        {
          num += r.sem[p] * r.sem[p];
          den += r.total[p] * r.total[p];
        }
      }
  return std::sqrt(num / den);
}

rte::Scene Grid()
{
  rte::Scene s;
  s.grid.dims = { { N, N, N } };
  s.grid.spacing = { { 1.0, 1.0, 1.0 } };
  s.grid.origin = { { 0.0, 0.0, 0.0 } };
  rte::PointLight l;
  l.position = { { kLight[0], kLight[1], kLight[2] } };
  l.power = 1.0;
  s.lights.push_back(l);
  return s;
}

rte::Scene Cube(double albedo, double g)
{
  rte::Scene s = Grid();
  s.medium.extinction.assign(static_cast<std::size_t>(N) * N * N, 0.2f);
  s.medium.uniformAlbedo = static_cast<float>(albedo);
  s.medium.uniformAnisotropy = static_cast<float>(g);
  return s;
}

// the study's arrays: two layers in z (sigma_t 0.1 / 0.4, albedo 0.95 / 0.8) and a
// 9 x 7 x 9 void next to the light in sigma_t 0.25, albedo 0.9
rte::Scene Voxels(bool twoLayers)
{
  rte::Scene s = Grid();
  const std::size_t c = static_cast<std::size_t>(N) * N * N;
  s.medium.extinction.resize(c);
  s.medium.albedo.resize(c);
  s.medium.anisotropy.assign(c, 0.0f);
  const int m = N / 2;
  for (int k = 0; k < N; ++k)
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i)
      {
        const std::size_t p = (static_cast<std::size_t>(k) * N + j) * N + i;
        if (twoLayers)
        {
          s.medium.extinction[p] = k < m ? 0.1f : 0.4f;
          s.medium.albedo[p] = k < m ? 0.95f : 0.8f;
        }
        else
        {
          const bool hole = k >= m - 4 && k < m + 5 && j >= m + 3 && j < m + 10 && i >= m - 4 && i < m + 5;
          s.medium.extinction[p] = hole ? 0.0f : 0.25f;
          s.medium.albedo[p] = 0.9f;
        }
      }
  return s;
}

struct Stage
{
  int iterations = 0;
  double seconds = 1e300, pointwise = 0.0, profile = 0.0;
};

// One solve from the initial approximation: total fluence, time (init + iteration).
bool Solve(rte::Backend& backend, const rte::Scene& scene, int iterations, double tolerance,
           std::vector<double>& total, Stage& stage)
{
  // as the filters run by default (what the pvbatch study measures)
  rte::PipelineOptions po = rte::FilterDefaultOptions();
  po.iteration.maxIterations = iterations;
  po.iteration.tolerance = tolerance;
  rte::Scene prepared = scene;
  rte::PrepareFilterScene(prepared);
  rte::PipelineResult r;
  rte::Status st = rte::RunPipeline(backend, prepared, po, r);
  if (!st)
  {
    std::fprintf(stderr, "%s\n", st.message.c_str());
    return false;
  }
  total = rte::TotalFluence(r);
  stage.iterations = r.report.iterations;
  stage.seconds = std::min(stage.seconds, r.initialSeconds + r.report.seconds);
  return true;
}
} // namespace

int main(int argc, char** argv)
{
  std::string work = "docs/accuracy/work", backendName = "CPU", json = "scene_study.json";
  int repeat = 3;
  for (int i = 1; i + 1 < argc; i += 2)
  {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--work")
      work = v;
    else if (a == "--backend")
      backendName = v;
    else if (a == "--json")
      json = v;
    else if (a == "--repeat")
      repeat = std::max(1, std::atoi(v.c_str()));
    else
    {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  int exitCode = 0;
  std::unique_ptr<rte::Backend> backend = rtebench::RequireBackend(backendName, &exitCode);
  if (!backend)
    return exitCode;
  struct Case
  {
    std::string name;
    rte::Scene scene;
    std::string mc; // empty: the closed form
  };
  std::vector<Case> cases;
  cases.push_back({ "pure absorber (closed form)", Cube(0.0, 0.0), "" });
  const std::string lightTag = Num(kLight[0]) + "_" + Num(kLight[1]) + "_" + Num(kLight[2]);
  for (double albedo : { 0.5, 0.9, 0.99 })
    for (double g : { 0.0, 0.9 })
    {
      const int photons = albedo < 0.99 ? 2000000 : 1000000;
      cases.push_back({ "cube, albedo " + Num(albedo) + ", g " + Num(g), Cube(albedo, g),
        work + "/mc_33_0.2_" + Num(albedo) + "_" + Num(g) + "_" + lightTag + "_" +
          std::to_string(photons) + "_12345.bin" });
    }
  cases.push_back({ "two layers (voxel Monte Carlo)", Voxels(true), work + "/mcv_two_layers_2000000.bin" });
  cases.push_back({ "void (voxel Monte Carlo)", Voxels(false), work + "/mcv_void_2000000.bin" });

  std::ofstream out(json);
  out << "{\"backend\": \"" << backend->Description() << "\", \"n\": " << N
      << ", \"repeat\": " << repeat << ", \"scenes\": [\n";
  std::printf("%-32s %-30s %-30s %-38s %s   (%s)\n", "scene", "initial approximation",
    "20 iterations", "converged (1e-6)", "MC noise (s)", backend->Description().c_str());
  bool first = true;
  for (const Case& cs : cases)
  {
    std::vector<double> ref;
    double rmin = 3.0, noise = 0.0, mcSeconds = 0.0;
    if (cs.mc.empty())
    {
      ref.resize(static_cast<std::size_t>(N) * N * N);
      for (int k = 0; k < N; ++k)
        for (int j = 0; j < N; ++j)
          for (int i = 0; i < N; ++i)
          {
            const double r = std::max(Radius(i, j, k), 1e-9);
            ref[(static_cast<std::size_t>(k) * N + j) * N + i] = std::exp(-0.2 * r) / (4.0 * kPi * r * r);
          }
      rmin = 2.0;
    }
    else
    {
      Reference mc = ReadMonteCarlo(cs.mc);
      if (!mc.ok)
        return 1;
      ref = mc.total;
      noise = Noise(mc);
      mcSeconds = mc.seconds;
    }
    const bool absorber = cs.mc.empty();
    Stage stages[3];
    const int its[3] = { 0, 20, 100000 };
    const double tol[3] = { 0.0, 0.0, 1e-6 };
    const int count = absorber ? 1 : 3;
    for (int s = 0; s < count; ++s)
    {
      std::vector<double> total;
      for (int rep = 0; rep < repeat; ++rep)
        if (!Solve(*backend, cs.scene, its[s], tol[s], total, stages[s]))
          return 1;
      Errors(total, ref, rmin, stages[s].pointwise, stages[s].profile);
    }
    char line[512];
    if (absorber)
      std::snprintf(line, sizeof(line), "%-32s %.2e / %.2e (%.4f s)", cs.name.c_str(),
        stages[0].pointwise, stages[0].profile, stages[0].seconds);
    else
      std::snprintf(line, sizeof(line),
        "%-32s %.2e / %.2e (%.4f s)  %.2e / %.2e (%.4f s)  %.2e / %.2e (%.4f s, %3d its)  %.1e (%.1f s)",
        cs.name.c_str(), stages[0].pointwise, stages[0].profile, stages[0].seconds,
        stages[1].pointwise, stages[1].profile, stages[1].seconds, stages[2].pointwise,
        stages[2].profile, stages[2].seconds, stages[2].iterations, noise, mcSeconds);
    std::printf("%s\n", line);
    std::fflush(stdout);
    out << (first ? "" : ",\n") << "  {\"scene\": \"" << cs.name << "\", \"mc_noise\": " << noise
        << ", \"mc_seconds\": " << mcSeconds;
    const char* labels[3] = { "initial", "20 iterations", "converged" };
    for (int s = 0; s < count; ++s)
      out << ", \"" << labels[s] << "\": {\"iterations\": " << stages[s].iterations
          << ", \"seconds\": " << stages[s].seconds << ", \"error\": " << stages[s].pointwise
          << ", \"profile\": " << stages[s].profile << "}";
    out << "}";
    first = false;
  }
  out << "\n]}\n";
  return 0;
}
