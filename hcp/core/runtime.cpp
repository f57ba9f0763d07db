#include "hcp/core/runtime.h"

#include <sched.h>
#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <thread>

#include "hcp/core/device.h"
#include "hcp/core/heap.h"
#include "hcp/core/seeding.h"
#include "hcp/core/worker_pool.h"

namespace hcp {
namespace {

std::atomic<int> g_threads{0};  // runtime.threads as apply_runtime resolved it (0: never ran)

}  // namespace

int worker_threads() {
  const int applied = g_threads.load();
  return portable_numerics() && applied > 0 ? applied : torch::get_num_threads();
}

int available_cores() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return n;
  }
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

Runtime apply_runtime(const RuntimeSettings& settings) {
  Runtime runtime;
  runtime.numerics =
      apply_numerics(settings.numerics == "portable" ? Numerics::portable : Numerics::native);
  tune_heap_for_tensors();  // freed activations stay in the heap (heap.h)
  runtime.device = resolve_device(settings.device);
  const int threads = settings.threads.value > 0 ? settings.threads.value : available_cores();
  // Also sets the OpenMP pool that OpenBLAS-openmp uses. Portable: the threads are workers.
  torch::set_num_threads(portable_numerics() ? 1 : threads);
  runtime.threads = portable_numerics() ? threads : torch::get_num_threads();
  g_threads = runtime.threads;
  runtime.seed = settings.seed;
  seed_torch(settings.seed);
  return runtime;
}

ScopedIntraOpThreads::ScopedIntraOpThreads(int threads) : saved_(torch::get_num_threads()) {
  use_intra_op_threads(threads);
}

ScopedIntraOpThreads::~ScopedIntraOpThreads() { use_intra_op_threads(saved_); }

void use_intra_op_threads(int threads) {
  if (portable_numerics()) threads = 1;
  if (torch::get_num_threads() != threads) torch::set_num_threads(threads);
}

void run_side_by_side(std::size_t n, int threads, const std::function<void(std::size_t)>& fn) {
  const int workers =
      static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), n));
  if (workers <= 1) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  const int intra = std::max(1, threads / workers);
  const ScopedIntraOpThreads restore(intra);
  WorkerPool pool(workers);
  pool.parallel_for(n, [&](std::size_t i) {
    use_intra_op_threads(intra);
    fn(i);
  });
}

}  // namespace hcp
