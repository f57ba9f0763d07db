// hcp run [FILE] [key=value ...] [--dry-run] [--force STAGE] [--only STAGE] [--emit slurm]: runs
// an experiment's pipeline (hcp/experiment/pipeline.h) into its experiment folder, reusing every
// cached stage, and prints the results table; or writes it as Slurm jobs
// (hcp/experiment/slurm_jobs.h).
#include <algorithm>
#include <cstdio>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/core/progress.h"
#include "hcp/experiment/pipeline.h"
#include "hcp/experiment/seed_runs.h"
#include "hcp/experiment/slurm_jobs.h"

namespace hcp::cli {
namespace {

struct EmitOptions {
  std::string format;  ///< --emit: "slurm"
  std::string folder;  ///< --emit-dir
  int train_ranks = 1;
  std::vector<std::string> sbatch;
};

// --emit slurm: the stages of a dry run as job scripts.
int emit_jobs(const experiment::PipelineInput& input, const experiment::PipelineOptions& options,
              const EmitOptions& emit) {
  if (emit.format != "slurm") {
    throw UsageError("--emit: expected slurm, got '" + emit.format + "'");
  }
  experiment::PipelineOptions dry = options;
  dry.dry_run = true;
  const experiment::PipelineResult plan = experiment::run_pipeline(input, dry);
  std::vector<experiment::JobStage> stages;
  for (const experiment::StageStatus& s : plan.stages) {
    stages.push_back({s.id, s.needs, s.kind, s.task, s.label});
  }
  experiment::SlurmJobSettings settings;
  settings.hcp = experiment::shell_quote(std::filesystem::read_symlink("/proc/self/exe").string());
  settings.run_arguments = experiment::shell_quote(input.file);
  for (const std::string& o : input.overrides) {
    settings.run_arguments += " " + experiment::shell_quote(o);
  }
  settings.workdir = std::filesystem::current_path();
  settings.experiment = plan.folder.filename().string();
  settings.train_ranks = emit.train_ranks;
  settings.sbatch = emit.sbatch;
  const std::filesystem::path folder =
      emit.folder.empty() ? plan.folder / "slurm" : std::filesystem::path(emit.folder);
  const std::vector<experiment::JobFile> files = experiment::slurm_job_files(stages, settings);
  experiment::write_slurm_jobs(folder, files);
  std::printf("%zu job scripts for %zu stages in %s: submit them with %s/submit.sh\n",
              files.size() - 1, stages.size(), folder.string().c_str(), folder.string().c_str());
  return 0;
}

void print_stages(const experiment::PipelineResult& result) {
  size_t width = 5, task_width = 16, state_width = 5;
  for (const experiment::StageStatus& s : result.stages) {
    width = std::max(width, s.label.size());
    task_width = std::max(task_width, s.task.size());
    state_width = std::max(state_width, s.state.size());
  }
  const int w = static_cast<int>(width), tw = static_cast<int>(task_width),
            sw = static_cast<int>(state_width);
  std::printf("%-*s %-*s  %-*s  %s\n", tw, "task", w, "stage", sw, "state", "id (--only)");
  for (const experiment::StageStatus& s : result.stages) {
    std::printf("%-*s %-*s  %-*s  %s\n", tw, s.task.c_str(), w, s.label.c_str(), sw,
                s.state.c_str(), s.id.c_str());
  }
}

// run.seeds: each seed's stages (a dry run) or its summary line, then the spread table.
int print_seed_runs(const experiment::SeedRunsResult& r,
                    const experiment::PipelineOptions& options) {
  for (size_t i = 0; i < r.runs.size(); ++i) {
    const experiment::PipelineResult& run = r.runs[i];
    if (options.dry_run) {
      std::printf("seed %lld:\n", static_cast<long long>(r.seeds[i]));
      print_stages(run);
      continue;
    }
    std::printf("seed %lld: %d stage(s) ran, %d cached. Experiment folder %s (report.md)\n",
                static_cast<long long>(r.seeds[i]), run.stages_run, run.stages_cached,
                run.folder.string().c_str());
  }
  if (options.dry_run) return 0;
  std::printf("%zu seeds in %s. Spread table in %s (seeds.md, seeds.csv)\n\n%s", r.seeds.size(),
              format_duration(r.wall_s).c_str(), r.folder.string().c_str(), r.markdown.c_str());
  return 0;
}

}  // namespace

void add_run_command(CLI::App& root, Commands& commands) {
  const ExperimentCommand command = add_experiment_command(
      root, "run",
      "Run an experiment's pipeline (default: experiments/quickstart.yaml): dataset, teacher, "
      "student, evaluation of every method, report; finished stages are reused");
  auto options = std::make_shared<experiment::PipelineOptions>();
  auto emit = std::make_shared<EmitOptions>();
  command.app->add_flag("--dry-run", options->dry_run,
                        "list the stages, what is cached and what would run; run nothing");
  command.app->add_option(
      "--force", options->force,
      "redo a stage although it is cached: dataset, teacher, switch_time, student, eval or all "
      "(repeatable)");
  command.app->add_option(
      "--only", options->only,
      "run this one stage (an id --dry-run lists, e.g. avoiding/teacher-0123456789ab); "
      "its upstream stages must have finished; no report");
  command.app->add_option("--emit", emit->format,
                          "write the pipeline as cluster jobs instead of running it: slurm");
  command.app->add_option("--emit-dir", emit->folder,
                          "where --emit writes (default: the experiment folder's slurm/)");
  command.app
      ->add_option("--train-ranks", emit->train_ranks,
                   "--emit slurm: srun tasks of each teacher and student job "
                   "(data-parallel)")
      ->check(CLI::Range(1, 4096));
  command.app->add_option("--sbatch", emit->sbatch,
                          "--emit slurm: one more #SBATCH option for every job, e.g. "
                          "--sbatch=--partition=gpu (repeatable)");
  commands.push_back(command.runs([options, emit](ExperimentCommandArgs& args) {
    resolve_experiment_args(args.experiment, /*file_optional=*/true);
    const experiment::PipelineInput input{
        args.experiment.file,
        experiment::sweep_overrides(args.experiment.file, args.experiment.overrides)};
    if (!experiment::load_experiment(input.file, input.overrides).settings.run.seeds.empty()) {
      if (!emit->format.empty()) {
        throw UsageError(
            "--emit with run.seeds: emit one seed at a time (runtime.seed=N "
            "run.seeds=[])");
      }
      return print_seed_runs(experiment::run_seeds(input, *options), *options);
    }
    if (!emit->format.empty()) return emit_jobs(input, *options, *emit);
    const experiment::PipelineResult result = experiment::run_pipeline(input, *options);
    if (options->dry_run || !options->only.empty()) {  // the stages; --only: no table
      print_stages(result);
      return 0;
    }
    // The table comes last, so that `scripts/run.sh` ends with it.
    std::printf("%d stage(s) ran, %d cached. Experiment folder %s (report.md)\n\n",
                result.stages_run, result.stages_cached, result.folder.string().c_str());
    std::printf("%s", result.results_markdown.c_str());
    if (!result.sweep_markdown.empty()) std::printf("\n%s", result.sweep_markdown.c_str());
    return 0;
  }));
}

}  // namespace hcp::cli
