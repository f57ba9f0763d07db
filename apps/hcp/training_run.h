// What `hcp train` and `hcp distill` share: the experiment they run (a file, or the config stored
// in the checkpoint they resume) and the run folder they write into.
#pragma once

#include <spdlog/spdlog.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "command.h"
#include "hcp/core/run_dir.h"
#include "hcp/core/runtime.h"
#include "hcp/distributed/process_group.h"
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

/// Where a training command runs: the applied runtime and the data-parallel group of the
/// launch environment (torchrun, Slurm; one process without one).
struct TrainingStart {
  Runtime runtime;
  std::shared_ptr<distributed::ProcessGroup> group;
  bool dist_verify = false;
};

/// Applies the experiment's runtime, joins the other ranks if any, and logs what is about to be
/// trained ("training", ...).
TrainingStart start_training(const experiment::Experiment& experiment, const std::string& verb);

/// `--nproc N` of hcp train / distill: N local ranks of this command (docs/distributed.md).
void add_nproc_option(CLI::App& app, ExperimentCommandArgs& args);
/// Runs the command as `args.nproc` local ranks and returns their exit code; std::nullopt when
/// --nproc is 1 (the command then runs in this process).
std::optional<int> run_as_local_ranks(const ExperimentCommandArgs& args);

/// The common tail of `hcp train` and `hcp distill`: `train(inputs)` runs with `resume`, opening
/// the run folder through inputs.open_run once its inputs are checked (a refused input makes no
/// folder); then the result is logged and the folder printed. Returns the exit code.
template <class Inputs, class Train>
int train_in_run_folder(const experiment::Experiment& experiment, const TrainingStart& start,
                        const std::filesystem::path& resume, Inputs inputs, Train&& train) {
  inputs.resume_from = resume;
  inputs.group = start.group;
  inputs.dist_verify = start.dist_verify;
  RunDir run;
  inputs.open_run = [&] { return run = open_training_run(experiment, resume); };
  const auto result = train(inputs);
  spdlog::info("done: {} steps, loss {:.5f}, checkpoint {}", result.steps, result.last_loss,
               result.checkpoint.string());
  if (start.group && !start.group->is_main()) return finish_rank();  // rank 0 prints the folder
  return finish_run(run);
}

}  // namespace hcp::cli
