// The `bench:` section of `hcp bench`: which samplers to time and how (DESIGN §9: NFE and the
// wall-clock time to generate one action sequence, median and p90 after warm-up).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp::policy {

struct BenchSettings {
  /// Samplers to time, each "FRAGMENT [key=value ...]": a configs/sampler/ fragment (its
  /// `sampler:` section) and overrides of that section, e.g. "sampler/hcp prefix_steps=5".
  std::vector<std::string> samplers{"sampler/ddpm", "sampler/ddim", "sampler/hcp",
                                    "sampler/hcp_no_ts", "sampler/consistency"};
  std::vector<std::int64_t> batch_sizes{1, 8};  ///< action sequences per call (one row each)
  std::int64_t calls = 50;   ///< timed calls per sampler and batch size (figures use >= 50)
  std::int64_t warmup = 5;   ///< untimed calls first
  std::string baseline;      ///< the entry the ratios are relative to; empty = the first ddpm one
  bool torchscript = true;   ///< also time each sampler exported as TorchScript (hcp export)
};

template <class V>
void visit_fields(V& v, BenchSettings& s) {
  v.field("samplers", s.samplers);
  v.field("batch_sizes", s.batch_sizes);
  v.field("calls", s.calls, Rule().min(1));
  v.field("warmup", s.warmup, Rule().min(0));
  v.field("baseline", s.baseline);
  v.field("torchscript", s.torchscript);
}

}  // namespace hcp::policy
