// hcp run [FILE] [key=value ...] [--dry-run] [--force STAGE]: runs an experiment's pipeline
// (hcp/experiment/pipeline.h) into its experiment folder, reusing every cached stage, and prints
// the results table.
#include <algorithm>
#include <cstdio>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/experiment/pipeline.h"

namespace hcp::cli {
namespace {

// docs/experiments.md's `hcp run experiments/ablation_prefix.yaml sampler.prefix_steps=[0,5,10]`:
// a list given for the key the experiment sweeps replaces the sweep's values.
std::vector<std::string> sweep_overrides(const std::string& file,
                                         const std::vector<std::string>& overrides) {
  std::vector<std::string> out = overrides;
  for (size_t i = 0; i < out.size(); ++i) {
    const size_t eq = out[i].find('=');
    const std::string key = out[i].substr(0, eq);
    if (eq == std::string::npos || key.rfind("sweep.", 0) == 0 || out[i][eq + 1] != '[') continue;
    std::vector<std::string> others = out;
    others.erase(others.begin() + static_cast<std::ptrdiff_t>(i));
    if (experiment::load_experiment(file, others).settings.sweep.key == key)
      out[i] = "sweep." + out[i];
  }
  return out;
}

}  // namespace

void add_run_command(CLI::App& root, Commands& commands) {
  const ExperimentCommand command = add_experiment_command(
      root, "run",
      "Run an experiment's pipeline (default: experiments/quickstart.yaml): dataset, teacher, "
      "student, evaluation of every method, report; finished stages are reused");
  auto options = std::make_shared<experiment::PipelineOptions>();
  command.app->add_flag("--dry-run", options->dry_run,
                        "list the stages, what is cached and what would run; run nothing");
  command.app->add_option(
      "--force", options->force,
      "redo a stage although it is cached: dataset, teacher, switch_time, student, eval or all "
      "(repeatable)");
  commands.push_back(command.runs([options](ExperimentCommandArgs& args) {
    resolve_experiment_args(args.experiment, /*file_optional=*/true);
    const experiment::PipelineInput input{
        args.experiment.file, sweep_overrides(args.experiment.file, args.experiment.overrides)};
    const experiment::PipelineResult result = experiment::run_pipeline(input, *options);
    if (options->dry_run) {
      size_t width = 5, task_width = 16;
      for (const experiment::StageStatus& s : result.stages) {
        width = std::max(width, s.label.size());
        task_width = std::max(task_width, s.task.size());
      }
      const int w = static_cast<int>(width), tw = static_cast<int>(task_width);
      std::printf("%-*s %-*s  %s\n", tw, "task", w, "stage", "state");
      for (const experiment::StageStatus& s : result.stages) {
        std::printf("%-*s %-*s  %s\n", tw, s.task.c_str(), w, s.label.c_str(), s.state.c_str());
      }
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
