#include "rte/Slabs.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace rte
{
namespace
{
using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0)
{
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// State shared by the communicators of one process: a reusable barrier and one mailbox per rank.
struct Shared
{
  explicit Shared(int n)
    : size(n)
    , values(n)
    , toLower(n, nullptr)
    , toUpper(n, nullptr)
  {
  }
  void Barrier()
  {
    std::unique_lock<std::mutex> lock(mutex);
    const long long generation = this->generation;
    if (++arrived == size)
    {
      arrived = 0;
      ++this->generation;
      cv.notify_all();
      return;
    }
    cv.wait(lock, [&] { return this->generation != generation; });
  }
  const int size;
  std::mutex mutex;
  std::condition_variable cv;
  int arrived = 0;
  long long generation = 0;
  std::vector<std::vector<double>> values;
  std::vector<const std::vector<float>*> toLower, toUpper;
};

class ThreadCommunicator final : public Communicator
{
public:
  ThreadCommunicator(std::shared_ptr<Shared> shared, int rank)
    : S(std::move(shared))
    , R(rank)
  {
  }
  int Rank() const override { return this->R; }
  int Size() const override { return this->S->size; }
  bool AllReduceSum(double* values, int count) override
  {
    this->S->values[this->R].assign(values, values + count);
    this->S->Barrier();
    for (int i = 0; i < count; ++i)
    {
      double sum = 0.0;
      for (int r = 0; r < this->S->size; ++r) // rank order: the same sum on every rank
      {
        sum += this->S->values[r][i];
      }
      values[i] = sum;
    }
    this->S->Barrier(); // nobody overwrites a mailbox before everyone has read it
    return true;
  }
  bool AllAgree(bool ok) override
  {
    double v = ok ? 0.0 : 1.0;
    this->AllReduceSum(&v, 1);
    return v == 0.0;
  }
  bool ExchangeLayers(const std::vector<float>& toLower, const std::vector<float>& toUpper,
                      std::vector<float>& fromLower, std::vector<float>& fromUpper, bool hasLower,
                      bool hasUpper) override
  {
    this->S->toLower[this->R] = hasLower ? &toLower : nullptr;
    this->S->toUpper[this->R] = hasUpper ? &toUpper : nullptr;
    this->S->Barrier();
    bool ok = true;
    if (hasLower)
    {
      const std::vector<float>* theirs = this->S->toUpper[this->R - 1];
      ok = ok && theirs != nullptr;
      if (theirs)
        fromLower = *theirs;
    }
    if (hasUpper)
    {
      const std::vector<float>* theirs = this->S->toLower[this->R + 1];
      ok = ok && theirs != nullptr;
      if (theirs)
        fromUpper = *theirs;
    }
    this->S->Barrier();
    return ok;
  }

private:
  std::shared_ptr<Shared> S;
  int R;
};

// Run fn(slab) on one thread per slab and wait for all.
template <typename F>
void OnEverySlab(int slabs, F fn)
{
  std::vector<std::thread> threads;
  threads.reserve(slabs);
  for (int s = 0; s < slabs; ++s)
  {
    threads.emplace_back([&fn, s] { fn(s); });
  }
  for (std::thread& t : threads)
  {
    t.join();
  }
}

Status FirstFailure(const std::vector<Status>& statuses)
{
  for (std::size_t s = 0; s < statuses.size(); ++s)
  {
    if (!statuses[s] && statuses[s].code != ErrorCode::CommunicationError)
    {
      return Status::Error(statuses[s].code, "slab " + std::to_string(s) + ": " +
          statuses[s].message);
    }
  }
  for (std::size_t s = 0; s < statuses.size(); ++s)
  {
    if (!statuses[s])
    {
      return Status::Error(statuses[s].code, "slab " + std::to_string(s) + ": " +
          statuses[s].message);
    }
  }
  return Status::Success();
}

// Copy the owned layers of a per-stored-point field into the whole grid.
void Scatter(const Problem& p, const std::vector<float>& local, double scale,
             std::vector<float>& global)
{
  const std::size_t layer = p.LayerPoints();
  const RteLattice& lat = p.lattice;
  for (int k = lat.kBegin; k < lat.kEnd; ++k)
  {
    const std::size_t from = static_cast<std::size_t>(k) * layer;
    const std::size_t to = static_cast<std::size_t>(lat.kGlobal + k) * layer;
    for (std::size_t i = 0; i < layer; ++i)
    {
      global[to + i] = static_cast<float>(local[from + i] * scale);
    }
  }
}
} // namespace

std::vector<std::unique_ptr<Communicator>> CreateThreadCommunicators(int size)
{
  std::vector<std::unique_ptr<Communicator>> comms;
  auto shared = std::make_shared<Shared>(std::max(size, 1));
  for (int r = 0; r < size; ++r)
  {
    comms.push_back(std::unique_ptr<Communicator>(new ThreadCommunicator(shared, r)));
  }
  return comms;
}

Slab SlabOf(int rank, int size, int layers)
{
  const int base = layers / size, extra = layers % size;
  Slab s;
  s.zBegin = std::min(layers, rank * base + std::min(rank, extra));
  s.zEnd = std::min(layers, s.zBegin + base + (rank < extra ? 1 : 0));
  return s;
}

namespace
{
// the field the lights are ray marched through, for the whole grid (what the distributed
// filters gather from all ranks)
Status WholeMarchField(const Scene& scene, std::vector<float>& march)
{
  Problem whole;
  const Status st = MakeProblem(scene, Slab(), whole);
  if (st)
    march = BuildMarchField(whole);
  return st;
}

// slab s's backend: the one asked for (CUDA spread over the GPUs when asked), or a failure
// naming why it is not available
Status CreateSlabBackend(const SlabRunOptions& opt, int s, int threads, SlabState& state)
{
  std::string note;
  if (opt.backend == BackendKind::CPU)
    state.backend = CreateCpuBackend(threads);
  else if (opt.backend == BackendKind::CUDA && opt.spreadOverGpus && CudaDeviceCount() > 0)
    state.backend = CreateCudaBackendOn(s % CudaDeviceCount(), &note);
  else
    state.backend = CreateBackend(opt.backend, &note, threads);
  if (!state.backend || state.backend->Kind() != opt.backend)
    return Status::Error(ErrorCode::BackendUnavailable,
      std::string("backend ") + BackendKindName(opt.backend) + " is not available: " + note);
  return Status::Success();
}

// On several slabs: near-light scattering sums the near cells' power over the slabs, and the
// diffusion guess needs the whole grid, so every slab takes part (rte::ApplyNearLightScattering,
// ApplyMediaGuess)
Status FinishInitialApproximationTogether(const SlabRunOptions& opt, const std::vector<float>& march,
                                          std::vector<SlabState>& states, SlabRunResult& result)
{
  const int n = static_cast<int>(states.size());
  std::vector<Status> statuses(n);
  std::vector<std::unique_ptr<Communicator>> comms = CreateThreadCommunicators(n);
  OnEverySlab(n, [&](int s) {
    const Clock::time_point t0 = Clock::now();
    statuses[s] = ApplyNearLightScattering(*states[s].backend, states[s].problem, march,
                                           opt.pipeline.initial, states[s].initial, comms[s].get());
    result.slabs[s].initialSeconds += Since(t0);
  });
  Status st = FirstFailure(statuses);
  if (!st)
    return st;
  OnEverySlab(n, [&](int s) {
    const Clock::time_point t0 = Clock::now();
    // on the slab's GPU where its backend has one, as RunInitialApproximation does on one slab
    Backend& b = *states[s].backend;
    statuses[s] = ApplyMediaGuess(states[s].problem, opt.pipeline.initial, states[s].initial,
                                  comms[s].get(), b.Kind() == BackendKind::CPU ? nullptr : &b);
    result.slabs[s].initialSeconds += Since(t0);
  });
  return FirstFailure(statuses);
}
} // namespace

Status PrepareSlabs(const Scene& scene, const SlabRunOptions& opt, std::vector<SlabState>& states,
                    SlabRunResult& result)
{
  result = SlabRunResult();
  if (opt.slabs < 1)
  {
    return Status::Error(ErrorCode::InvalidProperty,
      "the number of slabs is " + std::to_string(opt.slabs) + ": it must be >= 1");
  }
  Status st = ValidateScene(scene);
  if (!st)
  {
    return st;
  }
  const int n = opt.slabs;
  states.clear();
  states.resize(n);
  result.slabs.resize(n);
  result.backendDescriptions.resize(n);

  const Clock::time_point tm = Clock::now();
  std::vector<float> march;
  st = WholeMarchField(scene, march);
  if (!st)
  {
    return st;
  }
  result.marchFieldSeconds = Since(tm);

  int threads = opt.cpuThreadsPerSlab;
  if (threads <= 0)
  {
    threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / n);
  }
  std::vector<Status> statuses(n);
  OnEverySlab(n, [&](int s) {
    SlabState& state = states[s];
    const Clock::time_point t0 = Clock::now();
    Status& out = statuses[s];
    out = MakeProblem(scene, SlabOf(s, n, scene.grid.dims[2]), state.problem);
    if (out)
      out = CreateSlabBackend(opt, s, threads, state);
    if (!out)
      return;
    result.backendDescriptions[s] = state.backend->Description();
    out = RunInitialApproximation(*state.backend, state.problem, march, opt.pipeline.initial,
      state.initial);
    result.slabs[s].initialSeconds = Since(t0);
  });
  st = FirstFailure(statuses);
  if (st && n > 1)
  {
    st = FinishInitialApproximationTogether(opt, march, states, result);
  }
  if (!st)
  {
    return st;
  }
  const std::size_t total = scene.grid.PointCount();
  result.directFluence.assign(total, 0.0f);
  for (const SlabState& s : states)
  {
    Scatter(s.problem, s.initial.directFluence, s.problem.FluenceScale(), result.directFluence);
  }
  return Status::Success();
}

