#include "ThreadPool.h"

#include <cstdlib>

#ifdef RTE_THREADS_OPENMP
#include <omp.h>
#endif

namespace rte
{

int ThreadPool::DefaultThreads(int requested)
{
  if (requested > 0)
    return requested;
  if (const char* env = std::getenv("RTE_NUM_THREADS"))
  {
    const int n = std::atoi(env);
    if (n > 0)
      return n;
  }
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

namespace
{
// every chunk on the calling thread, in order (one thread, or a single chunk)
void RunSerially(std::size_t n, std::size_t grain,
                 const std::function<void(std::size_t, std::size_t, int)>& fn)
{
  for (std::size_t b = 0; b < n; b += grain)
  {
    fn(b, b + grain < n ? b + grain : n, 0);
  }
}
} // namespace

#ifdef RTE_THREADS_OPENMP

ThreadPool::ThreadPool(int threads)
  : Threads(threads > 1 ? threads : 1)
{
}

ThreadPool::~ThreadPool() = default;

void ThreadPool::RunChunks(int) {}
void ThreadPool::WorkerLoop(int) {}

void ThreadPool::RunParallel(std::size_t n, std::size_t grain,
                             const std::function<void(std::size_t, std::size_t, int)>& fn)
{
  const long long chunks = static_cast<long long>((n + grain - 1) / grain);
  std::exception_ptr error;
  std::atomic<bool> stop{ false };
#pragma omp parallel for schedule(dynamic, 1) num_threads(this->Threads)
  for (long long c = 0; c < chunks; ++c)
  {
    if (stop.load(std::memory_order_relaxed))
    {
      continue;
    }
    const std::size_t begin = static_cast<std::size_t>(c) * grain;
    const std::size_t end = begin + grain < n ? begin + grain : n;
    try
    {
      fn(begin, end, omp_get_thread_num());
    }
    catch (...)
    {
#pragma omp critical(rte_thread_pool_error)
      {
        if (!error)
        {
          error = std::current_exception();
        }
      }
      stop.store(true);
    }
  }
  if (error)
  {
    std::rethrow_exception(error);
  }
}

#else

ThreadPool::ThreadPool(int threads)
  : Threads(threads > 1 ? threads : 1)
{
  for (int t = 1; t < threads; ++t)
  {
    this->Workers.emplace_back([this, t] { this->WorkerLoop(t); });
  }
}

ThreadPool::~ThreadPool()
{
  {
    std::lock_guard<std::mutex> lock(this->Mutex);
    this->Stop = true;
  }
  this->Wake.notify_all();
  for (std::thread& t : this->Workers)
  {
    t.join();
  }
}

void ThreadPool::RunChunks(int worker)
{
  const std::size_t chunks = (this->Count + this->Grain - 1) / this->Grain;
  for (;;)
  {
    std::size_t c = this->NextChunk.fetch_add(1);
    if (c >= chunks)
    {
      break;
    }
    std::size_t begin = c * this->Grain;
    std::size_t end = begin + this->Grain < this->Count ? begin + this->Grain : this->Count;
    try
    {
      (*this->Task)(begin, end, worker);
    }
    catch (...)
    {
      // the first exception wins; no further chunks are handed out, and ParallelFor rethrows
      // it on the calling thread once every thread has stopped
      std::lock_guard<std::mutex> lock(this->Mutex);
      if (!this->Error)
      {
        this->Error = std::current_exception();
      }
      this->NextChunk.store(chunks);
      break;
    }
  }
}

void ThreadPool::WorkerLoop(int worker)
{
  std::size_t seen = 0;
  for (;;)
  {
    {
      std::unique_lock<std::mutex> lock(this->Mutex);
      this->Wake.wait(lock, [&] { return this->Stop || this->Generation != seen; });
      if (this->Stop)
      {
        return;
      }
      seen = this->Generation;
    }
    this->RunChunks(worker);
    {
      std::lock_guard<std::mutex> lock(this->Mutex);
      if (--this->Active == 0)
      {
        this->Done.notify_all();
      }
    }
  }
}

void ThreadPool::RunParallel(std::size_t n, std::size_t grain,
                             const std::function<void(std::size_t, std::size_t, int)>& fn)
{
  {
    std::lock_guard<std::mutex> lock(this->Mutex);
    this->Error = nullptr;
    this->Task = &fn;
    this->Count = n;
    this->Grain = grain;
    this->NextChunk.store(0);
    this->Active = static_cast<int>(this->Workers.size());
    ++this->Generation;
  }
  this->Wake.notify_all();
  this->RunChunks(0);
  std::unique_lock<std::mutex> lock(this->Mutex);
  this->Done.wait(lock, [&] { return this->Active == 0; });
  this->Task = nullptr;
  if (this->Error)
  {
    std::exception_ptr error = this->Error;
    this->Error = nullptr;
    lock.unlock();
    std::rethrow_exception(error);
  }
}

#endif

void ThreadPool::ParallelFor(std::size_t n, std::size_t grain,
                             const std::function<void(std::size_t, std::size_t, int)>& fn)
{
  if (n == 0)
  {
    return;
  }
  if (grain == 0)
  {
    grain = 1;
  }
  if (this->Threads == 1 || n <= grain)
  {
    RunSerially(n, grain, fn);
    return;
  }
  this->RunParallel(n, grain, fn);
}

} // namespace rte
