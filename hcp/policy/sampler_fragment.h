// A sampler chosen by name: the `sampler:` section of a configs/sampler/ fragment with overrides
// of that section, as `hcp bench` (bench.samplers) and `hcp export --sampler` take it. Torch-free.
#pragma once

#include <string>
#include <vector>

#include "hcp/policy/policy_settings.h"

namespace hcp::policy {

/// The fragment's `sampler:` section (searched from `base_file`'s folder up, then
/// $HCP_CONFIG_PATH, then the embedded configs/) with `overrides` ("key=value", keys of the
/// sampler section) applied. Throws ConfigError naming the fragment and the key.
SamplerSettings sampler_from_fragment(const std::string& fragment,
                                      const std::vector<std::string>& overrides,
                                      const std::string& base_file = "");

}  // namespace hcp::policy
