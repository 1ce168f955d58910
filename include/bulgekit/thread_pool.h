// bulgekit/thread_pool.h: a persistent pool of worker threads for data-parallel loops.
//
// The deformer runs one loop per frame over a million vertices. Starting
// threads per frame, or allocating a task per call, would cost more than the
// loop itself, so the workers are started once, park between jobs, and a job
// is a plain function reference: ThreadPool::parallelFor allocates nothing.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

namespace bulgekit {

// A non-owning reference to a callable `void(std::size_t begin, std::size_t end)`.
// It must not outlive the callable it refers to.
class RangeFunctionRef {
 public:
  template <class F>
  requires(!std::is_same_v<std::remove_cvref_t<F>, RangeFunctionRef> &&
           std::is_invocable_v<F&, std::size_t, std::size_t>) RangeFunctionRef(F&& fn)
  noexcept  // NOLINT(google-explicit-constructor): used like a lambda
      : object_(const_cast<void*>(static_cast<const void*>(std::addressof(fn)))),
        call_([](void* object, std::size_t begin, std::size_t end) {
          (*static_cast<std::remove_reference_t<F>*>(object))(begin, end);
        }) {}

  void operator()(std::size_t begin, std::size_t end) const { call_(object_, begin, end); }

 private:
  void* object_;
  void (*call_)(void*, std::size_t, std::size_t);
};

class ThreadPool {
 public:
  // Starts `threads - 1` workers: the thread that calls parallelFor is the
  // last one. 1 runs every job inline on the caller; 0 means one thread per
  // hardware thread.
  explicit ThreadPool(unsigned threads = 0);
  // Stops and joins the workers. No job may be running.
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // Threads that take part in a job, the caller included (at least 1).
  [[nodiscard]] unsigned threadCount() const { return thread_count_; }

  // Calls fn(begin, end) over disjoint ranges that together cover [0, count),
  // each at most `grain` long (0 is taken as 1), on every thread of the pool,
  // and returns when all are done. Ranges are handed out in increasing order
  // as threads become free, so uneven work balances itself. The call itself
  // allocates nothing. `fn` must not throw. Calls from several threads are
  // served one after another; a call from inside a job runs inline.
  void parallelFor(std::size_t count, std::size_t grain, RangeFunctionRef fn);

 private:
  void workerLoop(std::stop_token stop);
  void runChunks();

  unsigned thread_count_ = 1;
  std::mutex call_mutex_;  // one job at a time
  // The job being run; written by the caller before `generation_` moves on.
  const RangeFunctionRef* job_ = nullptr;
  std::size_t job_count_ = 0;
  std::size_t job_grain_ = 1;
  alignas(64) std::atomic<std::size_t> next_{0};
  alignas(64) std::atomic<std::uint32_t> generation_{0};
  alignas(64) std::atomic<std::uint32_t> busy_{0};  // workers not yet done with the job
  std::vector<std::jthread> workers_;
};

}  // namespace bulgekit
