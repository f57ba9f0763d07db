// Typed settings from a composed Config, and back to YAML.
//
// Each subsystem has a plain `...Settings` struct with in-class defaults and one function that
// lists its fields once, used both for parsing and for writing the fully resolved config:
//
//   struct RuntimeSettings { DeviceSpec device; ThreadCount threads; std::uint64_t seed = 0; };
//   template <class V> void visit_fields(V& v, RuntimeSettings& s) {
//     v.field("device", s.device);
//     v.field("seed", s.seed, Rule().min(0));
//   }
//   ... v.section("runtime", experiment.runtime);   // nested struct, found by ADL
//
// SettingsReader reports every problem as "file:line: full.key.path: what is wrong": unknown key
// (with the closest valid key), wrong type (expected vs got), missing required key, out of range.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "hcp/core/config.h"
#include "hcp/core/enum_names.h"

namespace hcp {

/// Constraints on one field, checked while parsing.
class Rule {
 public:
  Rule& required() { required_ = true; return *this; }
  Rule& min(double v) { min_ = v; return *this; }   ///< inclusive lower bound (numbers)
  Rule& max(double v) { max_ = v; return *this; }   ///< inclusive upper bound (numbers)
  Rule& one_of(std::vector<std::string> choices) { choices_ = std::move(choices); return *this; }

  bool is_required() const { return required_; }
  const std::optional<double>& lower() const { return min_; }
  const std::optional<double>& upper() const { return max_; }
  const std::vector<std::string>& choices() const { return choices_; }

 private:
  bool required_ = false;
  std::optional<double> min_, max_;
  std::vector<std::string> choices_;
};

/// Describes a node for "got ..." in messages: "'fast'", "a list", "a mapping".
std::string describe_node(const YAML::Node& node);

/// Conversion between YAML and a field type. decode() returns false when the node does not hold
/// a T and then sets `expected` ("an integer", "a number", ...). Specialize for custom types.
template <class T, class Enable = void>
struct Codec;

namespace detail {
bool decode_int64(const YAML::Node& node, std::int64_t& out);
bool decode_uint64(const YAML::Node& node, std::uint64_t& out);
bool decode_double(const YAML::Node& node, double& out);
bool decode_bool(const YAML::Node& node, bool& out);
std::string format_double(double value);
/// "an integer" -> "integers", "true or false" -> "values (true or false)".
std::string plural(const std::string& description);
}  // namespace detail

template <>
struct Codec<bool> {
  static bool decode(const YAML::Node& node, bool& out, std::string& expected) {
    expected = "true or false";
    return detail::decode_bool(node, out);
  }
  static YAML::Node encode(bool value) { return YAML::Node(value); }
};

template <class T>
struct Codec<T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>>> {
  static bool decode(const YAML::Node& node, T& out, std::string& expected) {
    if constexpr (std::is_unsigned_v<T>) {
      expected = "a non-negative integer";
      std::uint64_t v = 0;
      if (!detail::decode_uint64(node, v) || v > std::numeric_limits<T>::max()) return false;
      out = static_cast<T>(v);
    } else {
      expected = "an integer";
      std::int64_t v = 0;
      if (!detail::decode_int64(node, v) || v < std::numeric_limits<T>::min() ||
          v > std::numeric_limits<T>::max()) {
        return false;
      }
      out = static_cast<T>(v);
    }
    return true;
  }
  static YAML::Node encode(T value) { return YAML::Node(value); }
};

template <class T>
struct Codec<T, std::enable_if_t<std::is_floating_point_v<T>>> {
  static bool decode(const YAML::Node& node, T& out, std::string& expected) {
    expected = "a number";
    double v = 0;
    if (!detail::decode_double(node, v)) return false;
    out = static_cast<T>(v);
    return true;
  }
  static YAML::Node encode(T value) { return YAML::Node(detail::format_double(value)); }
};

template <>
struct Codec<std::string> {
  static bool decode(const YAML::Node& node, std::string& out, std::string& expected) {
    expected = "a string";
    if (!node.IsScalar()) return false;
    out = node.Scalar();
    return true;
  }
  static YAML::Node encode(const std::string& value) { return YAML::Node(value); }
};

// An enum class is a field type once its names are listed (HCP_ENUM_NAMES, core/enum_names.h).
template <class T>
struct Codec<T, std::enable_if_t<std::is_enum_v<T>>> {
  static bool decode(const YAML::Node& node, T& out, std::string& expected) {
    expected = "one of";
    const char* sep = " ";
    for (const auto& [v, name] : enum_names_of(T{})) {
      expected += sep + std::string(name);
      sep = ", ";
    }
    if (!node || !node.IsScalar()) return false;
    for (const auto& [v, name] : enum_names_of(T{})) {
      if (node.Scalar() == name) {
        out = v;
        return true;
      }
    }
    return false;
  }
  static YAML::Node encode(T value) { return YAML::Node(std::string(enum_name(value))); }
};

template <class T>
struct Codec<std::vector<T>> {
  static bool decode(const YAML::Node& node, std::vector<T>& out, std::string& expected) {
    std::string element;
    T probe{};
    Codec<T>::decode(YAML::Node(), probe, element);  // fills in the element description
    expected = "a list of " + detail::plural(element);
    if (!node.IsSequence()) return false;
    std::vector<T> values;
    for (const YAML::Node& item : node) {
      T value{};
      if (!Codec<T>::decode(item, value, element)) return false;
      values.push_back(std::move(value));
    }
    out = std::move(values);
    return true;
  }
  static YAML::Node encode(const std::vector<T>& values) {
    YAML::Node node(YAML::NodeType::Sequence);
    for (const auto& v : values) node.push_back(Codec<T>::encode(v));
    node.SetStyle(YAML::EmitterStyle::Flow);
    return node;
  }
};

template <class T>
struct Codec<std::map<std::string, T>> {
  static bool decode(const YAML::Node& node, std::map<std::string, T>& out, std::string& expected) {
    std::string element;
    T probe{};
    Codec<T>::decode(YAML::Node(), probe, element);
    expected = "a mapping of names to " + detail::plural(element);
    if (!node.IsMap()) return false;
    std::map<std::string, T> values;
    for (const auto& item : node) {
      T value{};
      if (!item.first.IsScalar() || !Codec<T>::decode(item.second, value, element)) return false;
      values[item.first.Scalar()] = std::move(value);
    }
    out = std::move(values);
    return true;
  }
  static YAML::Node encode(const std::map<std::string, T>& values) {
    YAML::Node node(YAML::NodeType::Map);
    for (const auto& [key, value] : values) node[key] = Codec<T>::encode(value);
    return node;
  }
};

/// Reads typed settings from one mapping of a Config (the root or a nested section).
class SettingsReader {
 public:
  explicit SettingsReader(const Config& config);

