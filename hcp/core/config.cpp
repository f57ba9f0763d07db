#include "hcp/core/config.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "hcp/core/embedded_files.h"
#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace fs = std::filesystem;

namespace hcp {

std::string Origin::str() const { return line > 0 ? file + ":" + std::to_string(line) : file; }

Config::Config(YAML::Node root, std::map<std::string, Origin> origins, std::string source)
    : root_(std::move(root)), origins_(std::move(origins)), source_(std::move(source)) {}

Origin Config::origin_of(const std::string& path) const {
  std::string p = path;
  while (!p.empty()) {
    const auto it = origins_.find(p);
    if (it != origins_.end()) return it->second;
    const auto dot = p.rfind('.');
    p = dot == std::string::npos ? std::string() : p.substr(0, dot);
  }
  return Origin{source_, 0};
}

std::string Config::to_yaml() const {
  YAML::Emitter out;
  out << root_;
  return std::string(out.c_str()) + "\n";
}

bool is_override(const std::string& argument) {
  static const std::regex pattern(R"(^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*=.*$)",
                                  std::regex::extended);
  return std::regex_match(argument, pattern);
}

namespace {

constexpr const char* kEmbeddedPrefix = "embedded:";

/// One YAML source: a file on disk or an embedded copy.
struct Source {
  std::string display;  ///< how errors name it
  fs::path path;        ///< disk path, or repository-relative path when embedded
  bool embedded = false;
  std::string text;
};

std::string join_path(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

std::string node_kind(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map: return "a mapping";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Null: return "nothing";
    default: return "'" + node.Scalar() + "'";
  }
}

int line_of(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.is_null() ? 0 : mark.line + 1;
}

// Refuses a key that a mapping holds twice, anywhere in `node`: YAML leaves the choice between
// the two values to the parser (yaml-cpp keeps both and `node[key]` finds the first), so one of
// them would be ignored without a word. `where` prefixes the message ("file.yaml:12: ").
// Aliases are followed, so it also refuses what no config can be: an alias inside the mapping
// or list it names (a cycle, which every later walk would follow forever; found by fuzzing), and
// aliases of aliases that expand past a million nodes (the "billion laughs").
struct KeyCheck {
  const std::function<std::string(int)>& where;
  std::vector<YAML::Node> ancestors;  // the mappings and lists above the current node
  std::size_t visited = 0;
};

void check_unique_keys(const YAML::Node& node, KeyCheck& check) {
  constexpr std::size_t kMaxNodes = 1000000;
  if (++check.visited > kMaxNodes) {
    throw ConfigError(check.where(line_of(node)) +
                      "the document expands to more than a million nodes (aliases of aliases?)");
  }
  if (!node.IsMap() && !node.IsSequence()) return;
  for (const YAML::Node& above : check.ancestors) {
    if (above.is(node)) {
      throw ConfigError(check.where(line_of(node)) +
                        "an alias refers to a mapping or list that contains it (a cycle)");
    }
  }
  check.ancestors.push_back(node);
  if (node.IsMap()) {
    std::map<std::string, int> seen;  // key -> line of its first occurrence
    for (const auto& item : node) {
      if (item.first.IsScalar()) {
        const auto [it, fresh] = seen.emplace(item.first.Scalar(), line_of(item.first));
        if (!fresh) {
          throw ConfigError(check.where(line_of(item.first)) + "duplicate key '" + it->first +
                            "' (first at line " + std::to_string(it->second) + ")");
        }
      } else {
        check_unique_keys(item.first, check);
      }
      check_unique_keys(item.second, check);
    }
  } else {
    for (const auto& item : node) check_unique_keys(item, check);
  }
  check.ancestors.pop_back();
}

void check_unique_keys(const YAML::Node& node, const std::function<std::string(int)>& where) {
  KeyCheck check{where, {}, 0};
  check_unique_keys(node, check);
}

Source read_disk_source(const fs::path& path, const std::string& context) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw ConfigError(context + "config file '" + path.string() + "' not found");
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in && !in.eof()) throw ConfigError(context + "cannot read config file '" + path.string() + "'");
  return Source{path.string(), path, false, text.str()};
}

Source embedded_source(const std::string& relative, const std::string& context) {
  const std::string normal = fs::path(relative).lexically_normal().generic_string();
  const std::string* text = find_embedded_file(normal);
  if (!text) {
    std::vector<std::string> all = embedded_file_paths();
    throw ConfigError(context + "no embedded config '" + normal + "'" + did_you_mean(normal, all));
  }
  return Source{normal + " (embedded)", fs::path(normal), true, *text};
}

