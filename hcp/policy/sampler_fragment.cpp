#include "hcp/policy/sampler_fragment.h"

#include <algorithm>

#include "hcp/core/config.h"
#include "hcp/core/embedded_files.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"

namespace hcp::policy {
namespace {

struct SamplerSection {
  SamplerSettings sampler;
};

template <class V>
void visit_fields(V& v, SamplerSection& s) {
  v.section("sampler", s.sampler);
}

}  // namespace

SamplerSettings sampler_from_fragment(const std::string& fragment,
                                      const std::vector<std::string>& overrides,
                                      const std::string& base_file) {
  std::vector<std::string> scoped;
  for (const auto& o : overrides) scoped.push_back("sampler." + o);
  const Config config = load_config_text("defaults: [" + fragment + "]\n", base_file, scoped);
  if (!config.root()["sampler"]) throw ConfigError(fragment + ": no sampler: section");
  return parse_settings<SamplerSection>(config).sampler;
}

SamplerSettings parse_sampler_settings(const std::string& yaml_text, const std::string& source,
                                       const std::vector<std::string>& overrides) {
  return parse_settings<SamplerSection>(load_config_text(yaml_text, source, overrides)).sampler;
}

std::vector<std::string> sampler_fragments() {
  const std::string prefix = "configs/sampler/", suffix = ".yaml";
  std::vector<std::string> out;
  for (const std::string& path : embedded_file_paths()) {
    if (path.rfind(prefix, 0) != 0 || path.size() <= prefix.size() + suffix.size()) continue;
    if (path.compare(path.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    const std::string name =
        path.substr(prefix.size(), path.size() - prefix.size() - suffix.size());
    if (name.find('/') == std::string::npos) out.push_back(name);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace hcp::policy
