// `hcp run FILE --emit slurm DIR`: the experiment's pipeline as Slurm batch jobs
// (docs/distributed.md). One job per dataset, teacher, switch-time and student stage, chained with
// --dependency=afterok on the stages it reads; the evaluations as one job array after all of
// them; a last job that writes the report from the cached stages. Every job runs
// `hcp run FILE ... --only STAGE`, which relies on the stage cache and the stage's lock, so a
// re-submitted or duplicated job is a no-op. Training jobs are srun steps of `train_ranks` tasks
// (data-parallel) with --kill-on-bad-exit=1, so a rank that fails before a collective (rank 0
// cannot write its folder, say) ends the step instead of leaving the others waiting for the
// timeout; the other jobs are one task. Torch-free text generation.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace hcp::experiment {

/// A stage of the plan, as a dry run of the pipeline lists it (StageStatus).
struct JobStage {
  std::string id;                  ///< the stage folder under the stages' root; "" for a file
  std::vector<std::string> needs;  ///< ids of the stages it reads
  std::string kind;                ///< dataset | teacher | switch_time | student | eval
  std::string task, label;
};

struct SlurmJobSettings {
  std::string hcp;                  ///< the hcp binary, as the jobs call it
  std::string run_arguments;        ///< FILE and overrides, shell-quoted
  std::filesystem::path workdir;    ///< where the jobs run (the user's folder now)
  std::string experiment;           ///< the experiment's name (the jobs' names)
  int train_ranks = 1;              ///< srun tasks of a teacher or student job
  std::vector<std::string> sbatch;  ///< further #SBATCH options, e.g. "--partition=gpu"
};

/// One file of the job folder: its name and text.
struct JobFile {
  std::string name;
  std::string text;
};

/// The job scripts of the stages (in the pipeline's order), and submit.sh, which submits them in
/// that order with their dependencies.
std::vector<JobFile> slurm_job_files(const std::vector<JobStage>& stages,
                                     const SlurmJobSettings& settings);

/// Writes them into `folder` (created; each file atomically, the scripts executable).
void write_slurm_jobs(const std::filesystem::path& folder, const std::vector<JobFile>& files);

/// 'text' quoted for the shell.
std::string shell_quote(const std::string& text);

}  // namespace hcp::experiment
