// Backend agreement: on the same scenes a backend's outputs must agree with the CPU backend's
// within 1e-4 relative (L2) after the same iterations. Also the memory check: a run that does
// not fit the device is refused with both numbers named.
// Usage: rte_test_backends OpenCL|CUDA   (exit 77 = skipped: backend not available)
#include "Check.h"

#include "rte/Collided.h"
#include "rte/Compare.h"
#include "rte/Diffusion.h"
#include "rte/Backend.h"
#include "rte/Pipeline.h"
#include "rte/Scenes.h"
#include "rte/Stages.h"

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace
{
using rte::RelativeL2;

struct Outputs
{
  rte::InitialApproximationResult init;
  rte::RadianceField radiance;
  std::vector<float> media;
  rte::RenderImage image;
  rte::IterationReport report;
};

bool Run(rte::Backend& backend, const rte::Scene& scene, Outputs& out, int iterations,
  rte::IterationAcceleration acceleration)
{
  rte::PipelineOptions po;
  po.iteration.maxIterations = iterations;
  po.iteration.acceleration = acceleration;
  po.iteration.tolerance = 0.0;
  rte::PipelineResult res;
  rte::Status st = rte::RunPipeline(backend, scene, po, res);
  if (!st)
  {
    std::printf("%s: %s\n", backend.Description().c_str(), st.message.c_str());
    return false;
  }
  out.init = res.initial;
  out.radiance = res.radiance;
  out.report = res.report;
  out.media = rte::MediaFluence(res.problem, res.radiance);
  rte::RenderInputs inputs;
  inputs.opticalDepth = &res.initial.opticalDepth;
  inputs.mediaRadiance = &res.radiance;
  const double dir[3] = { 1.0, -1.3, 0.8 }, up[3] = { 0.0, 0.0, 1.0 };
  rte::CameraSpec cam = rte::AutoCamera(res.problem.grid, dir, up, 30.0, 80, 60);
  st = rte::RunVolumeRender(backend, res.problem, inputs, cam, out.image);
  if (!st)
  {
    std::printf("render: %s\n", st.message.c_str());
    return false;
  }
  return true;
}

// The same algorithm on both backends: plain sweeps, and the diffusion synthetic acceleration
// (the CPU corrects in place, the GPU backends through IterationSession's generic
// MeanRadiance / AddIsotropic), each for a fixed number of iterations.
void Compare(rte::Backend& cpu, rte::Backend& other, const char* sceneName, const rte::Scene& scene,
  rte::IterationAcceleration acceleration)
{
  Outputs a, b;
  const int iterations = 40;
  const std::string label = std::string(sceneName) +
    (acceleration == rte::IterationAcceleration::Off ? ", plain" : ", accelerated");
  const char* name = label.c_str();
  if (!Run(cpu, scene, a, iterations, acceleration) ||
    !Run(other, scene, b, iterations, acceleration))
  {
    RTE_CHECK(false, "%s: a run failed", name);
    return;
  }
  RTE_CHECK(a.report.acceleration == b.report.acceleration,
    "%s: the two backends ran different iterations (%d vs %d)", name,
    static_cast<int>(a.report.acceleration), static_cast<int>(b.report.acceleration));
  const double tol = 1e-4;
  struct Item
  {
    const char* what;
    double err;
  } items[] = {
    { "direct fluence", RelativeL2(b.init.directFluence, a.init.directFluence) },
    { "optical depth", RelativeL2(b.init.opticalDepth, a.init.opticalDepth) },
    { "source Q", RelativeL2(b.init.source.data, a.init.source.data) },
    { "initial guess", RelativeL2(b.init.mediaRadiance.data, a.init.mediaRadiance.data) },
    { "media radiance", RelativeL2(b.radiance.data, a.radiance.data) },
    { "media fluence", RelativeL2(b.media, a.media) },
    { "image radiance", RelativeL2(b.image.radiance, a.image.radiance) },
  };
  for (const Item& it : items)
  {
    RTE_CHECK(it.err <= tol, "%s: %s differs from CPU by %.3e (relative L2)", name, it.what, it.err);
  }
  const double resErr = std::fabs(b.report.residual - a.report.residual) / a.report.residual;
  RTE_REPORT("%-22s vs CPU (tolerance %.0e): direct %.1e, tau %.1e, Q %.1e, guess %.1e, "
             "L_m %.1e, phi_m %.1e, image %.1e; residual after %d its %.3e vs %.3e",
             name, tol, items[0].err, items[1].err, items[2].err, items[3].err, items[4].err,
             items[5].err, items[6].err, iterations, b.report.residual, a.report.residual);
  RTE_CHECK(resErr < 1e-2, "%s: final residual differs by %.2e relative", name, resErr);
}

void CompareBoth(rte::Backend& cpu, rte::Backend& other, const char* name, const rte::Scene& scene)
{
  Compare(cpu, other, name, scene, rte::IterationAcceleration::Off);
  Compare(cpu, other, name, scene, rte::IterationAcceleration::Synthetic);
}

// A backend that reports little memory: the stages must refuse before allocating.
class SmallBackend : public rte::Backend
{
public:
  explicit SmallBackend(rte::Backend& inner)
    : Inner(inner)
  {
  }
  rte::BackendKind Kind() const override { return this->Inner.Kind(); }
  std::string Description() const override { return this->Inner.Description() + " (limited)"; }
  std::size_t AvailableMemory() const override { return 1000000; }
  rte::Status InitialApproximation(const rte::Problem& p, const std::vector<float>& m,
    const rte::InitialApproximationOptions& o, rte::InitialApproximationResult& r,
    const rte::ProgressFunction& f) override
  {
    return this->Inner.InitialApproximation(p, m, o, r, f);
  }
  rte::Status CreateIteration(const rte::Problem& p, const rte::RadianceField& s,
    const rte::RadianceField& i, rte::InScatterQuadrature q,
    std::unique_ptr<rte::IterationSession>& out) override
  {
    return this->Inner.CreateIteration(p, s, i, q, out);
  }
  rte::Status Render(const rte::Problem& p, const rte::RenderInputs& in, const RteCamera& c,
    rte::RenderImage& img, const rte::ProgressFunction& f) override
  {
    return this->Inner.Render(p, in, c, img, f);
  }

private:
  rte::Backend& Inner;
};
} // namespace

