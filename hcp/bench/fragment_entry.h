// One entry of bench.samplers / bench.networks: "FRAGMENT [key=value ...]", a configs/ fragment
// and overrides of its section.
#pragma once

#include <string>
#include <vector>

namespace hcp::bench {

struct FragmentEntry {
  std::string fragment;                ///< e.g. "sampler/hcp"
  std::vector<std::string> overrides;  ///< "key=value", as written
};

/// Splits `entry` at white space. Throws ConfigError "<key>: '<entry>' should start with a
/// <what> fragment, e.g. <example>" when it starts with an override or is empty, and
/// "<key>: '<entry>': '<word>' is not a key=value override" for a later word that is none.
FragmentEntry parse_fragment_entry(const std::string& entry, const std::string& key,
                                   const std::string& what, const std::string& example);

}  // namespace hcp::bench
