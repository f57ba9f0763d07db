// What `hcp train` and `hcp distill` share: the experiment they run (a file, or the config stored
// in the checkpoint they resume) and the run folder they write into.
#pragma once

#include <spdlog/spdlog.h>

#include <filesystem>
#include <string>
#include <vector>

#include "command.h"
#include "hcp/core/run_dir.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::cli {

/// FILE + overrides; or, resuming without FILE, the config stored in `resume` + the overrides.
/// `extra` overrides come after the user's.
experiment::Experiment load_training_experiment(ExperimentArgs& args,
                                                const std::filesystem::path& resume,
                                                const std::vector<std::string>& extra = {});

/// A new run folder, or the one `resume` belongs to (RUN/checkpoints/step_N.ckpt or
/// RUN/<name>.ckpt); writes config.yaml and starts log.txt there.
RunDir open_training_run(const experiment::Experiment& experiment,
                         const std::filesystem::path& resume);

/// Applies the experiment's runtime and logs what is about to be trained ("training", ...).
Runtime start_training(const experiment::Experiment& experiment, const std::string& verb);

/// The common tail of `hcp train` and `hcp distill`: `train(inputs)` runs with `resume`, opening
/// the run folder through inputs.open_run once its inputs are checked (a refused input makes no
/// folder); then the result is logged and the folder printed. Returns the exit code.
template <class Inputs, class Train>
int train_in_run_folder(const experiment::Experiment& experiment,
                        const std::filesystem::path& resume, Inputs inputs, Train&& train) {
  inputs.resume_from = resume;
  RunDir run;
  inputs.open_run = [&] { return run = open_training_run(experiment, resume); };
  const auto result = train(inputs);
  spdlog::info("done: {} steps, loss {:.5f}, checkpoint {}", result.steps, result.last_loss,
               result.checkpoint.string());
  return finish_run(run);
}

}  // namespace hcp::cli
