// libFuzzer harness over the solver core's input validation and stages: the bytes describe a
// small scene (dimensions, spacing, origin, raw float medium values, lights, options), with no
// restriction on the values (NaN, infinities, negative, huge). Any scene the validation accepts
// is solved on the CPU backend, and the invariants are asserted: the run succeeds or fails
// with a Status, never crashes; every output is finite and non-negative; the residual is
// finite. Build with clang: -DRTE_BUILD_FUZZERS=ON (see Kernels/fuzz/CMakeLists.txt).
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Stages.h"

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>

namespace
{
struct Reader
{
  const std::uint8_t* data;
  std::size_t size, at = 0;
  std::uint8_t Byte() { return at < size ? data[at++] : 0; }
  float Float()
  {
    std::uint32_t u = 0;
    for (int i = 0; i < 4; ++i)
      u |= static_cast<std::uint32_t>(Byte()) << (8 * i);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  // a value in [lo, hi] from one byte, or an arbitrary float with 1/8 chance
  float Ranged(float lo, float hi)
  {
    std::uint8_t b = Byte();
    if ((b & 7) == 0)
      return Float();
    return lo + (hi - lo) * (b >> 3) / 31.0f;
  }
};

bool Verbose()
{
  static const bool v = std::getenv("RTE_FUZZ_VERBOSE") != nullptr;
  return v;
}

void CheckAt(bool ok, const char* what)
{
  if (!ok)
  {
    std::fprintf(stderr, "invariant violated: %s\n", what);
    __builtin_trap();
  }
}
#define Check(x) CheckAt((x), #x)

void Describe(const rte::Scene& s)
{
  std::fprintf(stderr, "dims %d %d %d spacing %g %g %g origin %g %g %g\n", s.grid.dims[0],
    s.grid.dims[1], s.grid.dims[2], s.grid.spacing[0], s.grid.spacing[1], s.grid.spacing[2],
    s.grid.origin[0], s.grid.origin[1], s.grid.origin[2]);
  for (std::size_t i = 0; i < s.medium.extinction.size(); ++i)
    std::fprintf(stderr, "  p%zu sigma_t %g albedo %g g %g\n", i, s.medium.extinction[i],
      s.medium.albedo.empty() ? s.medium.uniformAlbedo : s.medium.albedo[i],
      s.medium.anisotropy.empty() ? s.medium.uniformAnisotropy : s.medium.anisotropy[i]);
  for (const rte::PointLight& l : s.lights)
    std::fprintf(stderr, "  light (%g %g %g) power %g\n", l.position[0], l.position[1],
      l.position[2], l.power);
}

rte::Backend& Cpu()
{
  static std::unique_ptr<rte::Backend> b = rte::CreateCpuBackend(1);
  return *b;
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  Reader in{ data, size };
  rte::Scene scene;
  for (int c = 0; c < 3; ++c)
    scene.grid.dims[c] = static_cast<int>(in.Byte() % 7); // 0..6, 0 is invalid on purpose
  for (int c = 0; c < 3; ++c)
    scene.grid.spacing[c] = in.Ranged(-1.0f, 4.0f);
  for (int c = 0; c < 3; ++c)
    scene.grid.origin[c] = in.Ranged(-10.0f, 10.0f);
  const std::size_t n = scene.grid.dims[0] > 0 && scene.grid.dims[1] > 0 && scene.grid.dims[2] > 0
    ? scene.grid.PointCount()
    : static_cast<std::size_t>(in.Byte() % 5);
  const int arrays = in.Byte();
  for (std::size_t p = 0; p < n; ++p)
    scene.medium.extinction.push_back(in.Ranged(0.0f, 5.0f));
  if (arrays & 1)
    for (std::size_t p = 0; p < n; ++p)
      scene.medium.albedo.push_back(in.Ranged(0.0f, 1.0f));
  else
    scene.medium.uniformAlbedo = in.Ranged(0.0f, 1.0f);
  if (arrays & 2)
    for (std::size_t p = 0; p < n; ++p)
      scene.medium.anisotropy.push_back(in.Ranged(-0.999f, 0.999f));
  else
    scene.medium.uniformAnisotropy = in.Ranged(-0.999f, 0.999f);
  const int lights = in.Byte() % 4;
  for (int l = 0; l < lights; ++l)
  {
    rte::PointLight light;
    for (int c = 0; c < 3; ++c)
      light.position[c] = in.Ranged(-15.0f, 25.0f);
    light.power = in.Ranged(0.0f, 100.0f);
    scene.lights.push_back(light);
  }
  rte::PipelineOptions po;
  po.iteration.maxIterations = in.Byte() % 6;
  po.iteration.tolerance = in.Ranged(0.0f, 1e-3f);
  po.initial.rayMarchStep = in.Ranged(0.05f, 2.0f);
  po.iteration.quadrature = static_cast<rte::InScatterQuadrature>(in.Byte() % 3);

  if (Verbose())
  {
    Describe(scene);
    std::fprintf(stderr, "  iterations %d tol %g step %g\n", po.iteration.maxIterations,
      po.iteration.tolerance, po.initial.rayMarchStep);
  }
  rte::PipelineResult r;
  rte::Status st = rte::RunPipeline(Cpu(), scene, po, r);
  if (!st)
  {
    if (Verbose())
      std::fprintf(stderr, "  refused: %s\n", st.message.c_str());
    Check(!st.message.empty()); // every failure says why
    return 0;
  }
  auto finite = [](const std::vector<float>& v) {
    for (float x : v)
      if (!std::isfinite(x) || x < 0.0f)
        return false;
    return true;
  };
  Check(finite(r.initial.directFluence));
  Check(finite(r.initial.opticalDepth));
  Check(finite(r.initial.source.data));
  Check(finite(r.initial.mediaRadiance.data));
  Check(finite(r.radiance.data));
  Check(finite(rte::MediaFluence(r.problem, r.radiance)));
  for (const rte::ConvergenceRecord& h : r.report.history)
    Check(std::isfinite(h.residual) && h.residual >= 0.0);

  rte::RenderInputs inputs;
  inputs.opticalDepth = &r.initial.opticalDepth;
  inputs.mediaRadiance = &r.radiance;
  inputs.step = in.Ranged(0.1f, 2.0f);
  const double dir[3] = { in.Ranged(-1, 1), in.Ranged(-1, 1), in.Ranged(-1, 1) };
  const double up[3] = { 0.0, 0.0, 1.0 };
  rte::CameraSpec cam = rte::AutoCamera(r.problem.grid, dir, up, 30.0, 6, 5);
  rte::RenderImage image;
  st = rte::RunVolumeRender(Cpu(), r.problem, inputs, cam, image);
  if (st)
  {
    Check(finite(image.radiance));
    for (float a : image.opacity)
      Check(std::isfinite(a) && a >= 0.0f && a <= 1.0f);
  }
  return 0;
}
