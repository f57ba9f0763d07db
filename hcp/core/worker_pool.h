// A fixed set of worker threads that run one parallel-for at a time: the envs of a rollout stepped
// side by side (eval/rollout_runner.h), the gradient shards of a training step
// (train/gradient_shards.h). Threads are started once, not per call: a decision of the policy is
// followed by Ta env steps per env, often only microseconds of work each.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace hcp {

/// Cuts items of the given sizes, in order, into at most `parts` contiguous ranges [begin, end)
/// of about equal total size (every range non-empty): one range per thread of a WorkerPool.
std::vector<std::pair<std::size_t, std::size_t>> balanced_ranges(
    const std::vector<std::int64_t>& sizes, int parts);

class WorkerPool;

/// Calls fn(begin, end) over the balanced ranges of `sizes`, one per thread of `pool`, and waits;
/// with no pool (or one thread) fn(0, sizes.size()) on the calling thread. For per-item work
/// whose items are independent, so that any cut gives the same result.
void for_balanced_ranges(WorkerPool* pool, const std::vector<std::int64_t>& sizes,
                         const std::function<void(std::size_t, std::size_t)>& fn);

class WorkerPool {
 public:
  /// `threads` <= 1 runs everything on the calling thread.
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Calls fn(i) for i in [0, n) across the workers and waits for all of them. The first
  /// exception thrown by any fn is rethrown here (the other items still run to completion).
  void parallel_for(std::size_t n, const std::function<void(std::size_t)>& fn);

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

 private:
  void work();
  void run_items();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_;
  std::condition_variable done_;
  const std::function<void(std::size_t)>* fn_ = nullptr;
  std::size_t n_ = 0;
  std::size_t next_ = 0;
  std::size_t finished_ = 0;
  std::size_t generation_ = 0;
  std::size_t busy_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace hcp
