#include "envs/env_registry.h"

#include <map>
#include <mutex>
#include <utility>

#include "envs/avoiding/register_avoiding.h"
#include "envs/pusht/register_pusht.h"
#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace hcp::envs {
namespace {

struct Registered {
  EnvFactory factory;  ///< empty functions where the build lacks the env
  std::string description;
  std::string needs;   ///< "" when the build has the env
};

struct Registry {
  std::mutex mutex;
  std::map<std::string, Registered> envs;
  SectionTypes sections;  ///< env.<type>, for every registered type
};

Registry& registry() {
  static Registry instance;
  return instance;
}

EnvFactory find(const std::string& type) {
  register_builtin_envs();
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.envs.find(type);
  if (it != r.envs.end() && it->second.needs.empty()) return it->second.factory;
  std::vector<std::string> known;
  for (const auto& [name, entry] : r.envs) {
    if (entry.needs.empty()) known.push_back(name);
  }
  std::string message = "env.type: unknown env '" + type + "' (this build has: " +
                        (known.empty() ? std::string("none") : join(known, ", ")) + ")";
  if (it != r.envs.end()) message += "; " + type + " needs " + it->second.needs;
  throw ConfigError(message);
}

void add(const std::string& type, Registered entry) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.envs[type] = std::move(entry);
}

}  // namespace

void register_env(const std::string& type, EnvFactory factory, const std::string& description) {
  HCP_CHECK(static_cast<bool>(factory.make_env), "register_env: '" << type << "' has no make_env");
  add(type, {std::move(factory), description, ""});
}

void register_unavailable_env(const std::string& type, const std::string& description,
                              const std::string& needs) {
  HCP_CHECK(!needs.empty(), "register_unavailable_env: '" << type << "' names nothing it needs");
  add(type, {EnvFactory{}, description, needs});
}

void add_env_section(const std::string& type, const std::function<void(SectionTypes&)>& add) {
  HCP_CHECK(static_cast<bool>(add), "add_env_section: '" << type << "' adds nothing");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  add(r.sections);
}

SectionTypes env_section_types() {
  register_builtin_envs();
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.sections;
}

void visit_env_sections(SettingsReader& reader, EnvSettings& settings) {
  env_section_types().read(reader, settings.sections, settings.type);
}

void visit_env_sections(SettingsWriter& writer, EnvSettings& settings) {
  env_section_types().write(writer, settings.sections);
}

std::string env_key_yaml(const EnvSettings& settings) {
  std::string type = settings.type;  // the writer takes its values by reference
  SettingsWriter writer;
  writer.field("type", type);
  env_section_types().write_chosen(writer, settings.type, settings.sections);
  return yaml_text(writer.node());
}

void register_builtin_envs() {
  static std::once_flag once;
  std::call_once(once, [] {
    avoiding::register_avoiding();  // one line per env folder (envs/<name>/register_<name>.h)
    pusht::register_pusht();
  });
}

std::unique_ptr<task::Env> make_env(const EnvSettings& settings) {
  return find(settings.type).make_env(settings);
}

std::unique_ptr<task::Expert> make_expert(const EnvSettings& settings) {
  const EnvFactory factory = find(settings.type);
  if (!factory.make_expert) {
    throw ConfigError("env.type: env '" + settings.type +
                      "' has no expert to collect demonstrations with; set dataset.path to a "
                      "recorded dataset instead");
  }
  return factory.make_expert(settings);
}

std::unique_ptr<task::ModeLabeller> make_labeller(const EnvSettings& settings) {
  const EnvFactory factory = find(settings.type);
  if (!factory.make_labeller) return std::make_unique<task::OneModeLabeller>();
  return factory.make_labeller(settings);
}

std::vector<std::string> env_types() {
  std::vector<std::string> types;
  for (const EnvEntry& entry : env_entries()) {
    if (entry.needs.empty()) types.push_back(entry.type);
  }
  return types;
}

std::vector<EnvEntry> env_entries() {
  register_builtin_envs();
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<EnvEntry> entries;
  for (const auto& [name, entry] : r.envs) {
    entries.push_back({name, entry.description, entry.needs,
                       static_cast<bool>(entry.factory.make_expert),
                       static_cast<bool>(entry.factory.make_labeller)});
  }
  return entries;
}

std::string env_types_help() {
  std::vector<std::string> available;
  std::string missing;
  for (const EnvEntry& entry : env_entries()) {
    if (!entry.needs.empty()) {
      missing += "; " + entry.type + " needs " + entry.needs;
    } else {
      available.push_back(entry.description.empty() ? entry.type
                                                    : entry.type + " (" + entry.description + ")");
    }
  }
  std::string text;
  for (size_t i = 0; i < available.size(); ++i) {
    if (i > 0) text += i + 1 == available.size() ? " or " : ", ";
    text += available[i];
  }
  return (text.empty() ? std::string("none in this build") : text) + missing;
}

}  // namespace hcp::envs
