// The CPU backend's thread pool (src/cpu/ThreadPool.h): every index once, the partition fixed,
// and an exception thrown by a chunk on any thread reaches the caller (it used to terminate
// the process) with the pool usable afterwards.
#include "Check.h"
#include "../src/cpu/ThreadPool.h"

#include <atomic>
#include <cstdio>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

int main()
{
  for (int threads : { 1, 2, 5 })
  {
    rte::ThreadPool pool(threads);
    const std::size_t n = 10007, grain = 64;
    std::vector<std::atomic<int>> hits(n);
    for (auto& h : hits)
      h.store(0);
    pool.ParallelFor(n, grain, [&](std::size_t b, std::size_t e, int w) {
      RTE_CHECK(w >= 0 && w < pool.Size(), "worker %d of %d", w, pool.Size());
      RTE_CHECK(b % grain == 0 && (e - b == grain || e == n), "chunk [%zu, %zu)", b, e);
      for (std::size_t i = b; i < e; ++i)
        hits[i].fetch_add(1);
    });
    int wrong = 0;
    for (auto& h : hits)
      wrong += h.load() != 1;
    RTE_CHECK(wrong == 0, "%d threads: %d indices not visited exactly once", threads, wrong);

    // a chunk throws (on whichever thread runs it): the caller gets that exception
    for (std::size_t bad : { std::size_t(0), std::size_t(77), n - 1 })
    {
      std::string caught;
      std::atomic<int> ran{ 0 };
      try
      {
        pool.ParallelFor(n, grain, [&](std::size_t b, std::size_t e, int) {
          ran.fetch_add(1);
          if (bad >= b && bad < e)
            throw std::runtime_error("chunk of index " + std::to_string(bad));
        });
      }
      catch (const std::runtime_error& e)
      {
        caught = e.what();
      }
      RTE_CHECK(caught == "chunk of index " + std::to_string(bad),
                "%d threads, throw at %zu: caught '%s'", threads, bad, caught.c_str());
      RTE_REPORT("%d threads: the exception of chunk %zu reached the caller (%d of %zu chunks ran)",
                 threads, bad / grain, ran.load(), (n + grain - 1) / grain);
    }
    // std::bad_alloc too (the stages turn it into OutOfMemory), and the pool still works
    bool badAlloc = false;
    try
    {
      pool.ParallelFor(n, grain, [&](std::size_t b, std::size_t, int) {
        if (b == 5 * grain)
          throw std::bad_alloc();
      });
    }
    catch (const std::bad_alloc&)
    {
      badAlloc = true;
    }
    RTE_CHECK(badAlloc, "%d threads: std::bad_alloc reaches the caller", threads);
    std::atomic<long long> sum{ 0 };
    pool.ParallelFor(n, grain, [&](std::size_t b, std::size_t e, int) {
      long long s = 0;
      for (std::size_t i = b; i < e; ++i)
        s += static_cast<long long>(i);
      sum.fetch_add(s);
    });
    const long long want = static_cast<long long>(n) * (n - 1) / 2;
    RTE_CHECK(sum.load() == want, "%d threads: after the exceptions the pool sums %lld, want %lld",
              threads, sum.load(), want);
  }
  return RTE_TEST_RESULT();
}
