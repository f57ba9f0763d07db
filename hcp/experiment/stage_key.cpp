#include "hcp/experiment/stage_key.h"

#include "hcp/core/digest.h"

namespace hcp::experiment {

StageKey::StageKey(std::string_view kind) {
  if (!kind.empty()) text_.append(kind).append("\n");
}

StageKey& StageKey::upstream(const std::string& key) {
  text_ += key + "\n";
  return *this;
}

StageKey& StageKey::value(std::string_view name, std::string_view value) {
  text_.append(name).append(": ").append(value).append("\n");
  return *this;
}

StageKey& StageKey::append_section(const char* name, const std::string& yaml) {
  text_ += std::string(name) + ":\n" + yaml + "\n";
  return *this;
}

StageKey& StageKey::sampler(const char* name, const policy::SamplerSettings& sampler) {
  return append_section(name, policy::sampler_key_yaml(sampler));
}

StageKey& StageKey::env(const envs::EnvSettings& env) {
  return append_section("env", envs::env_key_yaml(env));
}

StageKey& StageKey::dataset(const data::DatasetSettings& dataset) {
  data::DatasetSettings copy = dataset;
  copy.path.clear();
  return section("dataset", copy);
}

StageKey& StageKey::run(const RunIdentity& run) {
  value("seed", std::to_string(run.seed));
  value("device", run.device);
  if (run.numerics != "native") value("numerics", run.numerics);
  return *this;
}

StageKey& StageKey::text(std::string_view text) {
  text_.append(text);
  return *this;
}

std::string StageKey::digest() const { return digest_text(text_); }

}  // namespace hcp::experiment
