// hcp train [FILE] [key=value ...] [--resume RUN_OR_CKPT]: trains the diffusion teacher.
#include <spdlog/spdlog.h>

#include <iostream>

#include "command.h"
#include "training_run.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/runtime.h"
#include "hcp/core/text.h"
#include "hcp/experiment/training_inputs.h"
#include "hcp/train/checkpoint.h"
#include "hcp/train/teacher_trainer.h"

namespace fs = std::filesystem;

namespace hcp::cli {

void add_train_command(CLI::App& root, Commands& commands) {
  struct Args {
    ExperimentArgs experiment;
    std::string resume;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "train", "Train the diffusion teacher of an experiment (dataset, policy, train sections)");
  add_experiment_args(*app, args->experiment);
  app->add_option("--resume", args->resume,
                  "continue a run folder (its newest checkpoint) or a checkpoint file exactly; "
                  "without FILE, the checkpoint's own config is used");
  commands.push_back({app, [args] {
    fs::path resume;
    if (!args->resume.empty()) resume = train::find_checkpoint(args->resume);
    const experiment::Experiment experiment = load_training_experiment(args->experiment, resume);
    const experiment::ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);
    spdlog::info("training '{}' (device {}, {} threads, seed {})", s.name, runtime.device.str(),
                 runtime.threads, runtime.seed);

    train::TeacherTrainInputs inputs = experiment::teacher_train_inputs(experiment, runtime.device);
    inputs.resume_from = resume;
    RunDir run;
    inputs.open_run = [&] { return run = open_training_run(experiment, resume); };
    const train::TrainResult result = train::train_teacher(inputs);
    spdlog::info("done: {} steps, loss {:.5f}, checkpoint {}", result.steps, result.last_loss,
                 result.checkpoint.string());
    close_log_files();
    std::cout << run.path.string() << "\n";
    return 0;
  }});
}

}  // namespace hcp::cli