Status IterateSlabs(std::vector<SlabState>& states, const IterationOptions& options,
                    SlabRunResult& result)
{
  const int n = static_cast<int>(states.size());
  if (n < 1)
  {
    return Status::Error(ErrorCode::InvalidState, "IterateSlabs: no slabs prepared");
  }
  std::vector<std::unique_ptr<Communicator>> comms = CreateThreadCommunicators(n);
  std::vector<Status> statuses(n);
  std::vector<IterationReport> reports(n);
  std::vector<RadianceField> radiance(n);
  result.slabs.resize(n);
  OnEverySlab(n, [&](int s) {
    SlabState& state = states[s];
    radiance[s] = state.initial.mediaRadiance;
    statuses[s] = RunFCCIteration(*state.backend, state.problem, state.initial.source,
      radiance[s], options, reports[s], n > 1 ? comms[s].get() : nullptr);
    result.slabs[s].iterationSeconds = reports[s].seconds;
    result.slabs[s].communicationSeconds = reports[s].communicationSeconds;
  });
  result.slabStatuses = statuses;
  result.slabReports = reports;
  Status st = FirstFailure(statuses);
  if (!st)
  {
    return st;
  }
  result.report = reports[0];
  const std::size_t total = states[0].problem.grid.PointCount();
  result.mediaFluence.assign(total, 0.0f);
  for (int s = 0; s < n; ++s)
  {
    const Problem& p = states[s].problem;
    Scatter(p, OutputMediaFluence(p, radiance[s], reports[s].iterations, &states[s].initial.diffusionFluence,
                                  &states[s].initial.nearLightFluence, options.quadrature),
            p.FluenceScale(), result.mediaFluence);
  }
  return Status::Success();
}

Status RunSlabs(const Scene& scene, const SlabRunOptions& opt, SlabRunResult& result)
{
  std::vector<SlabState> states;
  Status st = PrepareSlabs(scene, opt, states, result);
  if (!st)
  {
    return st;
  }
  return IterateSlabs(states, opt.pipeline.iteration, result);
}

} // namespace rte
