// A subcommand of `hcp`: each cmd_*.cpp registers its CLI11 options and the function to run.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hcp/core/run_dir.h"

namespace hcp::experiment {
struct Experiment;
}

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

/// The arguments hcp was started with (after the program name), for `--nproc` to pass on.
void set_command_line(int argc, char** argv);
const std::vector<std::string>& command_line();

/// Adds the positional arguments to `app`.
void add_experiment_args(CLI::App& app, ExperimentArgs& args);

/// What the commands that read an experiment take: FILE key=value ..., and the checkpoints of
/// those that have --teacher, --student or --resume (each command adds its own options).
struct ExperimentCommandArgs {
  ExperimentArgs experiment;
  std::string teacher;  ///< --teacher CKPT
  std::string student;  ///< --student CKPT
  std::string resume;   ///< --resume RUN_OR_CKPT
  int nproc = 1;        ///< --nproc N: local data-parallel ranks
};

/// A subcommand that reads an experiment: its parser and the arguments it fills in.
struct ExperimentCommand {
  CLI::App* app = nullptr;
  std::shared_ptr<ExperimentCommandArgs> args;

  /// The Command that runs `body` on the parsed arguments; `body` returns the exit code.
  Command runs(std::function<int(ExperimentCommandArgs&)> body) const;
};

/// The --teacher / --student CKPT options a subcommand takes: their help texts, empty for none.
struct CheckpointOptions {
  std::string teacher;            ///< --teacher's help
  std::string student;            ///< --student's help
  bool teacher_required = false;  ///< --teacher must be given
};

/// Adds subcommand `name` of `parent` with the "FILE key=value ..." positionals and the
/// checkpoint options of `checkpoints`.
ExperimentCommand add_experiment_command(CLI::App& parent, const std::string& name,
                                         const std::string& description,
                                         const CheckpointOptions& checkpoints = {});

/// Splits positionals into the file and the overrides. A missing file becomes the default
/// experiment when `file_optional`, else a UsageError.
void resolve_experiment_args(ExperimentArgs& args, bool file_optional);

/// FILE + overrides (the file required): composed, filled in and validated.
experiment::Experiment load_experiment_args(ExperimentArgs& args);

/// A new run folder for `experiment` (run.root / name / timestamp): config.yaml holds the
/// resolved config, and the log is mirrored to log.txt.
RunDir open_run_folder(const experiment::Experiment& experiment);

/// The end of a command that wrote `run`: closes the log files and prints the folder as the last
/// line of stdout (what scripts read). Returns the exit code 0.
int finish_run(const RunDir& run);

/// The end of a command on a rank other than 0: closes the log files, prints nothing. Returns 0.
int finish_rank();

}  // namespace hcp::cli
