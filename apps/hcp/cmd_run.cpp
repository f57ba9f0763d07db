// hcp run [FILE] [key=value ...]: runs an experiment's stages into a new run folder.
#include <iostream>

#include "command.h"
#include "hcp/experiment/pipeline.h"

namespace hcp::cli {

void add_run_command(CLI::App& root, Commands& commands) {
  auto args = std::make_shared<ExperimentArgs>();
  CLI::App* app = root.add_subcommand(
      "run", "Run an experiment file (default: experiments/quickstart.yaml) into a run folder");
  add_experiment_args(*app, *args);
  commands.push_back({app, [args] {
                        resolve_experiment_args(*args, /*file_optional=*/true);
                        const Experiment experiment = load_experiment(args->file, args->overrides);
                        const PipelineResult result = run_pipeline(experiment);
                        std::cout << result.run.path.string() << "\n";  // for scripts
                        return 0;
                      }});
}

}  // namespace hcp::cli
