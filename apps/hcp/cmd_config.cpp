// hcp config show FILE [key=value ...]: prints the fully resolved configuration.
#include <iostream>

#include "command.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::cli {

void add_config_command(CLI::App& root, Commands& commands) {
  CLI::App* config = root.add_subcommand("config", "Inspect experiment configuration");
  config->require_subcommand(1);

  auto args = std::make_shared<ExperimentArgs>();
  auto raw = std::make_shared<bool>(false);
  CLI::App* show = config->add_subcommand(
      "show", "Print the fully resolved YAML (fragments composed, overrides applied, defaults "
              "filled in, validated)");
  add_experiment_args(*show, *args);
  show->add_flag("--composed", *raw,
                 "print the composed tree as written, without filling in defaults");
  commands.push_back({show, [args, raw] {
                        resolve_experiment_args(*args, /*file_optional=*/false);
                        const experiment::Experiment experiment =
                            experiment::load_experiment(args->file, args->overrides);
                        std::cout << (*raw ? experiment.config.to_yaml() : experiment.resolved_yaml());
                        return 0;
                      }});
}

}  // namespace hcp::cli
