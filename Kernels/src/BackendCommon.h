// Host-side pieces shared by the backends (not installed): the kernel parameter block and the
// checks every backend makes before it allocates.
#pragma once

#include "rte/Acceleration.h"
#include "rte/Backend.h"
#include "rte/Physics.h"
#include "rte/Problem.h"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace rte
{

// The order in which the points of the whole grid get their propagated optical depths from one
// light (OpticalDepthMethod Propagated, rtePropagatePointAt): shells of distance from the light
// of width (RTE_PROPAGATE_BACK - 1) cell diagonals, each point stepping back RTE_PROPAGATE_BACK
// diagonals, so that a shell reads only earlier shells' points and runs in parallel.
// order[start[s] .. start[s + 1]) are the points of shell s (storage indices of the whole grid).
struct PropagationOrder
{
  RteVolume whole{};
  float back = 0.0f;   // the step back (solver units)
  float spread = RTE_PROPAGATE_SPREAD;
  std::vector<std::uint32_t> order;
  std::vector<std::size_t> start;
};
// Fills `out` for light `light` of `problem`'s whole grid (at most 2^32 - 1 points, which
// RunInitialApproximation checks). Throws std::bad_alloc when the host is out of memory.
void MakePropagationOrder(const Problem& problem, const RteLight& light, PropagationOrder& out);

// The propagation's host loop, the same for every backend: for each light, its order
// (MakePropagationOrder), then `order(l, po)` (a GPU backend uploads it), then `shell(l, po,
// first, count)` for each non-empty shell in order (the backend runs
// rtePropagatePointAt on order[first .. first + count)), with `wait()` before progress is
// reported (every 1/20 of a light's shells, in [0, 0.8] of the stage) and before the next
// light's order. Returns the first failure, OutOfMemory when the order cannot be allocated, or
// Aborted when progress asks to stop.
Status RunPropagation(const Problem& problem, const ProgressFunction& progress,
                      const std::function<Status(int, const PropagationOrder&)>& order,
                      const std::function<Status(int, const PropagationOrder&, std::size_t,
                                                 std::size_t)>& shell,
                      const std::function<Status()>& wait);

// RteParams.inScatterRule (RTE_INSCATTER_*) for a quadrature.
int InScatterRule(InScatterQuadrature quadrature);

// The scalars of Physics.h's per-point bodies for a problem (inScatterRule: RTE_INSCATTER_*).
RteParams MakeParams(const Problem& problem, int inScatterRule, bool diffusionGuess,
                     float marchStep);

// Refuse a run that needs more memory than the device has, naming both numbers. The environment
// variable RTE_MAX_MEMORY (a positive number of bytes, e.g. 8e9) caps what is assumed available;
// a value that is not one is an error that names it.
Status CheckMemory(const Backend& backend, const char* stage, std::size_t needed);

// The same against the host's available memory (/proc/meminfo MemAvailable), for what the
// stages keep on the host whatever the backend (the synthetic acceleration's operator).
Status CheckHostMemory(const char* what, std::size_t needed);

// The host's available memory in bytes (MemAvailable; 1 TiB if it cannot be read).
std::size_t HostAvailableMemory();

// The same with one buffer against the device's largest single allocation (OpenCL).
Status CheckAllocation(const Backend& backend, const char* what, std::size_t bytes,
                       std::size_t maxAllocation);

// Human-readable byte counts ("2.50 GB").
std::string FormatBytes(std::size_t bytes);

// The buffers of the synthetic correction solved on a GPU (CudaSynthetic, OpenCLSynthetic derive
// from this): one list of what SyntheticOperator holds, for every device backend. `Buffer` is the
// backend's buffer; alloc(Buffer&, bytes, host data or nullptr, what) -> Status allocates it and
// copies the host data when given (0 bytes: a valid buffer, nothing copied).
template <class Buffer>
struct SyntheticBuffers
{
  static constexpr int kGridVectors = 9; // X B R Change Residual Z Direction ADirection Solution
  struct Level
  {
    std::size_t n = 0;
    Buffer RowStart, Col, Cond, Diag, MemberStart, Members, ParentAggregate;
    Buffer V[3]; // X B R
  };
  Buffer G, Diag, Active, Before, Inverse, Partials;
  Buffer Grid[kGridVectors];
  std::vector<std::unique_ptr<Level>> Levels;

  std::size_t N(int level) const { return this->Levels[level]->n; }

  // every array of `op` (for a radiance of `points` points) and `partials` floats of the dot
  // products' partial sums
  template <class Alloc>
  Status Allocate(const SyntheticOperator& op, std::size_t points, std::size_t partials, Alloc alloc)
  {
    const std::size_t n = static_cast<std::size_t>(op.stencil.n);
    if (n != points)
      return Status::Error(ErrorCode::InvalidState, "the synthetic operator does not match the radiance");
    const std::size_t f = sizeof(float), i = sizeof(int);
    this->Levels.clear();
    for (std::size_t l = 0; l <= op.levels.size(); ++l)
      this->Levels.emplace_back(new Level);
    this->Levels[0]->n = n;
    Status st = alloc(this->G, op.G.size() * f, op.G.data(), "the acceleration's conductances");
    if (st) st = alloc(this->Diag, n * f, op.diag.data(), "the acceleration's diagonal");
    if (st) st = alloc(this->Active, n * i, op.active.data(), "the acceleration's points");
    if (st) st = alloc(this->Before, n * f, nullptr, "the acceleration's mean radiance");
    for (int v = 0; st && v < kGridVectors; ++v)
      st = alloc(this->Grid[v], n * f, nullptr, "the acceleration's vectors");
    const char* coarse = "the acceleration's coarse levels";
    for (std::size_t l = 1; st && l < this->Levels.size(); ++l)
    {
      const SyntheticOperator::Coarse& c = op.levels[l - 1];
      Level& L = *this->Levels[l];
      L.n = c.n;
      st = alloc(L.RowStart, c.rowStart.size() * i, c.rowStart.data(), coarse);
      if (st) st = alloc(L.Col, c.col.size() * i, c.col.data(), coarse);
      if (st) st = alloc(L.Cond, c.cond.size() * f, c.cond.data(), coarse);
      if (st) st = alloc(L.Diag, c.n * f, c.diag.data(), coarse);
      if (st) st = alloc(L.MemberStart, c.memberStart.size() * i, c.memberStart.data(), coarse);
      if (st) st = alloc(L.Members, c.members.size() * i, c.members.data(), coarse);
      if (st) st = alloc(L.ParentAggregate, c.parentAggregate.size() * i, c.parentAggregate.data(), coarse);
      for (int v = 0; st && v < 3; ++v)
        st = alloc(L.V[v], c.n * f, nullptr, "the acceleration's coarse vectors");
    }
    if (st && !op.coarsestInverse.empty())
      st = alloc(this->Inverse, op.coarsestInverse.size() * f, op.coarsestInverse.data(),
        "the acceleration's coarsest inverse");
    if (st)
      st = alloc(this->Partials, partials * f, nullptr, "the acceleration's dot products");
    return st;
  }
};

} // namespace rte