int main(int argc, char** argv)
{
  rte::BackendKind kind = rte::BackendKind::OpenCL;
  if (argc > 1 && !std::strcmp(argv[1], "CUDA"))
    kind = rte::BackendKind::CUDA;
  std::string note;
  std::unique_ptr<rte::Backend> other = rte::CreateBackend(kind, &note);
  if (!other || other->Kind() != kind)
  {
    return rtetest::BackendUnavailable(rte::BackendKindName(kind), note);
  }
  std::unique_ptr<rte::Backend> cpu = rte::CreateCpuBackend(0);
  RTE_REPORT("comparing %s with %s", other->Description().c_str(), cpu->Description().c_str());
  {
    // Auto takes a GPU; OpenCL on the host's CPU (PoCL) is passed over for the CPU backend
    std::string autoNote;
    std::unique_ptr<rte::Backend> chosen = rte::CreateBackend(rte::BackendKind::Auto, &autoNote);
    RTE_REPORT("Auto: %s", autoNote.c_str());
    RTE_CHECK(chosen != nullptr, "Auto gave no backend");
    if (chosen && other->OnHostCpu() && kind == rte::BackendKind::OpenCL)
    {
      RTE_CHECK(chosen->Kind() != rte::BackendKind::OpenCL || !chosen->OnHostCpu(),
                "Auto took OpenCL on the CPU: %s", autoNote.c_str());
    }
    if (chosen && !other->OnHostCpu())
    {
      RTE_CHECK(chosen->Kind() != rte::BackendKind::CPU, "Auto took the CPU although %s is there: %s",
                other->Description().c_str(), autoNote.c_str());
    }
  }

  rte::SceneOptions o;
  o.dims = { { 24, 24, 24 } };
  o.extinction = 0.3;
  o.albedo = 0.9;
  CompareBoth(*cpu, *other, "homogeneous g=0", rte::MakeScene(rte::SceneKind::HomogeneousCube, o));
  o.anisotropy = 0.8;
  CompareBoth(*cpu, *other, "homogeneous g=0.8", rte::MakeScene(rte::SceneKind::HomogeneousCube, o));
  rte::SceneOptions c;
  c.dims = { { 32, 28, 20 } };
  rte::Scene cloud = rte::MakeScene(rte::SceneKind::Cloud, c);
  CompareBoth(*cpu, *other, "heterogeneous cloud", cloud);
  rte::PointLight l2, l3;
  l2.position = { { 20.0, 14.0, 10.0 } };
  l2.power = 300.0;
  l3.position = { { 5.5, 20.2, 30.0 } }; // above the volume
  l3.power = 800.0;
  cloud.lights.push_back(l2);
  cloud.lights.push_back(l3);
  CompareBoth(*cpu, *other, "cloud, three lights", cloud);

  // MeanRadiance on the device against the default (the whole field downloaded, summed on the
  // host): the same bits, after a few sweeps of the cloud
  {
    rte::Problem problem;
    RTE_CHECK(rte::MakeProblem(cloud, rte::Slab(), problem).Ok(), "MakeProblem");
    rte::InitialApproximationResult init;
    rte::Status ist = rte::RunInitialApproximation(*other, problem, rte::BuildMarchField(problem),
                                                   rte::InitialApproximationOptions(), init);
    std::unique_ptr<rte::IterationSession> session;
    if (ist)
      ist = other->CreateIteration(problem, init.source, init.mediaRadiance,
                                   rte::IterationOptions().quadrature, session);
    if (ist)
      ist = session->Iterate(5, nullptr);
    std::vector<float> device, host;
    rte::Status a = ist, b = ist;
    if (ist)
    {
      a = session->MeanRadiance(device);
      b = session->rte::IterationSession::MeanRadiance(host);
    }
    const bool equal = a.Ok() && b.Ok() && device.size() == problem.StoredPoints() &&
      device.size() == host.size() && std::memcmp(device.data(), host.data(), host.size() * sizeof(float)) == 0;
    RTE_REPORT("MeanRadiance on the device: %zu values, the same bits as the default: %d", device.size(),
               equal ? 1 : 0);
    RTE_CHECK(equal, "MeanRadiance on the device differs from the default (%s / %s / %s)",
              ist.message.c_str(), a.message.c_str(), b.message.c_str());

    // The per-decade sums (the session's, on the device where the backend has them) against
    // the host's sums of the means read back by the default MeanRadiance: a snapshot, 3 sweeps, a
    // measurement; the bins the test reads and the per-decade residual within 1e-10
    const std::size_t n = problem.StoredPoints();
    rte::DecadeSums dev, ref, none;
    std::vector<float> meanBefore, meanAfter;
    rte::Status c = ist;
    if (c)
      c = session->AccumulateDecadeSums(0, n, false, none);
    if (c)
      c = session->rte::IterationSession::MeanRadiance(meanBefore);
    if (c)
      c = session->Iterate(3, nullptr);
    if (c)
      c = session->AccumulateDecadeSums(0, n, true, dev);
    if (c)
      c = session->rte::IterationSession::MeanRadiance(meanAfter);
    if (c && meanBefore.size() == n && meanAfter.size() == n)
      rte::AccumulateDecades(meanBefore.data(), meanAfter.data(), 0, n, ref);
    RTE_CHECK(c.Ok(), "the per-decade sums failed: %s", c.message.c_str());
    int top = rte::DecadeSums::kBins - 1;
    while (top >= 0 && !(ref.magnitude[top] > 0.0))
      --top;
    // the same per-point values in double, added in another order: ~1e-13 apart
    auto rel = [](double a, double b) { return std::fabs(a - b) / std::max(std::fabs(b), 1e-300); };
    double worst = 0.0;
    for (int bin = top; bin >= 0 && bin > top - rte::kStoppingDecades; --bin)
      worst = std::max(worst, std::max(rel(dev.change[bin], ref.change[bin]), rel(dev.magnitude[bin], ref.magnitude[bin])));
    const double rDev = rte::DecadeResidual(dev, rte::kStoppingDecades, 3);
    const double rRef = rte::DecadeResidual(ref, rte::kStoppingDecades, 3);
    const double rErr = std::fabs(rDev - rRef) / std::max(rRef, 1e-300);
    RTE_REPORT("per-decade sums of the session vs the default: top bin 1e%d, largest relative difference "
               "over its %d bins %.2e, residual %.6e vs %.6e (tolerance 1e-10)", top + rte::DecadeSums::kLowestExponent,
               rte::kStoppingDecades, worst, rDev, rRef);
    RTE_CHECK(top >= 0 && rRef > 0.0, "the cloud has no media radiance to bin");
    RTE_CHECK(worst <= 1e-10 && rErr <= 1e-10, "the session's per-decade sums differ from the default: %.3e, "
              "residual %.3e", worst, rErr);
  }

  // The diffusion solve on the backend's device (Backend::SolveDiffusionSystem; the host's
  // elsewhere) against the host's: the same system, the fluence within 1e-5 (relative L2; both
  // solves stop at a relative residual of 1e-7, in another order of sums)
  {
    rte::Problem problem;
    RTE_CHECK(rte::MakeProblem(cloud, rte::Slab(), problem).Ok(), "MakeProblem");
    rte::InitialApproximationResult init;
    rte::Status ist = rte::RunInitialApproximation(*cpu, problem, rte::BuildMarchField(problem),
                                                   rte::InitialApproximationOptions(), init);
    std::vector<double> source(init.scatteredPower.begin(), init.scatteredPower.end());
    rte::DiffusionResult host, device;
    if (ist)
      ist = rte::SolveDiffusion(problem, source, rte::DiffusionOptions(), host);
    rte::Status dst = ist;
    if (ist)
      dst = rte::SolveDiffusion(problem, source, rte::DiffusionOptions(), device, rte::ProgressFunction(), other.get());
    const double err = dst ? RelativeL2(device.fluence, host.fluence) : 1.0;
    RTE_REPORT("diffusion solve on %s: %d CG iterations (host %d), relative residual %.2e, fluence vs the host's "
               "%.2e (tolerance 1e-5)%s%s", device.solvedOn.c_str(), device.iterations, host.iterations,
               device.residual, err, device.deviceNote.empty() ? "" : "; ", device.deviceNote.c_str());
    RTE_CHECK(ist.Ok() && dst.Ok(), "the diffusion solves failed: %s / %s", ist.message.c_str(), dst.message.c_str());
    RTE_CHECK(err <= 1e-5, "the diffusion solve on %s differs from the host's by %.3e", device.solvedOn.c_str(), err);
    if (other->Kind() == rte::BackendKind::CUDA)
      RTE_CHECK(device.solvedOn == other->Description(), "CUDA has a device-side diffusion solve, but it ran on %s (%s)",
                device.solvedOn.c_str(), device.deviceNote.c_str());
    else
      RTE_CHECK(device.solvedOn == "host" && !device.deviceNote.empty(),
                "without a device-side solve the host solves it and the note says why (%s, %s)",
                device.solvedOn.c_str(), device.deviceNote.c_str());
  }

  // The collided source's face fluxes on the backend's device (Backend::CollidedFaceFluxes; the
  // host's elsewhere) against the host's: every cell's collided power within 1e-10 (relative L2;
  // the same double-precision formulas, the device's atan, exp and fused multiply-adds), the
  // escaped power within 1e-10 relative, for the cloud's three lights
  {
    rte::Problem problem;
    RTE_CHECK(rte::MakeProblem(cloud, rte::Slab(), problem).Ok(), "MakeProblem");
    rte::InitialApproximationResult init;
    const rte::Status ist = rte::RunInitialApproximation(*cpu, problem, rte::BuildMarchField(problem),
                                                         rte::InitialApproximationOptions(), init);
    RTE_CHECK(ist.Ok(), "InitialApproximation: %s", ist.message.c_str());
    double worst = 0.0, worstEscaped = 0.0;
    bool allOnDevice = true;
    for (int l = 0; ist && l < static_cast<int>(problem.lights.size()); ++l)
    {
      const rte::CollidedResult host = rte::CollidedPower(problem, init.opticalDepth, l);
      const rte::CollidedResult dev = rte::CollidedPower(problem, init.opticalDepth, l, other.get());
      allOnDevice = allOnDevice && dev.facesOnDevice;
      worst = std::max(worst, RelativeL2(dev.power, host.power));
      worstEscaped = std::max(worstEscaped, std::fabs(dev.escaped - host.escaped) / std::max(host.escaped, 1e-300));
    }
    RTE_REPORT("collided power with the face fluxes on %s: largest relative L2 against the host's %.2e, escaped "
               "power %.2e (tolerance 1e-10)", allOnDevice ? other->Description().c_str() : "the host",
               worst, worstEscaped);
    RTE_CHECK(worst <= 1e-10 && worstEscaped <= 1e-10, "the device's face fluxes differ from the host's: %.3e / %.3e",
              worst, worstEscaped);
    RTE_CHECK(allOnDevice == (other->Kind() == rte::BackendKind::CUDA),
              "the face fluxes ran on the device: %d (CUDA has them, the others not)", allOnDevice ? 1 : 0);
  }

  // memory check: refused with both numbers
  SmallBackend small(*other);
  rte::SceneOptions big;
  big.dims = { { 64, 64, 64 } };
  rte::PipelineResult res;
  rte::PipelineOptions po;
  rte::Status st = rte::RunPipeline(small, rte::MakeScene(rte::SceneKind::HomogeneousCube, big), po, res);
  RTE_CHECK(st.code == rte::ErrorCode::OutOfMemory, "a too-large run must be refused (got: %s)",
            st.message.c_str());
  RTE_CHECK(st.message.find("1000000") != std::string::npos && st.message.find("needs") != std::string::npos,
            "the refusal names what is needed and what is available: %s", st.message.c_str());
  RTE_REPORT("memory check: %s", st.message.c_str());
  return RTE_TEST_RESULT();
}
