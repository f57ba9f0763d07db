// hcp train [FILE] [key=value ...] [--resume RUN_OR_CKPT]: trains the diffusion teacher.
#include <spdlog/spdlog.h>

#include <iostream>

#include "command.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/runtime.h"
#include "hcp/core/text.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/train/checkpoint.h"
#include "hcp/train/teacher_trainer.h"

namespace fs = std::filesystem;

namespace hcp::cli {
namespace {

// The run folder a checkpoint belongs to: RUN/checkpoints/step_N.ckpt or RUN/teacher.ckpt.
RunDir run_of_checkpoint(const fs::path& checkpoint) {
  const fs::path parent = fs::absolute(checkpoint).parent_path();
  return RunDir{parent.filename() == "checkpoints" ? parent.parent_path() : parent};
}

}  // namespace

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
    const bool file_given =
        std::any_of(args->experiment.positional.begin(), args->experiment.positional.end(),
                    [](const std::string& a) { return !is_override(a); });
    Experiment experiment;
    if (!file_given && !resume.empty()) {
      for (const auto& a : args->experiment.positional) args->experiment.overrides.push_back(a);
      const train::Checkpoint checkpoint = train::Checkpoint::open(resume);
      experiment = load_experiment_text(checkpoint.info().config_yaml,
                                        resume.string() + " (stored config)",
                                        args->experiment.overrides);
    } else {
      resolve_experiment_args(args->experiment, /*file_optional=*/false);
      experiment = load_experiment(args->experiment.file, args->experiment.overrides);
    }
    const ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);
    spdlog::info("training '{}' (device {}, {} threads, seed {})", s.name, runtime.device.str(),
                 runtime.threads, runtime.seed);

    train::TeacherTrainInputs inputs;
    inputs.dataset = s.dataset;
    inputs.policy = s.policy;
    inputs.train = s.train;
    inputs.device = runtime.device;
    inputs.seed = runtime.seed;
    inputs.config_yaml = experiment.resolved_yaml();
    inputs.resume_from = resume;
    RunDir run;
    inputs.open_run = [&] {
      run = resume.empty() ? create_run_dir(s.run, s.name) : run_of_checkpoint(resume);
      write_file_atomic(run.config(), experiment.resolved_yaml());
      log_to_file(run.log());
      spdlog::info("run folder {}", run.path.string());
      return run;
    };
    const train::TrainResult result = train::train_teacher(inputs);
    spdlog::info("done: {} steps, loss {:.5f}, checkpoint {}", result.steps, result.last_loss,
                 result.checkpoint.string());
    close_log_files();
    std::cout << run.path.string() << "\n";
    return 0;
  }});
}

}  // namespace hcp::cli
