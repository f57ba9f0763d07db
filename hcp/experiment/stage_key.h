// The key of a stage of `hcp run` (docs/experiments.md, "The cache"): the digest of a text made
// of exactly the settings the stage reads, in a fixed order, so that a setting it does not read
// never reruns it. StageKey is the one place that text is made; pipeline.cpp says per stage which
// parts go in:
//
//   dataset (collected)  env (env.type and its section only) + collect
//   dataset (a file)     "file" + the file's absolute path
//   teacher              "teacher" + dataset's key + dataset (without its path) + policy + train
//                        + run (seed, device, numerics)
//   switch time          "switch_time" + teacher's key + env or dataset (switch.source) + switch
//                        + the chain's length + run
//   student              "student" + teacher's key + dataset + distill + the jump samplers (and
//                        their switch stages) + run
//   eval                 "eval" + the model's key + sampler + its switch stage + eval + env + run
//
// The text's format is what the cached stage folders of earlier runs were named by: changing it
// renames every stage and reruns every experiment (test/experiment/test_stage_key.cpp pins it).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "envs/env_settings.h"
#include "hcp/core/settings_io.h"
#include "hcp/data/dataset_settings.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::experiment {

/// The settings of a run that every trained or evaluated stage depends on.
struct RunIdentity {
  std::uint64_t seed = 0;
  std::string device;               ///< e.g. "cpu", "cuda:0"
  std::string numerics = "native";  ///< runtime.numerics; native adds nothing to a key
};

class StageKey {
 public:
  /// Starts the text with the stage kind's line ("teacher"); an empty kind starts with nothing
  /// (the collected dataset's key, whose text begins with its env).
  explicit StageKey(std::string_view kind);

  /// The key of a stage this one reads (its line).
  StageKey& upstream(const std::string& key);
  /// A line `name: value`.
  StageKey& value(std::string_view name, std::string_view value);
  /// A settings section as YAML under `name:`, every field present.
  template <class S>
  StageKey& section(const char* name, const S& settings) {
    return append_section(name, yaml_text(settings_to_yaml(settings)));
  }
  /// A sampler as `name:`: its common keys and sampler.type's own fields beside them
  /// (policy::sampler_key_yaml), so another type's section leaves the key.
  StageKey& sampler(const char* name, const policy::SamplerSettings& sampler);
  /// The env a stage runs: env.type and that type's section alone (envs::env_key_yaml), so
  /// another type's section, a new env type or another env's default leaves the key.
  StageKey& env(const envs::EnvSettings& env);
  /// The dataset settings a model depends on: all but the file's path (its content is an input
  /// of its own, by digest).
  StageKey& dataset(const data::DatasetSettings& dataset);
  /// The seed, the device, and runtime.numerics when it is not native.
  StageKey& run(const RunIdentity& run);
  /// Raw text (a dataset file's path).
  StageKey& text(std::string_view text);

  const std::string& str() const { return text_; }
  /// The key: 16 hex digits (core/digest.h) of the text.
  std::string digest() const;

 private:
  StageKey& append_section(const char* name, const std::string& yaml);
  std::string text_;
};

}  // namespace hcp::experiment
