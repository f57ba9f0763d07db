#include "hcp/core/worker_pool.h"

#include <algorithm>

namespace hcp {

WorkerPool::WorkerPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { work(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (auto& w : workers_) w.join();
}

// Takes items until none are left; records the first exception.
void WorkerPool::run_items() {
  for (;;) {
    std::size_t i = 0;
    const std::function<void(std::size_t)>* fn = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (next_ >= n_) return;
      i = next_++;
      fn = fn_;
    }
    try {
      (*fn)(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (++finished_ == n_) done_.notify_all();
  }
}

void WorkerPool::work() {
  std::size_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      ++busy_;
    }
    run_items();
    std::lock_guard<std::mutex> lock(mutex_);
    if (--busy_ == 0) done_.notify_all();
  }
}

void WorkerPool::parallel_for(std::size_t n, const std::function<void(std::size_t)>& fn) {
  if (n == 0) return;
  if (workers_.empty() || n == 1) {
    std::exception_ptr first;
    for (std::size_t i = 0; i < n; ++i) {
      try {
        fn(i);
      } catch (...) {
        if (!first) first = std::current_exception();
      }
    }
    if (first) std::rethrow_exception(first);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = &fn;
    n_ = n;
    next_ = 0;
    finished_ = 0;
    error_ = nullptr;
    ++generation_;
  }
  start_.notify_all();
  run_items();  // the calling thread works too
  std::unique_lock<std::mutex> lock(mutex_);
  // Wait for every item and for every worker to have left run_items(), so that fn_ can be
  // replaced safely by the next call.
  done_.wait(lock, [&] { return finished_ == n_ && busy_ == 0; });
  fn_ = nullptr;
  n_ = 0;
  if (error_) {
    std::exception_ptr e = error_;
    error_ = nullptr;
    std::rethrow_exception(e);
  }
}

std::vector<std::pair<std::size_t, std::size_t>> balanced_ranges(
    const std::vector<std::int64_t>& sizes, int parts) {
  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  if (sizes.empty()) return ranges;
  std::int64_t total = 0;
  for (const std::int64_t s : sizes) total += s;
  const std::size_t n = sizes.size();
  const std::size_t count = std::min<std::size_t>(n, static_cast<std::size_t>(std::max(parts, 1)));
  std::size_t begin = 0;
  std::int64_t done = 0;
  for (std::size_t r = 0; r < count; ++r) {
    // Range r ends where the running total first reaches (r + 1) / count of the whole, leaving
    // at least one item for each range after it.
    const double target =
        static_cast<double>(total) * static_cast<double>(r + 1) / static_cast<double>(count);
    std::size_t end = begin + 1;
    done += sizes[begin];
    while (end < n - (count - r - 1) && static_cast<double>(done) < target) done += sizes[end++];
    if (r + 1 == count) end = n;
    ranges.emplace_back(begin, end);
    begin = end;
  }
  return ranges;
}

void for_balanced_ranges(WorkerPool* pool, const std::vector<std::int64_t>& sizes,
                         const std::function<void(std::size_t, std::size_t)>& fn) {
  if (pool == nullptr || pool->threads() <= 1) {
    fn(0, sizes.size());
    return;
  }
  const auto ranges = balanced_ranges(sizes, pool->threads());
  pool->parallel_for(ranges.size(), [&](std::size_t r) { fn(ranges[r].first, ranges[r].second); });
}

}  // namespace hcp
