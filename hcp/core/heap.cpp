#include "hcp/core/heap.h"

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace hcp {
namespace {

bool environment_tunes_malloc() {
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables != nullptr && std::strstr(tunables, "glibc.malloc.") != nullptr) return true;
  for (const char* name : {"MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_"}) {
    if (std::getenv(name) != nullptr) return true;
  }
  return false;
}

HeapTuning apply() {
  HeapTuning tuning;
#if defined(__GLIBC__)
  if (environment_tunes_malloc()) return tuning;
  constexpr std::size_t kMmapThreshold = std::size_t{32} << 20;  // glibc's largest on 64-bit
  constexpr std::size_t kTrimThreshold = std::size_t{1} << 30;
  // Setting either also turns off glibc's dynamic threshold, which otherwise moves both.
  if (mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMmapThreshold)) == 1 &&
      mallopt(M_TRIM_THRESHOLD, static_cast<int>(kTrimThreshold)) == 1) {
    tuning = {true, kMmapThreshold, kTrimThreshold};
  }
#endif
  return tuning;
}

}  // namespace

HeapTuning tune_heap_for_tensors() {
  static const HeapTuning tuning = apply();
  return tuning;
}

}  // namespace hcp
