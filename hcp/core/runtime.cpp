#include "hcp/core/runtime.h"

#include <sched.h>
#include <torch/torch.h>

#include <thread>

#include "hcp/core/device.h"
#include "hcp/core/heap.h"
#include "hcp/core/seeding.h"

namespace hcp {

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
  tune_heap_for_tensors();  // freed activations stay in the heap (heap.h)
  runtime.device = resolve_device(settings.device);
  const int threads = settings.threads.value > 0 ? settings.threads.value : available_cores();
  torch::set_num_threads(threads);  // also sets the OpenMP pool that OpenBLAS-openmp uses
  runtime.threads = torch::get_num_threads();
  runtime.seed = settings.seed;
  seed_torch(settings.seed);
  return runtime;
}

ScopedIntraOpThreads::ScopedIntraOpThreads(int threads) : saved_(torch::get_num_threads()) {
  use_intra_op_threads(threads);
}

ScopedIntraOpThreads::~ScopedIntraOpThreads() { use_intra_op_threads(saved_); }

void use_intra_op_threads(int threads) {
  if (torch::get_num_threads() != threads) torch::set_num_threads(threads);
}

}  // namespace hcp
