#include "command.h"

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::cli {

void add_experiment_args(CLI::App& app, ExperimentArgs& args) {
  app.add_option("args", args.positional,
                 "experiment file (YAML), then key.path=value overrides (YAML-typed values)");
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

}  // namespace hcp::cli
