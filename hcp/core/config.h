// Experiment configuration: YAML files composed from fragments, plus command-line overrides.
//
// Composition rules (docs/configuration.md):
//  * `defaults: [env/avoiding, policy/unet_small]` names fragments, each a YAML file
//    `configs/<name>.yaml`; an entry ending in ".yaml" is a path relative to the including file.
//    Fragments may have their own `defaults`. Fragments are merged in order, then the file itself,
//    so later entries and the file override earlier ones.
//  * Merging is recursive for mappings; a scalar or a list replaces what was there.
//  * Overrides `a.b.c=value` are applied last; the value is parsed as YAML (`[1,2]`, `true`,
//    `1e-4`, `"text"`).
// Fragment search order: a `configs/` folder in the including file's folder or any ancestor of it,
// then each folder of $HCP_CONFIG_PATH (colon-separated), then the copy embedded in the binary.
//
// Every value remembers where it was set (file and line, or the override), so that the typed
// settings parsers (settings_io.h) can report errors as "file:line: key.path: problem".
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace hcp {

/// Where a configuration value was set.
struct Origin {
  std::string file;  ///< path as given, "<command line>" for overrides
  int line = 0;      ///< 1-based; 0 when unknown
  std::string str() const;  ///< "file:line", or "file" when the line is unknown
};

/// A fully composed configuration tree with the origin of every value.
class Config {
 public:
  Config() = default;
  Config(YAML::Node root, std::map<std::string, Origin> origins, std::string source);

  /// The composed tree (a mapping); `defaults` has been consumed.
  const YAML::Node& root() const { return root_; }
  /// The experiment file the tree was loaded from.
  const std::string& source() const { return source_; }
  /// Where `path` ("runtime.threads", "" for the root) was set; falls back to the nearest
  /// ancestor that has an origin, then to the experiment file.
  Origin origin_of(const std::string& path) const;
  /// The tree as YAML text (key order preserved).
  std::string to_yaml() const;

 private:
  YAML::Node root_{YAML::NodeType::Map};
  std::map<std::string, Origin> origins_;
  std::string source_;
};

/// How fragments named in `defaults` are found.
struct ConfigSearch {
  std::vector<std::filesystem::path> extra_dirs;  ///< searched after ancestor configs/ folders
  bool use_environment = true;                    ///< also search $HCP_CONFIG_PATH
  bool use_embedded = true;                       ///< finally the copies compiled into the binary
};

/// Loads `file` (a path, or "embedded:<name>" for a file compiled into the binary), composes its
/// defaults and applies `overrides`. Throws ConfigError with file, line and key on bad input.
Config load_config(const std::string& file, const std::vector<std::string>& overrides = {},
                   const ConfigSearch& search = {});

/// Same, from YAML text; `source` names it in errors and is the base for relative fragments.
Config load_config_text(const std::string& text, const std::string& source,
                        const std::vector<std::string>& overrides = {},
                        const ConfigSearch& search = {});

/// True for a "key.path=value" command-line argument.
bool is_override(const std::string& argument);

}  // namespace hcp