/// Fragment names ("env/avoiding") available below a configs/ folder.
void list_fragments(const fs::path& dir, std::set<std::string>& names) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (it->path().extension() == ".yaml") {
      names.insert(fs::relative(it->path(), dir).replace_extension().generic_string());
    }
  }
}

class Composer {
 public:
  explicit Composer(const ConfigSearch& search) : search_(search) {}

  /// Merges `source` (after its own defaults) into `into`.
  void compose(const Source& source, YAML::Node& into) {
    if (std::find(stack_.begin(), stack_.end(), source.display) != stack_.end()) {
      throw ConfigError(source.display + ": defaults form a cycle: " + join(stack_, " -> ") +
                        " -> " + source.display);
    }
    stack_.push_back(source.display);
    const YAML::Node body = parse(source);
    if (const YAML::Node defaults = body["defaults"]) {
      const std::string where = source.display + ":" + std::to_string(line_of(defaults)) + ": ";
      if (!defaults.IsSequence()) {
        throw ConfigError(where + "defaults: expected a list of fragment names, got " +
                          node_kind(defaults));
      }
      for (const YAML::Node& entry : defaults) {
        if (!entry.IsScalar()) {
          throw ConfigError(where + "defaults: expected a fragment name, got " + node_kind(entry));
        }
        compose(resolve(entry.Scalar(), source, source.display + ":" +
                                                    std::to_string(line_of(entry)) + ": "),
                into);
      }
    }
    for (const auto& item : body) {
      const std::string key = item.first.Scalar();
      if (key == "defaults") continue;
      merge_value(into, key, item.second, "", source.display);
    }
    stack_.pop_back();
  }

