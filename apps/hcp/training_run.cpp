#include "training_run.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "hcp/core/atomic_file.h"
#include "hcp/core/config.h"
#include "hcp/core/logging.h"
#include "hcp/train/checkpoint.h"

namespace fs = std::filesystem;

namespace hcp::cli {

experiment::Experiment load_training_experiment(ExperimentArgs& args, const fs::path& resume,
                                                const std::vector<std::string>& extra) {
  const bool file_given = std::any_of(args.positional.begin(), args.positional.end(),
                                      [](const std::string& a) { return !is_override(a); });
  if (!file_given && !resume.empty()) {
    std::vector<std::string> overrides = args.positional;
    overrides.insert(overrides.end(), extra.begin(), extra.end());
    return experiment::load_experiment_text(train::Checkpoint::open(resume).info().config_yaml,
                                            resume.string() + " (stored config)", overrides);
  }
  resolve_experiment_args(args, /*file_optional=*/false);
  std::vector<std::string> overrides = args.overrides;
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  return experiment::load_experiment(args.file, overrides);
}

RunDir open_training_run(const experiment::Experiment& experiment, const fs::path& resume) {
  RunDir run;
  if (resume.empty()) {
    run = open_run_folder(experiment);
  } else {
    const fs::path parent = fs::absolute(resume).parent_path();
    run.path = parent.filename() == "checkpoints" ? parent.parent_path() : parent;
    write_file_atomic(run.config(), experiment.resolved_yaml());
    log_to_file(run.log());
  }
  spdlog::info("run folder {}", run.path.string());
  return run;
}

Runtime start_training(const experiment::Experiment& experiment, const std::string& verb) {
  const Runtime runtime = apply_runtime(experiment.settings.runtime);
  spdlog::info("{} '{}' (device {}, {} threads, seed {})", verb, experiment.settings.name,
               runtime.device.str(), runtime.threads, runtime.seed);
  return runtime;
}

}  // namespace hcp::cli
