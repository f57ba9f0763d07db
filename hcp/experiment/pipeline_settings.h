// What `hcp run` evaluates (docs/experiments.md, the paper's Sec. V): the sections of an
// experiment file that describe the pipeline rather than one component.
//
//   collect:                    # the dataset stage, when dataset.path is empty: expert demos
//     episodes: 96
//   tasks:                      # table columns; each applies its `set` to the experiment
//     - {name: Avoiding-Sim, set: {env.type: avoiding}}
//   methods:                    # table rows; each applies its `set` on top of its task
//     - {name: DP-ddpm, set: {sampler.type: ddpm}}
//     - {name: HCP, set: {sampler: {type: hcp, prefix_steps: 25}}}
//   sweep:                      # one more method per value of one key (an ablation)
//     method: HCP               # the method the values start from (default: the experiment as is)
//     sampler.prefix_steps: [0, 5, 10, 15, 20, 25, 30, 40]
//
// A `set` is a mapping of key paths to values; nested mappings flatten into dotted paths, so
// {sampler: {type: hcp}} and {sampler.type: hcp} mean the same. Its entries are applied as
// command-line overrides would be, after the user's own.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp::experiment {

/// Key paths and values (YAML text of each value: a scalar or a flow sequence).
struct OverrideSet {
  std::vector<std::pair<std::string, std::string>> entries;
  /// "key.path=value" strings, in order.
  std::vector<std::string> as_overrides() const;
  bool empty() const { return entries.empty(); }
};

/// A column of the results table: a task (env, its dataset, possibly its own model settings).
struct TaskSpec {
  std::string name;  ///< display name, e.g. "Avoiding-Sim"
  OverrideSet set;
};

/// A row of the results table: a sampler (and anything else) applied to a task's models.
struct MethodSpec {
  std::string name;  ///< display name, e.g. "HCP w/o t_s*"
  OverrideSet set;
};

/// One key, several values: one method per value.
struct SweepSpec {
  std::string method;               ///< a method's name; empty = the experiment without a method's set
  std::string key;                  ///< e.g. sampler.prefix_steps; empty = no sweep
  std::vector<std::string> values;  ///< YAML text of each value
  bool empty() const { return key.empty(); }
};

/// The dataset stage's expert collection (used when dataset.path is empty).
struct CollectSettings {
  int episodes = 96;            ///< successful demonstrations to keep (D3IL: 96 = 4 per mode)
  std::uint64_t seed = 0;       ///< same seed, same demonstrations
  std::string mode = "balanced";  ///< balanced | random | a mode id (hcp collect --mode)
};

template <class V>
void visit_fields(V& v, CollectSettings& s) {
  v.field("episodes", s.episodes, Rule().min(1));
  v.field("seed", s.seed);
  v.field("mode", s.mode);
}

namespace detail {
bool decode_override_set(const YAML::Node& node, OverrideSet& out);
YAML::Node encode_override_set(const OverrideSet& set);
bool decode_named_set(const YAML::Node& node, std::string& name, OverrideSet& set);
YAML::Node encode_named_set(const std::string& name, const OverrideSet& set);
bool decode_sweep(const YAML::Node& node, SweepSpec& out);
YAML::Node encode_sweep(const SweepSpec& sweep);
}  // namespace detail

}  // namespace hcp::experiment

// The codecs are specializations of hcp::Codec, so they live in its namespace.
namespace hcp {

template <>
struct Codec<experiment::OverrideSet> {
  static bool decode(const YAML::Node& node, experiment::OverrideSet& out, std::string& expected) {
    expected = "a mapping of key paths to values";
    return experiment::detail::decode_override_set(node, out);
  }
  static YAML::Node encode(const experiment::OverrideSet& set) {
    return experiment::detail::encode_override_set(set);
  }
};

template <>
struct Codec<experiment::TaskSpec> {
  static bool decode(const YAML::Node& node, experiment::TaskSpec& out, std::string& expected) {
    expected = "a task";  // {name: ..., set: {key.path: value}}
    return experiment::detail::decode_named_set(node, out.name, out.set);
  }
  static YAML::Node encode(const experiment::TaskSpec& t) {
    return experiment::detail::encode_named_set(t.name, t.set);
  }
};

template <>
struct Codec<experiment::MethodSpec> {
  static bool decode(const YAML::Node& node, experiment::MethodSpec& out, std::string& expected) {
    expected = "a method";  // {name: ..., set: {key.path: value}}
    return experiment::detail::decode_named_set(node, out.name, out.set);
  }
  static YAML::Node encode(const experiment::MethodSpec& m) {
    return experiment::detail::encode_named_set(m.name, m.set);
  }
};

template <>
struct Codec<experiment::SweepSpec> {
  static bool decode(const YAML::Node& node, experiment::SweepSpec& out, std::string& expected) {
    expected = "a sweep {method: NAME, key.path: [values]} with exactly one list";
    return experiment::detail::decode_sweep(node, out);
  }
  static YAML::Node encode(const experiment::SweepSpec& s) {
    return experiment::detail::encode_sweep(s);
  }
};

}  // namespace hcp
