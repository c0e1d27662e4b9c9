#include "BackendCommon.h"
#include "rte/Acceleration.h"
#include "rte/Stages.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <cstdio>
#include <cstdlib>

namespace rte
{

void MakePropagationOrder(const Problem& problem, const RteLight& light, PropagationOrder& out)
{
  const RteLattice& lat = problem.lattice;
  out.whole = rteWholeVolume(lat);
  const std::size_t layer = static_cast<std::size_t>(lat.nx) * lat.ny;
  const std::size_t points = layer * static_cast<std::size_t>(lat.nzGlobal);
  const double diagonal = std::sqrt(double(lat.sx) * lat.sx + double(lat.sy) * lat.sy +
                                    double(lat.sz) * lat.sz);
  const double width = (RTE_PROPAGATE_BACK - 1.0) * diagonal;
  // back >= diagonal + width (the 8 points around the point stepped back to lie in earlier
  // shells), with a margin for the float arithmetic of the step back
  out.back = static_cast<float>(1.001 * (diagonal + width));
  out.spread = RTE_PROPAGATE_SPREAD;
  auto shellOf = [&](std::size_t q) {
    const std::size_t k = q / layer, r = q - k * layer, j = r / lat.nx, i = r - j * lat.nx;
    const double dx = double(static_cast<float>(i) * lat.sx) - light.x;
    const double dy = double(static_cast<float>(j) * lat.sy) - light.y;
    const double dz = double(static_cast<float>(k) * lat.sz) - light.z;
    return static_cast<std::size_t>(std::sqrt(dx * dx + dy * dy + dz * dz) / width);
  };
  // a counting sort of the points by shell
  std::size_t lo = std::numeric_limits<std::size_t>::max(), hi = 0;
  for (std::size_t q = 0; q < points; ++q)
  {
    const std::size_t s = shellOf(q);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  out.start.assign(hi - lo + 2, 0);
  for (std::size_t q = 0; q < points; ++q)
    ++out.start[shellOf(q) - lo + 1];
  for (std::size_t s = 1; s < out.start.size(); ++s)
    out.start[s] += out.start[s - 1];
  out.order.resize(points);
  std::vector<std::size_t> fill(out.start.begin(), out.start.end() - 1);
  for (std::size_t q = 0; q < points; ++q)
    out.order[fill[shellOf(q) - lo]++] = static_cast<std::uint32_t>(q);
}

Status RunPropagation(const Problem& problem, const ProgressFunction& progress,
                      const std::function<Status(int, const PropagationOrder&)>& order,
                      const std::function<Status(int, const PropagationOrder&, std::size_t,
                                                 std::size_t)>& shell,
                      const std::function<Status()>& wait)
{
  const int numLights = static_cast<int>(problem.lights.size());
  PropagationOrder po;
  for (int l = 0; l < numLights; ++l)
  {
    Status st = wait(); // the previous light's shells read the order about to be replaced
    if (!st)
      return st;
    try
    {
      MakePropagationOrder(problem, problem.lights[l], po);
    }
    catch (const std::bad_alloc&)
    {
      return Status::Error(ErrorCode::OutOfMemory, "InitialApproximation: could not allocate the propagation order on the host (out of memory)");
    }
    st = order(l, po);
    if (!st)
      return st;
    const std::size_t shells = po.start.size() - 1;
    const std::size_t report = std::max<std::size_t>(1, shells / 20);
    for (std::size_t s = 0; s < shells; ++s)
    {
      const std::size_t first = po.start[s], count = po.start[s + 1] - first;
      if (count > 0)
      {
        st = shell(l, po, first, count);
        if (!st)
          return st;
      }
      if (progress && (s + 1) % report == 0)
      {
        st = wait();
        if (!st)
          return st;
        if (!progress(0.8 * (l + static_cast<double>(s + 1) / shells) / numLights))
          return Status::Error(ErrorCode::Aborted, "InitialApproximation aborted");
      }
    }
  }
  return wait();
}

int InScatterRule(InScatterQuadrature quadrature)
{
  switch (quadrature)
  {
    case InScatterQuadrature::Upstream:
      return RTE_INSCATTER_UPSTREAM;
    case InScatterQuadrature::ThickStep:
      return RTE_INSCATTER_THICK;
    case InScatterQuadrature::Midpoint:
      break;
  }
  return RTE_INSCATTER_MIDPOINT;
}

RteParams MakeParams(const Problem& problem, int inScatterRule, bool diffusionGuess, float marchStep)
{
  RteParams prm;
  prm.lat = problem.lattice;
  prm.uniformAnisotropy = problem.uniformAnisotropy ? 1 : 0;
  prm.isotropic = problem.isotropic ? 1 : 0;
  prm.inScatterRule = inScatterRule;
  prm.numLights = static_cast<int>(problem.lights.size());
  prm.diffusionGuess = diffusionGuess ? 1 : 0;
  prm.marchStep = marchStep;
  prm.directOnly = 0;
  return prm;
}

std::string FormatBytes(std::size_t bytes)
{
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.2f GB (%zu bytes)", bytes / 1e9, bytes);
  return buf;
}

namespace
{
// RTE_MAX_MEMORY (bytes) caps what the solver may use, e.g. on a shared machine.
Status ApplyMemoryCap(std::size_t& have)
{
  const char* env = std::getenv("RTE_MAX_MEMORY");
  if (!env)
    return Status::Success();
  char* end = nullptr;
  const double limit = std::strtod(env, &end);
  while (end && (*end == ' ' || *end == '\t'))
    ++end;
  if (end == env || (end && *end != '\0') || !(limit >= 1.0) || !std::isfinite(limit))
  {
    return Status::Error(ErrorCode::InvalidProperty,
      std::string("the environment variable RTE_MAX_MEMORY is '") + env +
        "': it must be a positive number of bytes (e.g. 8e9), or unset");
  }
  if (limit < static_cast<double>(have))
    have = static_cast<std::size_t>(limit);
  return Status::Success();
}
} // namespace

std::size_t HostAvailableMemory()
{
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  std::size_t value = 0;
  std::string unit;
  while (meminfo >> key >> value >> unit)
  {
    if (key == "MemAvailable:")
    {
      return value * 1024;
    }
  }
  return static_cast<std::size_t>(1) << 40;
}

Status CheckMemory(const Backend& backend, const char* stage, std::size_t needed)
{
  std::size_t have = backend.AvailableMemory();
  Status st = ApplyMemoryCap(have);
  if (!st)
    return st;
  if (needed > have)
  {
    return Status::Error(ErrorCode::OutOfMemory,
      std::string(stage) + " needs " + FormatBytes(needed) + " but " + backend.Description() +
        " has " + FormatBytes(have) + " available");
  }
  return Status::Success();
}

std::size_t HostMemoryForInputs()
{
  std::size_t have = HostAvailableMemory();
  ApplyMemoryCap(have); // an invalid RTE_MAX_MEMORY is reported by the stages' own checks
  return have;
}

Status CheckHostMemory(const char* what, std::size_t needed)
{
  std::size_t have = HostAvailableMemory();
  Status st = ApplyMemoryCap(have);
  if (!st)
    return st;
  if (needed > have)
  {
    return Status::Error(ErrorCode::OutOfMemory,
      std::string(what) + " needs " + FormatBytes(needed) + " of host memory but " +
        FormatBytes(have) + " is available");
  }
  return Status::Success();
}

Status CheckAllocation(const Backend& backend, const char* what, std::size_t bytes,
                       std::size_t maxAllocation)
{
  if (maxAllocation > 0 && bytes > maxAllocation)
  {
    return Status::Error(ErrorCode::OutOfMemory,
      std::string(what) + " needs one buffer of " + FormatBytes(bytes) + " but " +
        backend.Description() + " allocates at most " + FormatBytes(maxAllocation) +
        " in one buffer");
  }
  return Status::Success();
}

Status IterationSession::MeanRadiance(std::vector<float>& mean)
{
  RadianceField field;
  Status st = this->Download(field);
  if (!st)
    return st;
  mean.assign(field.points, 0.0f);
  for (std::size_t p = 0; p < field.points; ++p)
  {
    float s = 0.0f;
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
      s += field.data[d * field.points + p];
    mean[p] = s * (1.0f / RTE_NUM_DIRS);
  }
  return Status::Success();
}

Status Backend::SolveDiffusionSystem(const DiffusionSystem&, std::vector<double>&, int&, double&)
{
  return Status::Error(ErrorCode::BackendUnavailable, this->Description() + " has no device-side diffusion solve");
}

Status Backend::CollidedFaceFluxes(const RteCollidedGeometry&, const std::vector<double>&, std::vector<double>*)
{
  return Status::Error(ErrorCode::BackendUnavailable, this->Description() + " computes no face fluxes on a device");
}

Status IterationSession::AccumulateDecadeSums(std::size_t begin, std::size_t end, bool measure,
                                              DecadeSums& sums)
{
  Status st = this->MeanRadiance(this->DecadeNow);
  if (!st)
    return st;
  if (this->DecadeNow.size() < end)
    return Status::Error(ErrorCode::BackendError, "MeanRadiance returned " +
      std::to_string(this->DecadeNow.size()) + " values for " + std::to_string(end) + " stored points");
  if (measure && this->DecadeSnapshot.size() == this->DecadeNow.size())
    AccumulateDecades(this->DecadeSnapshot.data(), this->DecadeNow.data(), begin, end, sums);
  else if (measure)
    return Status::Error(ErrorCode::InvalidState, "the per-decade sums were asked for before a snapshot");
  this->DecadeSnapshot.swap(this->DecadeNow); // (both kept: no new grid-sized buffer per check)
  return Status::Success();
}

Status IterationSession::AddIsotropic(const std::vector<float>& correction, bool nonNegative)
{
  std::vector<float> values;
  Status st = this->ReadLayer(0, values);
  if (!st)
    return st;
  const std::size_t layer = values.size() / RTE_NUM_DIRS;
  if (layer == 0 || correction.size() % layer != 0)
    return Status::Error(ErrorCode::InvalidState, "isotropic correction has the wrong size");
  const int layers = static_cast<int>(correction.size() / layer);
  for (int k = 0; k < layers; ++k)
  {
    if (k > 0 && !(st = this->ReadLayer(k, values)))
      return st;
    for (int d = 0; d < RTE_NUM_DIRS; ++d)
      for (std::size_t q = 0; q < layer; ++q)
        values[d * layer + q] =
          CorrectedRadiance(values[d * layer + q], correction[static_cast<std::size_t>(k) * layer + q],
            nonNegative);
    if (!(st = this->WriteLayer(k, values)))
      return st;
  }
  return Status::Success();
}

} // namespace rte
