#include "training_run.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

#include "hcp/core/atomic_file.h"
#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/distributed/launch_env.h"
#include "hcp/distributed/local_launch.h"
#include "hcp/distributed/process_group.h"
#include "hcp/policy/checkpoint.h"

namespace fs = std::filesystem;

namespace hcp::cli {

experiment::Experiment load_training_experiment(ExperimentArgs& args, const fs::path& resume,
                                                const std::vector<std::string>& extra) {
  const bool file_given = std::any_of(args.positional.begin(), args.positional.end(),
                                      [](const std::string& a) { return !is_override(a); });
  if (!file_given && !resume.empty()) {
    std::vector<std::string> overrides = args.positional;
    overrides.insert(overrides.end(), extra.begin(), extra.end());
    return experiment::load_experiment_text(policy::Checkpoint::open(resume).info().config_yaml,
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
    // What a run killed mid-write left (only files of processes that are gone).
    if (const int stale = remove_stale_temporaries(run.path); stale > 0) {
      spdlog::info("removed {} temporary file(s) of a killed run from {}", stale,
                   run.path.string());
    }
    write_file_atomic(run.config(), experiment.resolved_yaml());
    log_to_file(run.log());
  }
  spdlog::info("run folder {}", run.path.string());
  return run;
}

TrainingStart start_training(const experiment::Experiment& experiment, const std::string& verb) {
  const RuntimeSettings& settings = experiment.settings.runtime;
  TrainingStart start;
  start.runtime = apply_runtime(settings);
  start.dist_verify = settings.dist_verify;
  const distributed::LaunchEnv env = distributed::read_launch_env();
  distributed::RankJoin join = distributed::join_ranks(settings, start.runtime.device, env);
  start.runtime.device = join.device;
  start.group = std::move(join.group);
  spdlog::info("{} '{}' (device {}, {} threads, seed {}{})", verb, experiment.settings.name,
               start.runtime.device.str(), start.runtime.threads, start.runtime.seed,
               env.distributed() ? ", " + std::to_string(env.world_size) + " ranks" : "");
  return start;
}

void add_nproc_option(CLI::App& app, ExperimentCommandArgs& args) {
  app.add_option("--nproc", args.nproc,
                 "run N local ranks of data-parallel training (Gloo, or NCCL on CUDA GPUs); "
                 "the batch stays the "
                 "global batch (docs/distributed.md)")
      ->check(CLI::Range(1, 1024));
}

std::optional<int> run_as_local_ranks(const ExperimentCommandArgs& args) {
  if (args.nproc == 1) return std::nullopt;
  if (distributed::process_env("WORLD_SIZE") || distributed::process_env("SLURM_NTASKS")) {
    throw UsageError("--nproc " + std::to_string(args.nproc) +
                     " inside a launcher (WORLD_SIZE or SLURM_NTASKS is set): use one of them");
  }
  return distributed::run_local_ranks(args.nproc, "/proc/self/exe",
                                      distributed::without_nproc(command_line()));
}

}  // namespace hcp::cli
