// A small persistent thread pool for the CPU backend: ParallelFor over an index range, the
// calling thread taking part. Deterministic partition: chunk c always covers the same indices;
// which thread runs a chunk is not fixed (chunks are handed out as threads come free), so a
// reduction that must give the same bits every run sums per chunk and then in chunk order (the
// residual of CpuBackend's sweep does). Exception-safe: an exception thrown by a chunk (on any
// thread) stops the handing out of chunks and is rethrown by ParallelFor on the calling thread
// once every thread has finished its chunk; the pool stays usable.
// Built with RTE_THREADS_OPENMP (CMake RTE_THREADS=OpenMP, the default) the interface runs on an
// OpenMP team (schedule(dynamic, 1) over the same chunks, the same guarantees); RTE_THREADS=Pool
// builds the project's own pool of std::threads below. Measured the same speed on the 2-core VM
// (rte_bench, rte_accel_bench; BENCHMARKS.md).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace rte
{

class ThreadPool
{
public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int Size() const { return this->Threads; }

  // The thread count of a pool asked for `requested` threads: that many when > 0, else
  // RTE_NUM_THREADS when set to a positive number, else the hardware's threads (at least 1).
  static int DefaultThreads(int requested);

  // Calls fn(begin, end, worker) for chunks of [0, n) of at most `grain` indices, on all
  // threads; worker is in [0, Size()). Returns when every chunk is done.
  void ParallelFor(std::size_t n, std::size_t grain,
                   const std::function<void(std::size_t, std::size_t, int)>& fn);

private:
  // more than one chunk on more than one thread (ParallelFor's checks done)
  void RunParallel(std::size_t n, std::size_t grain,
                   const std::function<void(std::size_t, std::size_t, int)>& fn);
  void WorkerLoop(int worker);
  void RunChunks(int worker);

  int Threads = 1;
  std::vector<std::thread> Workers; // empty with RTE_THREADS_OPENMP (OpenMP's own team runs)
  std::mutex Mutex;
  std::condition_variable Wake;
  std::condition_variable Done;
  std::size_t Generation = 0;
  bool Stop = false;
  int Active = 0;

  const std::function<void(std::size_t, std::size_t, int)>* Task = nullptr;
  std::size_t Count = 0;
  std::size_t Grain = 1;
  std::atomic<std::size_t> NextChunk{ 0 };
  std::exception_ptr Error;
};

} // namespace rte
