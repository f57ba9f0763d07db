#include "hcp/bench/fragment_entry.h"

#include <sstream>

#include "hcp/core/config.h"
#include "hcp/core/error.h"

namespace hcp::bench {

FragmentEntry parse_fragment_entry(const std::string& entry, const std::string& key,
                                   const std::string& what, const std::string& example) {
  FragmentEntry out;
  std::istringstream words(entry);
  words >> out.fragment;
  if (out.fragment.empty() || is_override(out.fragment)) {
    throw ConfigError(key + ": '" + entry + "' should start with a " + what + " fragment, e.g. " +
                      example);
  }
  for (std::string word; words >> word;) {
    if (!is_override(word)) {
      throw ConfigError(key + ": '" + entry + "': '" + word + "' is not a key=value override");
    }
    out.overrides.push_back(word);
  }
  return out;
}

}  // namespace hcp::bench