  void apply_override(const std::string& argument, YAML::Node& root) {
    const std::string context = "command line '" + argument + "': ";
    const auto eq = argument.find('=');
    if (!is_override(argument)) {
      throw ConfigError(context + "expected key.path=value");
    }
    const std::string key = argument.substr(0, eq);
    const std::string text = argument.substr(eq + 1);
    if (text.empty()) throw ConfigError(context + "missing value after '='");
    if (key == "defaults" || key.rfind("defaults.", 0) == 0) {
      throw ConfigError(context + "defaults cannot be overridden; edit the file instead");
    }
    YAML::Node value;
    try {
      value = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw ConfigError(context + "value is not valid YAML: " + e.msg);
    }
    check_unique_keys(value, [&](int) { return context; });
    std::vector<std::string> parts;
    std::stringstream keys(key);
    for (std::string part; std::getline(keys, part, '.');) parts.push_back(part);
    YAML::Node node = root;
    std::string path;
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      path = join_path(path, parts[i]);
      const YAML::Node& const_node = node;
      const YAML::Node existing = const_node[parts[i]];
      if (!existing || existing.IsNull()) {
        node[parts[i]] = YAML::Node(YAML::NodeType::Map);
        // A section the override made: an unknown key there is the command line's, not the file's.
        origins[path] = Origin{"command line '" + argument + "'", 0};
      } else if (!existing.IsMap()) {
        throw ConfigError(context + "'" + path + "' is a value (" + node_kind(existing) +
                          "), not a section");
      }
      const YAML::Node child = node[parts[i]];
      node.reset(child);  // rebind (operator= on a YAML::Node would assign the value)
    }
    merge_value(node, parts.back(), value, path, "command line '" + argument + "'", true);
  }

  std::map<std::string, Origin> origins;

 private:
  YAML::Node parse(const Source& source) {
    YAML::Node node;
    try {
      node = YAML::Load(source.text);
    } catch (const YAML::ParserException& e) {
      throw ConfigError(source.display + ":" + std::to_string(e.mark.line + 1) + ":" +
                        std::to_string(e.mark.column + 1) + ": invalid YAML: " + e.msg);
    } catch (const YAML::Exception& e) {
      throw ConfigError(source.display + ": invalid YAML: " + e.msg);
    }
    if (node.IsNull()) return YAML::Node(YAML::NodeType::Map);
    check_unique_keys(node,
                      [&](int line) { return source.display + ":" + std::to_string(line) + ": "; });
    if (!node.IsMap()) {
      throw ConfigError(source.display + ":" + std::to_string(line_of(node)) +
                        ": expected a mapping of settings at the top level, got " + node_kind(node));
    }
    for (const auto& item : node) {
      if (!item.first.IsScalar()) {
        throw ConfigError(source.display + ":" + std::to_string(line_of(item.first)) +
                          ": keys must be plain names");
      }
    }
    return node;
  }

  Source resolve(const std::string& name, const Source& from, const std::string& context) {
    if (name.size() > 5 && name.compare(name.size() - 5, 5, ".yaml") == 0) {
      if (from.embedded) return embedded_source((from.path.parent_path() / name).string(), context);
      return read_disk_source(from.path.parent_path() / name, context);
    }
    const std::string relative = name + ".yaml";
    std::vector<fs::path> dirs;
    if (!from.embedded) {
      std::error_code ec;
      fs::path dir = fs::absolute(from.path, ec).parent_path();
      while (true) {
        if (fs::is_directory(dir / "configs", ec)) dirs.push_back(dir / "configs");
        if (dir == dir.root_path() || dir.empty()) break;
        dir = dir.parent_path();
      }
    }
    dirs.insert(dirs.end(), search_.extra_dirs.begin(), search_.extra_dirs.end());
    if (search_.use_environment) {
      if (const char* env = std::getenv("HCP_CONFIG_PATH")) {
        std::stringstream list(env);
        for (std::string dir; std::getline(list, dir, ':');) {
          if (!dir.empty()) dirs.emplace_back(dir);
        }
      }
    }
    std::error_code ec;
    for (const auto& dir : dirs) {
      if (fs::is_regular_file(dir / relative, ec)) return read_disk_source(dir / relative, context);
    }
    const std::string embedded_name = "configs/" + relative;
    if (search_.use_embedded && find_embedded_file(embedded_name)) {
      return embedded_source(embedded_name, context);
    }
    std::set<std::string> known;
    std::vector<std::string> searched;
    for (const auto& dir : dirs) {
      list_fragments(dir, known);
      searched.push_back(dir.string());
    }
    if (search_.use_embedded) {
      searched.push_back("embedded configs");
      for (const auto& path : embedded_file_paths()) {
        if (path.rfind("configs/", 0) == 0) {
          known.insert(fs::path(path.substr(8)).replace_extension().generic_string());
        }
      }
    }
    throw ConfigError(context + "defaults: fragment '" + name + "' not found" +
                      did_you_mean(name, {known.begin(), known.end()}) + " (searched " +
                      (searched.empty() ? std::string("nothing") : join(searched, ", ")) + ")");
  }

  /// into[key] = value, merging recursively when both are mappings.
  void merge_value(YAML::Node& into, const std::string& key, const YAML::Node& value,
                   const std::string& prefix, const std::string& file, bool from_command_line = false) {
    const std::string path = join_path(prefix, key);
    const YAML::Node& const_into = into;
    YAML::Node existing = const_into[key];
    if (existing && existing.IsMap() && value.IsMap()) {
      for (const auto& item : value) {
        merge_value(existing, item.first.Scalar(), item.second, path, file, from_command_line);
      }
      return;
    }
    erase_origins(path);
    into[key] = YAML::Clone(value);
    record_origins(value, path, file, from_command_line);
  }

  void record_origins(const YAML::Node& value, const std::string& path, const std::string& file,
                      bool from_command_line) {
    origins[path] = Origin{file, from_command_line ? 0 : line_of(value)};
    if (value.IsMap()) {
      for (const auto& item : value) {
        record_origins(item.second, join_path(path, item.first.Scalar()), file, from_command_line);
      }
    }
  }

  void erase_origins(const std::string& path) {
    for (auto it = origins.lower_bound(path); it != origins.end();) {
      if (it->first == path || it->first.rfind(path + ".", 0) == 0) {
        it = origins.erase(it);
      } else if (it->first.compare(0, path.size(), path) == 0) {
        ++it;  // e.g. "run_x" after "run": same prefix, different key
      } else {
        break;
      }
    }
  }

  const ConfigSearch& search_;
  std::vector<std::string> stack_;
};

Config compose(const Source& source, const std::vector<std::string>& overrides,
               const ConfigSearch& search) {
  Composer composer(search);
  YAML::Node root(YAML::NodeType::Map);
  composer.compose(source, root);
  for (const auto& argument : overrides) composer.apply_override(argument, root);
  return Config(root, std::move(composer.origins), source.display);
}

}  // namespace

Config load_config(const std::string& file, const std::vector<std::string>& overrides,
                   const ConfigSearch& search) {
  if (file.rfind(kEmbeddedPrefix, 0) == 0) {
    return compose(embedded_source(file.substr(std::string(kEmbeddedPrefix).size()), ""),
                   overrides, search);
  }
  return compose(read_disk_source(file, ""), overrides, search);
}

Config load_config_text(const std::string& text, const std::string& source,
                        const std::vector<std::string>& overrides, const ConfigSearch& search) {
  return compose(Source{source, fs::path(source), false, text}, overrides, search);
}

}  // namespace hcp
