// A subcommand of `hcp`: each cmd_*.cpp registers its CLI11 options and the function to run.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace hcp::cli {

struct Command {
  CLI::App* app = nullptr;  ///< the (sub)command's parser; selected when app->parsed()
  std::function<int()> run;  ///< returns the exit code; throws hcp::Error on failure
};

using Commands = std::vector<Command>;

void add_run_command(CLI::App& root, Commands& commands);
void add_config_command(CLI::App& root, Commands& commands);
void add_version_command(CLI::App& root, Commands& commands);
#ifdef HCP_WITH_HDF5
void add_import_command(CLI::App& root, Commands& commands);
void add_info_command(CLI::App& root, Commands& commands);
void add_train_command(CLI::App& root, Commands& commands);
void add_bench_command(CLI::App& root, Commands& commands);
void add_collect_command(CLI::App& root, Commands& commands);
void add_distill_command(CLI::App& root, Commands& commands);
void add_eval_command(CLI::App& root, Commands& commands);
void add_export_command(CLI::App& root, Commands& commands);
void add_switch_time_command(CLI::App& root, Commands& commands);
void add_replay_command(CLI::App& root, Commands& commands);
#endif

/// Positional "FILE key=value ..." arguments of commands that read an experiment file.
struct ExperimentArgs {
  std::vector<std::string> positional;
  std::string file;                    ///< resolved after parsing
  std::vector<std::string> overrides;  ///< resolved after parsing
};

/// Adds the positional arguments to `app`.
void add_experiment_args(CLI::App& app, ExperimentArgs& args);

/// Splits positionals into the file and the overrides. A missing file becomes the default
/// experiment when `file_optional`, else a UsageError.
void resolve_experiment_args(ExperimentArgs& args, bool file_optional);

}  // namespace hcp::cli
