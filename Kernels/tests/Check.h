// Minimal test helpers for the core's tests (no test framework, so that the GPU machine,
// which has none, builds them too). Each test program returns non-zero on failure.
#pragma once

#include "rte/Scenes.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace rtetest
{
inline int& Failures()
{
  static int n = 0;
  return n;
}
} // namespace rtetest

#define RTE_CHECK(cond, ...)                                                                   \
  do                                                                                           \
  {                                                                                            \
    if (!(cond))                                                                               \
    {                                                                                          \
      std::fprintf(stderr, "FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);                     \
      std::fprintf(stderr, __VA_ARGS__);                                                       \
      std::fprintf(stderr, "\n");                                                              \
      ++rtetest::Failures();                                                                   \
    }                                                                                          \
  } while (0)

#define RTE_REPORT(...)                                                                        \
  do                                                                                           \
  {                                                                                            \
    std::printf(__VA_ARGS__);                                                                  \
    std::printf("\n");                                                                         \
    std::fflush(stdout);                                                                       \
  } while (0)

#define RTE_TEST_RESULT() (rtetest::Failures() == 0 ? 0 : 1)

namespace rtetest
{
// The exit status of a test whose backend could not be created: 77 (ctest's skip) when the
// machine has no such device, but a failure when the device is there and the backend is
// broken (its program did not build, for instance), or when RTE_REQUIRE_BACKENDS (a
// comma-separated list, set by .ci/run and the device scripts) names the backend: a broken
// OpenCL kernel must not pass as "skipped".
inline int BackendUnavailable(const char* kind, const std::string& note)
{
  const char* required = std::getenv("RTE_REQUIRE_BACKENDS");
  const bool mustHave = required && std::strstr(required, kind) != nullptr;
  const bool broken = note.find("did not build") != std::string::npos ||
    note.find("failed:") != std::string::npos;
  if (mustHave || broken)
  {
    std::fprintf(stderr, "FAIL: the %s backend is %s: %s\n", kind,
                 broken ? "broken" : "required (RTE_REQUIRE_BACKENDS) but not available",
                 note.c_str());
    return 1;
  }
  std::printf("%s backend not available: skipped (%s)\n", kind, note.c_str());
  return 77; // ctest SKIP_RETURN_CODE
}
} // namespace rtetest

namespace rtetest
{
// The homogeneous cube of the built-in scenes (light at the centre), n^3 points.
inline rte::Scene Cube(int n, double sigma, double albedo, double g = 0.0)
{
  rte::SceneOptions o;
  o.dims = { { n, n, n } };
  o.extinction = sigma;
  o.albedo = albedo;
  o.anisotropy = g;
  return rte::MakeScene(rte::SceneKind::HomogeneousCube, o);
}
} // namespace rtetest
