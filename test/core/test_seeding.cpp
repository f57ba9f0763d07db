// Seeding: the same root seed gives the same random streams; components get distinct streams.
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include "hcp/core/runtime.h"
#include "hcp/core/seeding.h"
#include "test/support/skip.h"

TEST_CASE("derive_seed is a pure function of root and component", "[seeding]") {
  CHECK(hcp::derive_seed(0, "dataset.split") == hcp::derive_seed(0, "dataset.split"));
  CHECK(hcp::derive_seed(0, "dataset.split") != hcp::derive_seed(1, "dataset.split"));
  CHECK(hcp::derive_seed(0, "dataset.split") != hcp::derive_seed(0, "env.reset"));
  // Pinned values (computed independently in Python from the definition in seeding.h): changing
  // the derivation would silently change every experiment's random streams.
  CHECK(hcp::derive_seed(0, "") == 0x5B21F68FFA77F14CULL);
  CHECK(hcp::derive_seed(42, "env.reset") == 0x96BEA2D75E247A47ULL);
}

TEST_CASE("make_rng streams repeat for the same seed and differ across components", "[seeding]") {
  auto a = hcp::make_rng(7, "sampler.noise");
  auto b = hcp::make_rng(7, "sampler.noise");
  auto c = hcp::make_rng(7, "env.reset");
  const auto x = a(), y = b(), z = c();
  CHECK(x == y);
  CHECK(x != z);
}

TEST_CASE("runtime.seed makes torch's random numbers reproducible", "[seeding][runtime]") {
  hcp::RuntimeSettings settings;
  settings.device.kind = hcp::DeviceSpec::Kind::Cpu;
  settings.seed = 3;
  hcp::apply_runtime(settings);
  const torch::Tensor first = torch::randn({16});
  hcp::apply_runtime(settings);
  const torch::Tensor second = torch::randn({16});
  CHECK(torch::equal(first, second));
  settings.seed = 4;
  hcp::apply_runtime(settings);
  CHECK_FALSE(torch::equal(first, torch::randn({16})));
}

TEST_CASE("runtime.threads sets LibTorch's thread count", "[runtime]") {
  hcp::RuntimeSettings settings;
  settings.device.kind = hcp::DeviceSpec::Kind::Cpu;
  settings.threads.value = 1;
  CHECK(hcp::apply_runtime(settings).threads == 1);
  CHECK(torch::get_num_threads() == 1);
  settings.threads.value = 0;  // auto: all available cores
  CHECK(hcp::apply_runtime(settings).threads == hcp::available_cores());
}

TEST_CASE("asking for CUDA without it is a clear configuration error", "[runtime]") {
  if (torch::cuda::is_available()) {
    HCP_SKIP("this machine has CUDA");
  }
  hcp::RuntimeSettings settings;
  settings.device.kind = hcp::DeviceSpec::Kind::Cuda;
  CHECK_THROWS_WITH(hcp::apply_runtime(settings),
                    Catch::Contains("runtime.device: 'cuda' requested but CUDA is not available"));
  settings.device.kind = hcp::DeviceSpec::Kind::Auto;
  CHECK(hcp::apply_runtime(settings).device.is_cpu());
}

#if defined(__GLIBC__)
#include <malloc.h>

#include <cstdlib>

#include "hcp/core/heap.h"

TEST_CASE("apply_runtime keeps freed tensor-sized blocks in glibc's heap", "[runtime]") {
  if (std::getenv("GLIBC_TUNABLES") != nullptr ||
      std::getenv("MALLOC_TRIM_THRESHOLD_") != nullptr ||
      std::getenv("MALLOC_MMAP_THRESHOLD_") != nullptr ||
      std::getenv("MALLOC_TOP_PAD_") != nullptr) {
    HCP_SKIP("the environment sets malloc tunables, which hcp then leaves alone");
  }
  hcp::RuntimeSettings settings;
  settings.device.kind = hcp::DeviceSpec::Kind::Cpu;
  hcp::apply_runtime(settings);
  const hcp::HeapTuning tuning = hcp::tune_heap_for_tensors();
  CHECK(tuning.applied);
  CHECK(tuning.mmap_threshold == std::size_t{32} << 20);
  CHECK(tuning.trim_threshold == std::size_t{1} << 30);
  // A 4 MB block (a batch-64 activation) now comes from the heap, not from mmap (glibc's default
  // threshold is 128 KB), and freeing it returns nothing to the kernel.
  const auto before = mallinfo2();
  void* block = std::malloc(std::size_t{4} << 20);
  REQUIRE(block != nullptr);
  const auto during = mallinfo2();
  CHECK(during.hblks == before.hblks);
  std::free(block);
  CHECK(mallinfo2().arena >= during.arena);
}
#endif
