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

/// The `sampler:` section of a YAML text (e.g. "sampler: {type: ddim, eta: 0.5}") with
/// `overrides` ("sampler.eta=1") applied. Throws ConfigError naming `source`, the line and key.
SamplerSettings parse_sampler_settings(const std::string& yaml_text, const std::string& source,
                                       const std::vector<std::string>& overrides = {});

/// The names of the built-in fragments, configs/sampler/<name>.yaml (embedded), sorted.
std::vector<std::string> sampler_fragments();

}  // namespace hcp::policy
