// Applying the runtime section once at the start of a command.
#pragma once

#include <c10/core/Device.h>

#include <cstddef>
#include <cstdint>
#include <functional>

#include "hcp/core/numerics.h"
#include "hcp/core/runtime_settings.h"

namespace hcp {

/// What the runtime section resolved to on this machine.
struct Runtime {
  c10::Device device{c10::kCPU};
  /// Threads the command may use: intra-op threads, or under portable numerics the workers
  /// (gradient shards, side-by-side evaluations) that run one intra-op thread each.
  int threads = 1;
  std::uint64_t seed = 0;  ///< root seed
  NumericsState numerics;  ///< runtime.numerics as applied (numerics.h)
};

/// Applies runtime.numerics first (under portable it may re-execute the program: numerics.h),
/// then sets LibTorch's (and OpenBLAS's, through OpenMP) thread count, seeds torch, resolves the
/// device, and tunes glibc's heap (heap.h). Throws ConfigError for an unavailable device.
Runtime apply_runtime(const RuntimeSettings& settings);

/// The threads work may spread over (gradient shards, side-by-side chains and evaluations): the
/// intra-op thread count, or under portable numerics, where every worker runs one intra-op
/// thread, the runtime.threads that apply_runtime resolved.
int worker_threads();

/// Number of cores usable by this process (sched affinity), at least 1.
int available_cores();

/// While it lives, the calling thread runs with `threads` intra-op threads (torch, and OpenBLAS
/// through OpenMP); the destructor restores the count it found. Around work that runs side by
/// side on several threads, one intra-op thread each (gradient shards, evaluations).
class ScopedIntraOpThreads {
 public:
  explicit ScopedIntraOpThreads(int threads);
  ~ScopedIntraOpThreads();
  ScopedIntraOpThreads(const ScopedIntraOpThreads&) = delete;
  ScopedIntraOpThreads& operator=(const ScopedIntraOpThreads&) = delete;

 private:
  int saved_;
};

/// Sets the calling thread's intra-op threads to `threads` unless it has them already (the first
/// line of an item that runs on a worker thread). Under portable numerics always 1.
void use_intra_op_threads(int threads);

/// Calls fn(i) for i in [0, n) on min(threads, n) threads with threads / workers intra-op threads
/// each, and waits (the first exception is rethrown). With one worker the items run in turn on
/// the calling thread, with its thread count unchanged. For items whose results do not depend on
/// their thread count: evaluation stages, switch-time chains.
void run_side_by_side(std::size_t n, int threads, const std::function<void(std::size_t)>& fn);

}  // namespace hcp
