#include "command.h"

#include <iostream>

#include "hcp/core/atomic_file.h"
#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::cli {
namespace {

std::vector<std::string>& stored_command_line() {
  static std::vector<std::string> arguments;
  return arguments;
}

}  // namespace

void set_command_line(int argc, char** argv) {
  stored_command_line().assign(argv + 1, argv + argc);
}

const std::vector<std::string>& command_line() { return stored_command_line(); }

void add_experiment_args(CLI::App& app, ExperimentArgs& args) {
  app.add_option("args", args.positional,
                 "experiment file (YAML), then key.path=value overrides (YAML-typed values)");
}

ExperimentCommand add_experiment_command(CLI::App& parent, const std::string& name,
                                         const std::string& description,
                                         const CheckpointOptions& checkpoints) {
  ExperimentCommand command{parent.add_subcommand(name, description),
                            std::make_shared<ExperimentCommandArgs>()};
  add_experiment_args(*command.app, command.args->experiment);
  if (!checkpoints.teacher.empty()) {
    CLI::Option* teacher =
        command.app->add_option("--teacher", command.args->teacher, checkpoints.teacher);
    if (checkpoints.teacher_required) teacher->required();
  }
  if (!checkpoints.student.empty()) {
    command.app->add_option("--student", command.args->student, checkpoints.student);
  }
  return command;
}

Command ExperimentCommand::runs(std::function<int(ExperimentCommandArgs&)> body) const {
  return {app, [args = args, body = std::move(body)] { return body(*args); }};
}

void resolve_experiment_args(ExperimentArgs& args, bool file_optional) {
  args.file.clear();
  args.overrides.clear();
  for (const auto& argument : args.positional) {
    if (is_override(argument)) {
      args.overrides.push_back(argument);
    } else if (args.file.empty() && args.overrides.empty()) {
      args.file = argument;
    } else if (argument.find('=') != std::string::npos) {
      throw UsageError("'" + argument + "' is not a valid key.path=value override");
    } else {
      throw UsageError("unexpected argument '" + argument +
                       "': give one experiment file, then key.path=value overrides");
    }
  }
  if (args.file.empty()) {
    if (!file_optional) throw UsageError("missing experiment file (FILE.yaml)");
    args.file = experiment::default_experiment_file();
  }
}

experiment::Experiment load_experiment_args(ExperimentArgs& args) {
  resolve_experiment_args(args, /*file_optional=*/false);
  return experiment::load_experiment(args.file, args.overrides);
}

RunDir open_run_folder(const experiment::Experiment& experiment) {
  RunDir run = create_run_dir(experiment.settings.run, experiment.settings.name);
  write_file_atomic(run.config(), experiment.resolved_yaml());
  log_to_file(run.log());
  return run;
}

int finish_rank() {
  close_log_files();
  return 0;
}

int finish_run(const RunDir& run) {
  close_log_files();
  std::cout << run.path.string() << "\n";
  return 0;
}

}  // namespace hcp::cli
