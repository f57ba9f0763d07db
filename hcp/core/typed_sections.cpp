#include "hcp/core/typed_sections.h"

#include <algorithm>

namespace hcp {
namespace {

std::vector<std::string> keys_of(const YAML::Node& node) {
  std::vector<std::string> out;
  for (const auto& kv : node) out.push_back(kv.first.as<std::string>());
  return out;
}

}  // namespace

std::vector<std::string> SectionTypes::keys(const std::string& type) const {
  const auto it = codecs_.find(type);
  if (it == codecs_.end()) return {};
  SettingsWriter writer;
  it->second.write(writer, nullptr);
  return keys_of(writer.node());
}

void SectionTypes::read(SettingsReader& reader, TypedSections& sections,
                        const std::string& chosen) const {
  for (const auto& [type, codec] : codecs_) codec.read(reader, type.c_str(), sections.value(type));
  // What is left is a typo (the caller's finish() says so) or a type's key in the flat form.
  for (const std::string& key : reader.unknown_keys()) {
    std::vector<std::string> owners;
    for (const auto& entry : codecs_) {
      const std::vector<std::string> own = keys(entry.first);
      if (std::find(own.begin(), own.end(), key) == own.end()) continue;
      if (entry.first == chosen)
        owners.insert(owners.begin(), entry.first);
      else
        owners.push_back(entry.first);
    }
    if (owners.empty()) continue;
    std::string where;
    for (const std::string& owner : owners) {
      where += (where.empty() ? "" : " or ") + reader.full_path(owner + "." + key);
    }
    reader.fail(key, "a key of type " + owners.front() + "'s own section: write it as " + where +
                         " (each type's keys sit in a section named after the type)");
  }
}

void SectionTypes::write(SettingsWriter& writer, const TypedSections& sections) const {
  for (const auto& entry : codecs_) write_chosen(writer, entry.first, sections);
}

void SectionTypes::write_chosen(SettingsWriter& writer, const std::string& type,
                                const TypedSections& sections) const {
  SettingsWriter own;
  write_fields(own, type, sections);
  if (own.node().size() > 0) writer.put(type, own.node());
}

void SectionTypes::write_fields(SettingsWriter& writer, const std::string& type,
                                const TypedSections& sections) const {
  const auto it = codecs_.find(type);
  if (it != codecs_.end()) it->second.write(writer, sections.find(type));
}

}  // namespace hcp
