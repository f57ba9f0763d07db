// hcp config show FILE [key=value ...]: prints the fully resolved configuration.
#include <iostream>

#include "command.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::cli {

void add_config_command(CLI::App& root, Commands& commands) {
  CLI::App* config = root.add_subcommand("config", "Inspect experiment configuration");
  config->require_subcommand(1);

  const ExperimentCommand show = add_experiment_command(
      *config, "show",
      "Print the fully resolved YAML (fragments composed, overrides applied, defaults filled in, "
      "validated)");
  auto raw = std::make_shared<bool>(false);
  show.app->add_flag("--composed", *raw,
                     "print the composed tree as written, without filling in defaults");
  commands.push_back({show.app, [args = show.args, raw] {
                        const experiment::Experiment experiment =
                            load_experiment_args(args->experiment);
                        std::cout << (*raw ? experiment.config.to_yaml() : experiment.resolved_yaml());
                        return 0;
                      }});
}

}  // namespace hcp::cli
