// hcp train [FILE] [key=value ...] [--resume RUN_OR_CKPT]: trains the diffusion teacher.
#include "command.h"
#include "hcp/experiment/training_inputs.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/train/teacher_trainer.h"
#include "training_run.h"

namespace fs = std::filesystem;

namespace hcp::cli {

void add_train_command(CLI::App& root, Commands& commands) {
  const ExperimentCommand command = add_experiment_command(
      root, "train",
      "Train the diffusion teacher of an experiment (dataset, policy, train sections)");
  command.app->add_option(
      "--resume", command.args->resume,
      "continue a run folder (its newest checkpoint) or a checkpoint file exactly; "
      "without FILE, the checkpoint's own config is used");
  add_nproc_option(*command.app, *command.args);
  commands.push_back(command.runs([](ExperimentCommandArgs& args) {
    if (const auto code = run_as_local_ranks(args)) return *code;
    fs::path resume;
    if (!args.resume.empty()) resume = train::find_checkpoint(args.resume);
    const experiment::Experiment experiment = load_training_experiment(args.experiment, resume);
    const TrainingStart start = start_training(experiment, "training");
    return train_in_run_folder(experiment, start, resume,
                               experiment::teacher_train_inputs(experiment, start.runtime.device),
                               train::train_teacher);
  }));
}

}  // namespace hcp::cli