  template <class T>
  void field(const char* key, T& value, const Rule& rule = Rule()) {
    known_.emplace_back(key);
    const YAML::Node node = child(key);
    if (!node || node.IsNull()) {
      if (rule.is_required()) fail(key, "missing required key", /*at_parent=*/true);
      return;
    }
    std::string expected;
    T parsed = value;
    if (!Codec<T>::decode(node, parsed, expected)) {
      fail(key, "expected " + expected + ", got " + describe_node(node));
    }
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      check_range(key, static_cast<double>(parsed), rule);
    }
    if constexpr (std::is_same_v<T, std::string>) check_choice(key, parsed, rule);
    value = std::move(parsed);
  }

  template <class S>
  void section(const char* key, S& settings) {
    known_.emplace_back(key);
    const YAML::Node node = child(key);
    if (node && !node.IsNull() && !node.IsMap()) {
      fail(key, "expected a section (a mapping of keys), got " + describe_node(node));
    }
    SettingsReader sub(*config_, node && node.IsMap() ? node : YAML::Node(YAML::NodeType::Map),
                       full_path(key));
    visit_fields(sub, settings);
    sub.finish();
  }

  /// Rejects keys that no field() or section() asked for, suggesting the closest valid one.
  void finish() const;
  /// The keys of this mapping that no field() or section() has asked for yet, in file order.
  std::vector<std::string> unknown_keys() const;

  /// Throws ConfigError "origin: path.key: message". With at_parent, the origin is the enclosing
  /// section's (for a key that is absent).
  [[noreturn]] void fail(const std::string& key, const std::string& message,
                         bool at_parent = false) const;

  std::string full_path(const std::string& key) const;

 private:
  SettingsReader(const Config& config, YAML::Node node, std::string path);
  YAML::Node child(const char* key) const;
  void check_range(const char* key, double value, const Rule& rule) const;
  void check_choice(const char* key, const std::string& value, const Rule& rule) const;

  const Config* config_;
  YAML::Node node_;
  std::string path_;
  std::vector<std::string> known_;
};

/// Writes settings back to YAML in field order, so that the resolved config lists every value in
/// effect, defaults included.
class SettingsWriter {
 public:
  template <class T>
  void field(const char* key, T& value, const Rule& = Rule()) {
    node_[key] = Codec<T>::encode(value);
  }
  template <class S>
  void section(const char* key, S& settings) {
    SettingsWriter sub;
    visit_fields(sub, settings);
    node_[key] = sub.node();
  }
  const YAML::Node& node() const { return node_; }
  /// Sets `key` to a node written elsewhere (a section another writer built).
  void put(const std::string& key, const YAML::Node& node) { node_[key] = node; }

 private:
  YAML::Node node_{YAML::NodeType::Map};
};

/// Parses the whole of `config` into S (unknown top-level keys are errors).
template <class S>
S parse_settings(const Config& config) {
  S settings;
  SettingsReader reader(config);
  visit_fields(reader, settings);
  reader.finish();
  return settings;
}

/// The section `name` of `config` alone as S (a fragment, a checkpoint's stored config): the
/// section's keys are checked as parse_settings checks them, other top-level keys are ignored.
template <class S>
S parse_section(const Config& config, const char* name) {
  S settings;
  SettingsReader reader(config);
  reader.section(name, settings);
  return settings;
}

/// The settings as a YAML tree, every field present.
template <class S>
YAML::Node settings_to_yaml(const S& settings) {
  SettingsWriter writer;
  visit_fields(writer, const_cast<S&>(settings));  // the writer only reads
  return writer.node();
}

/// YAML text of a tree (block style, key order preserved).
std::string yaml_text(const YAML::Node& node);

}  // namespace hcp
