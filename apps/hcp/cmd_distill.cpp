// hcp distill FILE.yaml --teacher CKPT [--resume RUN_OR_CKPT] [key=value ...]: distils the
// consistency student from a frozen teacher with CTM + DSM (docs/method.md).
#include <spdlog/spdlog.h>

#include <iostream>

#include "command.h"
#include "training_run.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/training_inputs.h"
#include "hcp/train/checkpoint.h"
#include "hcp/train/distill_trainer.h"
#include "hcp/train/teacher_trainer.h"

namespace fs = std::filesystem;

namespace hcp::cli {

void add_distill_command(CLI::App& root, Commands& commands) {
  struct Args {
    ExperimentArgs experiment;
    std::string teacher;
    std::string resume;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "distill", "Distil the consistency student from a trained teacher (CTM + DSM; the "
                 "dataset, policy, sampler and distill sections)");
  add_experiment_args(*app, args->experiment);
  app->add_option("--teacher", args->teacher, "the teacher checkpoint (hcp train's teacher.ckpt)");
  app->add_option("--resume", args->resume,
                  "continue a distillation run folder (its newest checkpoint) or a student "
                  "checkpoint exactly; without FILE, the checkpoint's own config is used");
  commands.push_back({app, [args] {
    const fs::path resume = args->resume.empty() ? fs::path() : train::find_checkpoint(args->resume);
    if (resume.empty() && args->teacher.empty()) {
      throw UsageError("hcp distill needs --teacher CKPT (or --resume RUN_OR_CKPT)");
    }
    std::vector<std::string> extra;
    if (!args->teacher.empty()) {  // recorded in the resolved config (and so in every checkpoint)
      extra.push_back("distill.teacher=\"" + fs::absolute(args->teacher).string() + "\"");
    }
    const experiment::Experiment experiment =
        load_training_experiment(args->experiment, resume, extra);
    const experiment::ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);
    spdlog::info("distilling '{}' (device {}, {} threads, seed {})", s.name, runtime.device.str(),
                 runtime.threads, runtime.seed);

    train::DistillInputs inputs = experiment::distill_inputs(experiment, runtime.device);
    inputs.teacher = args->teacher;
    inputs.resume_from = resume;
    if (!resume.empty() && !args->teacher.empty()) {
      spdlog::warn("--teacher is ignored on resume: the student checkpoint holds its teacher");
    }
    RunDir run;
    inputs.open_run = [&] { return run = open_training_run(experiment, resume); };
    const train::DistillResult result = train::distill_student(inputs);
    spdlog::info("done: {} steps, loss {:.5f}, checkpoint {}", result.steps, result.last_loss,
                 result.checkpoint.string());
    close_log_files();
    std::cout << run.path.string() << "\n";
    return 0;
  }});
}

}  // namespace hcp::cli
