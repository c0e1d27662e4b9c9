// Kernels.TransportCorrection: rte::ApplyTransportCorrection keeps what the similarity principle
// keeps and nothing else. Per point with g > 0 and albedo > 0: the absorption sigma_a and the
// reduced scattering sigma_s (1 - g) are unchanged, g becomes 0; points with g <= 0, albedo 0
// or sigma_t 0 are untouched; uniform albedo and g are expanded per point. Whether the corrected
// solve is right is checked against Monte Carlo (Reference.MCXScenes: tissue at g 0.9, two
// layers, fog at g 0.6; docs/Accuracy.md), not here.
#include "Check.h"

#include "rte/Problem.h"

#include <random>

namespace
{
double RelDiff(double a, double b)
{
  const double s = std::max(std::fabs(a), std::fabs(b));
  return s > 0.0 ? std::fabs(a - b) / s : 0.0;
}

void CheckPerPoint()
{
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  rte::Medium m;
  const int n = 20000;
  for (int p = 0; p < n; ++p)
  {
    const int kind = p % 5; // 0: g > 0; 1: g < 0; 2: g = 0; 3: albedo 0; 4: void
    m.extinction.push_back(kind == 4 ? 0.0f : 0.01f + 20.0f * u(rng));
    m.albedo.push_back(kind == 3 ? 0.0f : (p % 7 == 0 ? 1.0f : u(rng)));
    m.anisotropy.push_back(kind == 1 ? -0.95f * u(rng) : kind == 2 ? 0.0f : 0.999f * u(rng));
  }
  const rte::Medium before = m;
  RTE_CHECK(rte::HasForwardScattering(m), "a medium with g > 0 points was not seen as forward scattering");
  rte::ApplyTransportCorrection(m);
  double worstAbs = 0.0, worstReduced = 0.0;
  int changed = 0, unchangedWrong = 0;
  for (int p = 0; p < n; ++p)
  {
    const double st0 = before.extinction[p], a0 = before.albedo[p], g0 = before.anisotropy[p];
    const double st1 = m.extinction[p], a1 = m.albedo[p], g1 = m.anisotropy[p];
    RTE_CHECK(a1 >= 0.0 && a1 <= 1.0 && st1 >= 0.0 && std::isfinite(st1), "point %d: sigma_t %g albedo %g",
              p, st1, a1);
    if (g0 > 0.0 && a0 > 0.0 && st0 > 0.0)
    {
      ++changed;
      worstAbs = std::max(worstAbs, std::fabs(st0 * (1 - a0) - st1 * (1 - a1)) / st0);
      worstReduced = std::max(worstReduced, std::fabs(st0 * a0 * (1 - g0) - st1 * a1 * (1 - g1)) / st0);
      RTE_CHECK(g1 == 0.0, "point %d: g %g after the correction", p, g1);
      RTE_CHECK(st1 <= st0, "point %d: sigma_t grew from %g to %g", p, st0, st1);
    }
    else if (!(st1 == st0 && a1 == a0 && g1 == g0))
      ++unchangedWrong;
  }
  RTE_REPORT("per point: %d of %d corrected (expected %d); sigma_a kept to %.2e of sigma_t, sigma_s (1 - g) "
             "to %.2e (bound 1e-6 each, float storage); %d of the others changed (bound 0)",
             changed, n, n / 5, worstAbs, worstReduced, unchangedWrong);
  RTE_CHECK(worstAbs <= 1e-6, "sigma_a changed by %.3g", worstAbs);
  RTE_CHECK(worstReduced <= 1e-6, "the reduced scattering changed by %.3g", worstReduced);
  RTE_CHECK(unchangedWrong == 0, "%d points without forward scattering were changed", unchangedWrong);
  RTE_CHECK(changed == n / 5, "%d points were corrected, expected %d", changed, n / 5);
}

void CheckUniform()
{
  // uniform albedo and g (empty arrays): expanded per point
  rte::Medium m;
  m.extinction = { 0.0f, 5.05f, 1.0f };
  m.uniformAlbedo = 5.0f / 5.05f;
  m.uniformAnisotropy = 0.9f;
  rte::ApplyTransportCorrection(m);
  RTE_CHECK(m.albedo.size() == 3 && m.anisotropy.size() == 3, "uniform values not expanded (%zu, %zu)",
            m.albedo.size(), m.anisotropy.size());
  if (m.albedo.size() == 3)
  {
    // tissue: mu_a 0.05, mu_s 5, g 0.9 -> sigma_t' = 0.05 + 0.5 = 0.55, albedo' = 0.5 / 0.55
    RTE_REPORT("tissue (mu_a 0.05, mu_s 5, g 0.9): sigma_t %.6f (expected 0.55), albedo %.6f "
               "(expected %.6f), g %g\n", m.extinction[1], m.albedo[1], 0.5 / 0.55, m.anisotropy[1]);
    RTE_CHECK(RelDiff(m.extinction[1], 0.55) <= 1e-6, "sigma_t %g", m.extinction[1]);
    RTE_CHECK(RelDiff(m.albedo[1], 0.5 / 0.55) <= 1e-6, "albedo %g", m.albedo[1]);
    RTE_CHECK(m.extinction[0] == 0.0f, "a void got sigma_t %g", m.extinction[0]);
  }
  rte::Medium iso;
  iso.extinction = { 1.0f, 2.0f };
  iso.uniformAlbedo = 0.9f;
  iso.uniformAnisotropy = -0.3f;
  RTE_CHECK(!rte::HasForwardScattering(iso), "g < 0 taken for forward scattering");
  iso.uniformAnisotropy = 0.3f;
  iso.uniformAlbedo = 0.0f;
  RTE_CHECK(!rte::HasForwardScattering(iso), "albedo 0 taken for forward scattering");
}
void CheckRule()
{
  // TransportCorrectionApplies, as README and the XML document it, with the largest g of a medium
  using rte::TransportCorrection;
  struct Case
  {
    TransportCorrection mode;
    double gMax;
    bool mediaTerm;
    bool expected;
  };
  const Case cases[] = {
    { TransportCorrection::Auto, 0.9, true, true },    // tissue
    { TransportCorrection::Auto, 0.7, true, true },    // at the threshold
    { TransportCorrection::Auto, 0.6, true, false },   // the cloud
    { TransportCorrection::Auto, 0.9, false, false },  // single scattering: the real g
    { TransportCorrection::On, 0.6, true, true },
    { TransportCorrection::On, 0.3, false, true },
    { TransportCorrection::On, 0.0, true, false },     // nothing to correct
    { TransportCorrection::Off, 0.9, true, false },
  };
  int wrong = 0;
  for (const Case& c : cases)
  {
    const bool got = rte::TransportCorrectionApplies(c.mode, c.gMax > 0.0,
      c.gMax >= rte::kTransportCorrectionAnisotropy, c.mediaTerm);
    if (got != c.expected)
    {
      ++wrong;
      std::fprintf(stderr, "mode %d, g %.2f, media term %d: %d, expected %d\n", static_cast<int>(c.mode), c.gMax,
                   c.mediaTerm, got, c.expected);
    }
  }
  RTE_REPORT("the rule: %d of %zu cases wrong (bound 0)", wrong, sizeof(cases) / sizeof(cases[0]));
  RTE_CHECK(wrong == 0, "%d cases of the rule wrong", wrong);
}
} // namespace

int main()
{
  CheckPerPoint();
  CheckUniform();
  CheckRule();
  if (rtetest::Failures())
  {
    std::fprintf(stderr, "%d check(s) failed\n", rtetest::Failures());
    return 1;
  }
  std::printf("all transport-correction checks passed\n");
  return 0;
}
