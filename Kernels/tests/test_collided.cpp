// The direct light's collisions per cell (rte/Collided.h), on the CPU backend's optical depths:
//  1. conservation wherever the light sits: collided + escaped - entered = emitted (light
//     inside) or collided = entered - escaped (light outside), to 1e-3 of the emitted power
//     (the requirement), on thin, unit and thick voxels;
//  2. the light's own cell and its neighbours against an independent quadrature: 2e6
//     Fibonacci directions from the light, the exact chord of each ray through the cell
//     (homogeneous medium: collisions = Phi0 * sum over rays of (e^-tau_in - e^-tau_out) dOmega),
//     to 0.5 % (the sub-patch quadrature of the faces and the quadrature's own error).
#include "Check.h"
#include "rte/Backend.h"
#include "rte/Collided.h"
#include "rte/Stages.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace
{
struct Case
{
  const char* name;
  double light[3];
  double sigma;
};

// (1/4pi) sum over n Fibonacci directions of e^-sigma*t_in - e^-sigma*t_out through the cube
// [c - 0.5, c + 0.5] (cell of lattice point c, spacing 1) from the light L.
double RayQuadrature(const double* L, const int* c, double sigma, int n)
{
  double sum = 0.0;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int s = 0; s < n; ++s)
  {
    const double z = 1.0 - 2.0 * (s + 0.5) / n, r = std::sqrt(1.0 - z * z);
    const double d[3] = { r * std::cos(golden * s), r * std::sin(golden * s), z };
    double a = 0.0, b = 1e300;
    for (int k = 0; k < 3; ++k)
    {
      const double lo = c[k] - 0.5 - L[k], hi = c[k] + 0.5 - L[k];
      if (std::fabs(d[k]) < 1e-15)
      {
        if (lo > 0 || hi < 0)
          b = -1;
        continue;
      }
      double ta = lo / d[k], tb = hi / d[k];
      if (ta > tb)
        std::swap(ta, tb);
      a = std::max(a, ta);
      b = std::min(b, tb);
    }
    if (b > a)
      sum += std::exp(-sigma * a) - std::exp(-sigma * b);
  }
  return sum / n;
}
} // namespace

int main()
{
  std::string note;
  std::unique_ptr<rte::Backend> cpu = rte::CreateBackend(rte::BackendKind::CPU, &note);
  const int n = 16;
  const Case cases[] = {
    { "light on a lattice point, 1 mfp/voxel", { 8, 8, 8 }, 1.0 },
    { "light at a cell corner, 1 mfp/voxel", { 7.5, 7.5, 7.5 }, 1.0 },
    { "light on a face, 1 mfp/voxel", { 8, 7.5, 8.3 }, 1.0 },
    { "light off the lattice, 0.1 mfp/voxel", { 8.2, 7.9, 8.4 }, 0.1 },
    { "light off the lattice, 5 mfp/voxel", { 8.2, 7.9, 8.4 }, 5.0 },
    { "light on the boundary, 1 mfp/voxel", { -0.5, 8, 8 }, 1.0 },
    { "light outside, 0.3 mfp/voxel", { -4, 8.3, 7.7 }, 0.3 },
  };
  double worst = 0.0, worstCell = 0.0;
  for (const Case& c : cases)
  {
    rte::Scene scene = rtetest::Cube(n, c.sigma, 0.9);
    scene.lights[0].position = { { c.light[0], c.light[1], c.light[2] } };
    scene.lights[0].power = 1.0;
    rte::Problem problem;
    rte::Status st = rte::MakeProblem(scene, rte::Slab(), problem);
    RTE_CHECK(st.Ok(), "%s: %s", c.name, st.message.c_str());
    if (!st)
      continue;
    rte::InitialApproximationResult ia;
    st = rte::RunInitialApproximation(*cpu, problem, rte::BuildMarchField(problem),
                                      rte::InitialApproximationOptions(), ia);
    RTE_CHECK(st.Ok(), "%s: %s", c.name, st.message.c_str());
    if (!st)
      continue;
    const rte::CollidedResult r = rte::CollidedPower(problem, ia.opticalDepth, 0);
    double collided = 0.0;
    for (double p : r.power)
      collided += p;
    const double emitted = 4.0 * M_PI * problem.lights[0].intensity;
    const bool inside = c.light[0] >= -0.5 && c.light[0] < n - 0.5; // on the boundary: just inside
    const double balance = inside ? (collided + r.escaped - r.entered - emitted) / emitted
                                  : (collided - (r.entered - r.escaped)) / emitted;
    worst = std::max(worst, std::fabs(balance));
    RTE_CHECK(std::fabs(balance) <= 1e-3, "%s: collided %.6f escaped %.6f entered %.6f: balance %.2e",
              c.name, collided / emitted, r.escaped / emitted, r.entered / emitted, balance);
    // the cells around the light against the ray quadrature (homogeneous medium)
    double cellErr = 0.0;
    if (inside)
    {
      int base[3];
      for (int k = 0; k < 3; ++k)
        base[k] = static_cast<int>(std::floor(c.light[k] + 0.5 + 2e-5));
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx)
          {
            const int cell[3] = { base[0] + dx, base[1] + dy, base[2] + dz };
            if (cell[0] < 0 || cell[0] >= n)
              continue;
            const double ref = RayQuadrature(c.light, cell, c.sigma, 2000000);
            const double got = r.power[(static_cast<std::size_t>(cell[2]) * n + cell[1]) * n + cell[0]] / emitted;
            if (ref > 1e-6)
              cellErr = std::max(cellErr, std::fabs(got / ref - 1.0));
          }
      worstCell = std::max(worstCell, cellErr);
      RTE_CHECK(cellErr <= 5e-3, "%s: the 27 cells around the light differ from the ray quadrature by %.2e",
                c.name, cellErr);
    }
    std::printf("%-40s collided %.5f of the emitted power, balance %.1e (tolerance 1e-3), cells by the light vs rays %.1e (tolerance 5e-3)\n",
                c.name, collided / emitted, balance, cellErr);
  }
  std::printf("worst balance %.2e, worst cell %.2e\n", worst, worstCell);
  return RTE_TEST_RESULT();
}
