// glibc's heap tuned for tensor workloads (issue 18, docs/benchmarks.md).
//
// With glibc's defaults a training step's activations (hundreds of KB to a few MB each) are
// returned to the kernel when they are freed: an mmap'ed block is unmapped, and a heap top of more
// than the trim threshold is trimmed. The next step then takes a page fault for every 4 KB it
// touches again. On the 2-core EPYC that was 7-10% of a small-UNet training step in `perf`, and
// it made a step's time depend on what ran before it (the bench's interleaved calls differed by
// up to 20% on identical kernels). Keeping freed memory in the heap removes both.
#pragma once

#include <cstddef>

namespace hcp {

struct HeapTuning {
  bool applied = false;  ///< false: the user's own GLIBC_TUNABLES / MALLOC_*_ settings were kept,
                         ///< or this is not glibc
  std::size_t mmap_threshold = 0;  ///< allocations at least this large are mmap'ed
  std::size_t trim_threshold = 0;  ///< free memory kept at the heap's top before trimming
};

/// Raises glibc's mmap threshold to its maximum (32 MiB on 64-bit) and its trim threshold to
/// 1 GiB, once per process, unless the environment sets malloc tunables itself. A process then
/// keeps up to about 1 GiB of freed memory for reuse instead of returning it to the kernel.
HeapTuning tune_heap_for_tensors();

}  // namespace hcp
