// The stage pipeline behind `hcp run` (docs/experiments.md; the data flow in
// docs/architecture.md): for every task of the experiment and every method evaluated on it,
//
//   dataset (expert demos, or a file)  ->  teacher  ->  switch time (for prefix_steps: auto)
//     ->  student (when a method needs one)
//     ->  evaluation of the method  ->  report (tables, figures, report.md)
//
// Each stage instance is cached in the experiment folder (<run.root>/<name>/), in a folder named
// by the digest of exactly the config it depends on (stage_cache.h): a rerun skips finished
// stages, a changed distill section retrains only the student (and re-evaluates the methods that
// use it), and an interrupted run resumes where it stopped. Methods that share a stage share its
// folder: DP-ddpm and DP-ddim use the same teacher, every student sampler the same student.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "hcp/experiment/evaluate_policy.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/experiment/switch_time.h"

namespace hcp::experiment {

struct PipelineInput {
  std::string file;                    ///< the experiment file
  std::vector<std::string> overrides;  ///< the user's key=value overrides
};

struct PipelineOptions {
  bool dry_run = false;             ///< list what would run and what is cached; run nothing
  std::vector<std::string> force;   ///< stages to redo: dataset | teacher | switch_time | student | eval | all
  /// Run this one stage (its id: StageStatus::id, as --dry-run lists it), whose upstream stages
  /// must have finished; no report. It takes the stage's lock, not the experiment's, so other
  /// stages of the experiment may run beside it (cluster jobs, docs/distributed.md). Under a
  /// launcher with several ranks (srun, torchrun), a teacher or student stage trains
  /// data-parallel; the other stages run in one process.
  std::string only;
};

/// What happened to one stage instance in this run.
struct StageStatus {
  std::string id;  ///< e.g. "avoiding/teacher-0123456789ab": the folder under the stages' root
  std::vector<std::string> needs;  ///< ids of the stages it reads (a dataset file has none)
  std::string kind;    ///< dataset | teacher | switch_time | student | eval
  std::string task;    ///< display name
  std::string label;   ///< e.g. "teacher", "eval HCP"
  std::string state;   ///< ran | resumed | cached | file | would run | would resume | ...
  std::filesystem::path folder;
  double seconds = 0.0;  ///< wall time of the run that produced it (cached: the original run's)
};

/// One method evaluated on one task.
struct EvaluatedMethod {
  std::string task;
  std::string method;
  std::string sweep_value;  ///< set for the points of a sweep
  std::string sampler_type;
  std::int64_t switch_time = -1;     ///< t_s of its sampler before any relabel (-1: none)
  bool relabelled = false;           ///< its sampler relabels the switch (sampler.relabel_to)
  bool student = false;              ///< its sampler runs the student
  std::string untrained_jump_times;  ///< jump times its student was not distilled for, "74, 79"
  int nfe = 0;
  EvaluationOutcome outcome;
  std::filesystem::path folder;  ///< eval.json, rollouts.png, videos/
};

/// The training stages behind a task's results (for the report's figures).
struct TaskArtifacts {
  std::string task;
  std::filesystem::path dataset;   ///< the HDF5 file trained on
  std::vector<std::filesystem::path> teachers;  ///< teacher stage folders (metrics.csv, teacher.ckpt)
  std::vector<std::filesystem::path> students;  ///< student stage folders
  std::vector<SwitchTimeOutcome> switch_times;  ///< of the switch_time stages (prefix_steps: auto)
  std::vector<std::filesystem::path> switch_folders;  ///< their folders (curves.csv, phases.png)
};

struct PipelineResult {
  std::filesystem::path folder;          ///< the experiment folder
  std::vector<StageStatus> stages;       ///< in execution order
  std::vector<std::string> tasks;        ///< display names, column order
  std::vector<std::string> methods;      ///< display names, row order
  std::vector<EvaluatedMethod> results;  ///< methods x tasks (empty in a dry run)
  std::string sweep_key;                 ///< empty without a sweep
  std::string sweep_method;
  std::vector<EvaluatedMethod> sweep;    ///< one per task and sweep value
  std::vector<TaskArtifacts> artifacts;
  std::string results_markdown;          ///< results.md (the table `hcp run` prints)
  std::string sweep_markdown;            ///< sweep.md, empty without a sweep
  int stages_run = 0;                    ///< stages that ran (or resumed) in this call
  int stages_cached = 0;
};

/// Plans every stage (loading each method's experiment, so a wrong key in any method fails
/// before anything runs), then runs or reuses them in order. Throws ConfigError / Error with the
/// place and the reason on bad input; a failing stage leaves its folder to resume from.
PipelineResult run_pipeline(const PipelineInput& input, const PipelineOptions& options);

}  // namespace hcp::experiment
