#include "hcp/policy/sampler_fragment.h"

#include "hcp/core/config.h"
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

}  // namespace hcp::policy
