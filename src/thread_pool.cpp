#include "bulgekit/thread_pool.h"

#include <algorithm>

namespace bulgekit {
namespace {

// The pool whose job the current thread is running, so that a nested call
// runs inline instead of waiting for workers that are busy with its parent.
thread_local const ThreadPool* t_running_pool = nullptr;

// Frames come back to back; a worker that spins briefly before sleeping picks
// the next one up without a futex wake-up. Brief, because the machine's cores
// are shared: about a tenth of a millisecond.
constexpr int kSpinIterations = 1 << 11;

inline void cpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

}  // namespace

ThreadPool::ThreadPool(unsigned threads) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  thread_count_ = threads;
  workers_.reserve(threads - 1);
  for (unsigned i = 1; i < threads; ++i) {
    workers_.emplace_back([this](std::stop_token stop) { workerLoop(stop); });
  }
}

ThreadPool::~ThreadPool() {
  for (std::jthread& worker : workers_) worker.request_stop();
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  workers_.clear();  // joins
}

void ThreadPool::workerLoop(std::stop_token stop) {
  t_running_pool = this;
  // Workers start before any job can be posted (the constructor has not
  // returned yet), so generation 0 is the one they have "seen".
  std::uint32_t seen = 0;
  for (;;) {
    std::uint32_t current = generation_.load(std::memory_order_acquire);
    for (int spin = 0; current == seen; ++spin) {
      if (spin < kSpinIterations) {
        cpuRelax();
      } else {
        generation_.wait(seen, std::memory_order_acquire);
      }
      current = generation_.load(std::memory_order_acquire);
    }
    if (stop.stop_requested()) return;
    seen = current;
    runChunks();
    if (busy_.fetch_sub(1, std::memory_order_acq_rel) == 1) busy_.notify_all();
  }
}

void ThreadPool::runChunks() {
  const std::size_t count = job_count_;
  const std::size_t grain = job_grain_;
  for (;;) {
    const std::size_t begin = next_.fetch_add(grain, std::memory_order_relaxed);
    if (begin >= count) return;
    (*job_)(begin, std::min(count, begin + grain));
  }
}

void ThreadPool::parallelFor(std::size_t count, std::size_t grain, RangeFunctionRef fn) {
  if (count == 0) return;
  grain = std::max<std::size_t>(grain, 1);
  if (workers_.empty() || count <= grain || t_running_pool != nullptr) {
    for (std::size_t begin = 0; begin < count; begin += grain) {
      fn(begin, std::min(count, begin + grain));
    }
    return;
  }
  std::lock_guard lock(call_mutex_);
  job_ = &fn;
  job_count_ = count;
  job_grain_ = grain;
  next_.store(0, std::memory_order_relaxed);
  busy_.store(static_cast<std::uint32_t>(workers_.size()), std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();

  t_running_pool = this;
  runChunks();
  t_running_pool = nullptr;

  std::uint32_t busy = busy_.load(std::memory_order_acquire);
  for (int spin = 0; busy != 0; ++spin) {
    if (spin < kSpinIterations) {
      cpuRelax();
    } else {
      busy_.wait(busy, std::memory_order_acquire);
    }
    busy = busy_.load(std::memory_order_acquire);
  }
  job_ = nullptr;
}

}  // namespace bulgekit
