// Applying the runtime section once at the start of a command.
#pragma once

#include <c10/core/Device.h>

#include <cstdint>

#include "hcp/core/runtime_settings.h"

namespace hcp {

/// What the runtime section resolved to on this machine.
struct Runtime {
  c10::Device device{c10::kCPU};
  int threads = 1;         ///< intra-op threads now in effect
  std::uint64_t seed = 0;  ///< root seed
};

/// Sets LibTorch's (and OpenBLAS's, through OpenMP) thread count, seeds torch, resolves the
/// device, and tunes glibc's heap (heap.h). Throws ConfigError for an unavailable device.
Runtime apply_runtime(const RuntimeSettings& settings);

/// Number of cores usable by this process (sched affinity), at least 1.
int available_cores();

}  // namespace hcp
