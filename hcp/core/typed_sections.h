// Settings that depend on a type chosen by name: one settings struct per registered type, each in
// its own section beside `type`, e.g.
//
//   env:     {type: avoiding, avoiding: {max_steps: 300}, pusht: {...}}
//   sampler: {type: ddim, num_inference_steps: 50, ddim: {eta: 0.5}}
//
// The one mechanism of envs (envs/env_settings.h) and samplers (hcp/policy/sampler.h): a
// SectionTypes lists each type's struct and reads and writes it, a TypedSections holds the values.
// Every registered type's section is read, whichever type is chosen, so that configs and sweeps
// can list several side by side; a stage key takes the chosen type's alone (write_chosen).
#pragma once

#include <any>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp {

/// The sections of one registry's types, by type name. A type without a value (or with a value
/// of another struct) reads as its struct's defaults.
class TypedSections {
 public:
  template <class T>
  const T& get(const std::string& type) const {
    const auto it = values_.find(type);
    const T* held = it == values_.end() ? nullptr : std::any_cast<T>(&it->second);
    static const T defaults{};
    return held ? *held : defaults;
  }
  /// The section of `type` as T to change in place (T's defaults first when it holds none).
  template <class T>
  T& get(const std::string& type) {
    std::any& value = values_[type];
    if (!std::any_cast<T>(&value)) value = T{};
    return *std::any_cast<T>(&value);
  }
  template <class T>
  void set(const std::string& type, T value) {
    values_[type] = std::move(value);
  }
  /// The raw value of `type` (empty when none was set or read): for SectionTypes.
  std::any& value(const std::string& type) { return values_[type]; }
  const std::any* find(const std::string& type) const {
    const auto it = values_.find(type);
    return it == values_.end() ? nullptr : &it->second;
  }

 private:
  std::map<std::string, std::any> values_;
};

/// The section struct of each registered type of one registry, and how it is read and written.
class SectionTypes {
 public:
  /// Registers `Settings` (a visit_fields struct) as the section of `type`, replacing an earlier
  /// one. A struct without fields has no section in written configs (it accepts an empty one).
  template <class Settings>
  void add(const std::string& type) {
    Codec codec;
    codec.read = [](SettingsReader& r, const char* key, std::any& value) {
      if (!std::any_cast<Settings>(&value)) value = Settings{};
      r.section(key, *std::any_cast<Settings>(&value));
    };
    codec.write = [](SettingsWriter& w, const std::any* value) {
      const Settings* held = value ? std::any_cast<Settings>(value) : nullptr;
      Settings copy = held ? *held : Settings{};  // the writer takes its values by reference
      visit_fields(w, copy);
    };
    codecs_[type] = std::move(codec);
  }
  /// The keys of `type`'s struct, in field order (empty for an unknown type).
  std::vector<std::string> keys(const std::string& type) const;

  /// Reads every registered type's section present in `reader`'s mapping (`<type>: {...}`).
  /// A key of a type's struct written beside them, where the section should be (the flat form
  /// `sampler: {type: ddim, eta: 0.5}`), is refused with the key's place: "sampler.eta: ...
  /// write it as sampler.ddim.eta". `chosen` (the `type` read) is the one named first.
  void read(SettingsReader& reader, TypedSections& sections, const std::string& chosen) const;
  /// Writes the section of every registered type that has fields, in type order.
  void write(SettingsWriter& writer, const TypedSections& sections) const;
  /// Writes `type`'s section alone, as `<type>: {...}` (nothing for a type without fields).
  void write_chosen(SettingsWriter& writer, const std::string& type,
                    const TypedSections& sections) const;
  /// Writes the fields of `type`'s section into `writer`'s own mapping, without the section.
  void write_fields(SettingsWriter& writer, const std::string& type,
                    const TypedSections& sections) const;

 private:
  struct Codec {
    std::function<void(SettingsReader&, const char*, std::any&)> read;
    std::function<void(SettingsWriter&, const std::any*)> write;  ///< the fields, flat
  };
  std::map<std::string, Codec> codecs_;
};

}  // namespace hcp
