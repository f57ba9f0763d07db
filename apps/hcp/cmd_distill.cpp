// hcp distill FILE.yaml --teacher CKPT [--resume RUN_OR_CKPT] [key=value ...]: distils the
// consistency student from a frozen teacher with CTM + DSM (docs/method.md).
#include <spdlog/spdlog.h>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/experiment/training_inputs.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/train/distill_trainer.h"
#include "training_run.h"

namespace fs = std::filesystem;

namespace hcp::cli {

void add_distill_command(CLI::App& root, Commands& commands) {
  const ExperimentCommand command = add_experiment_command(
      root, "distill",
      "Distil the consistency student from a trained teacher (CTM + DSM; the dataset, policy, "
      "sampler and distill sections)",
      {"the teacher checkpoint (hcp train's teacher.ckpt)"});
  command.app->add_option("--resume", command.args->resume,
                          "continue a distillation run folder (its newest checkpoint) or a student "
                          "checkpoint exactly; without FILE, the checkpoint's own config is used");
  add_nproc_option(*command.app, *command.args);
  commands.push_back(command.runs([](ExperimentCommandArgs& args) {
    if (const auto code = run_as_local_ranks(args)) return *code;
    const fs::path resume = args.resume.empty() ? fs::path() : train::find_checkpoint(args.resume);
    if (resume.empty() && args.teacher.empty()) {
      throw UsageError("hcp distill needs --teacher CKPT (or --resume RUN_OR_CKPT)");
    }
    std::vector<std::string> extra;
    if (!args.teacher.empty()) {  // recorded in the resolved config (and so in every checkpoint)
      extra.push_back("distill.teacher=\"" + fs::absolute(args.teacher).string() + "\"");
    }
    const experiment::Experiment experiment =
        load_training_experiment(args.experiment, resume, extra);
    const TrainingStart start = start_training(experiment, "distilling");
    train::DistillInputs inputs = experiment::distill_inputs(experiment, start.runtime.device);
    inputs.teacher = args.teacher;
    if (!resume.empty() && !args.teacher.empty()) {
      spdlog::warn("--teacher is ignored on resume: the student checkpoint holds its teacher");
    }
    return train_in_run_folder(experiment, start, resume, std::move(inputs),
                               train::distill_student);
  }));
}

}  // namespace hcp::cli
