// `hcp run --emit slurm` and `hcp run --only STAGE` as a cluster user runs them
// (docs/distributed.md). No Slurm here: the scripts are checked as text and with `bash -n`, and
// then executed as Slurm would, in the order of submit.sh, by a stand-in `srun` that starts
// SLURM_NTASKS ranks with Slurm's variables. The training jobs run 2 data-parallel ranks; a
// repeated job is a no-op; the report job finds every stage cached.
#include <catch2/catch.hpp>
#include <filesystem>
#include <regex>

#include "hcp/distributed/launch_env.h"
#include "hcp/distributed/process_group.h"
#include "test/support/run_process.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"
#include "test/support/tiny_configs.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

const std::string kClusterExperiment = tiny_avoiding_pipeline_yaml(
    "cluster",
    "eval: {episodes: 2, num_envs: 2, max_steps: 12, seed: 5, latency_calls: 2}\n"
    "tasks: [{name: Avoiding-Sim}]\n"
    "methods:\n"
    "  - {name: DP-ddim, set: {sampler: {type: ddim, num_inference_steps: 4}}}\n"
    "  - {name: HCP, set: {sampler: {type: hcp, prefix_steps: 5}}}\n");

// srun's stand-in: SLURM_NTASKS ranks (or --ntasks=N) of the command, with Slurm's variables.
const std::string kFakeSrun = R"(#!/bin/bash
n=${SLURM_NTASKS:-1}
while [[ "$1" == --* ]]; do
  if [[ "$1" == --ntasks=* ]]; then n=${1#--ntasks=}; fi
  shift
done
pids=()
for ((k = 0; k < n; k++)); do
  SLURM_PROCID=$k SLURM_LOCALID=$k SLURM_NTASKS=$n SLURM_JOB_NODELIST=localhost \
    MASTER_ADDR=127.0.0.1 MASTER_PORT=$FAKE_SRUN_PORT "$@" &
  pids+=($!)
done
rc=0
for p in "${pids[@]}"; do wait "$p" || rc=$?; done
exit $rc
)";

// The job files submit.sh submits, in its order (its sbatch lines).
std::vector<std::string> submitted(const std::string& submit) {
  std::vector<std::string> files;
  const std::regex line(R"(sbatch --parsable[^)]* (\S+\.sbatch)\))");
  for (auto it = std::sregex_iterator(submit.begin(), submit.end(), line);
       it != std::sregex_iterator(); ++it) {
    files.push_back((*it)[1]);
  }
  return files;
}

}  // namespace

TEST_CASE("hcp run --emit slurm writes chained jobs that run the pipeline stage by stage",
          "[cli][run][distributed]") {
  if (!hcp::distributed::gloo_available()) {
    HCP_SKIP_UNLESS_CI("this build has no c10d Gloo (libgloo-dev; scripts/setup.sh installs it)");
  }
  TempDir dir;
  dir.write("e.yaml", kClusterExperiment);
  const auto emitted =
      run_hcp("run e.yaml --emit slurm --emit-dir jobs --train-ranks 2 --sbatch=--partition=cpu",
              dir.path());
  INFO(emitted.err);
  REQUIRE(emitted.exit_code == 0);
  CHECK_FALSE(fs::exists(dir.path() / "runs"));  // emitting runs nothing
  const fs::path jobs = dir.path() / "jobs";
  const std::string submit = read_text(jobs / "submit.sh");
  INFO(submit);

  // The chain: dataset, then the teacher after it, the student after both, the evaluations as
  // one array after every training job, the report after the array.
  CHECK(submitted(submit) == std::vector<std::string>{"00_dataset.sbatch", "01_teacher.sbatch",
                                                      "02_student.sbatch", "eval.sbatch",
                                                      "report.sbatch"});
  CHECK_THAT(submit, Catch::Contains("job_00=$(sbatch --parsable 00_dataset.sbatch)"));
  CHECK_THAT(submit, Catch::Contains("--dependency=afterok:$job_00 01_teacher.sbatch"));
  CHECK_THAT(submit, Catch::Contains("--dependency=afterok:$job_00:$job_01 02_student.sbatch"));
  CHECK_THAT(submit, Catch::Contains("--dependency=afterok:$job_00:$job_01:$job_02 eval.sbatch"));
  CHECK_THAT(submit, Catch::Contains("--dependency=afterok:$evals report.sbatch"));
  const std::string teacher = read_text(jobs / "01_teacher.sbatch");
  CHECK_THAT(teacher, Catch::Contains("#SBATCH --ntasks=2\n"));
  CHECK_THAT(teacher, Catch::Contains("#SBATCH --partition=cpu\n"));
  CHECK_THAT(teacher, Catch::Contains("\nsrun --kill-on-bad-exit=1 '"));
  CHECK_THAT(teacher, Catch::Contains(" run 'e.yaml' --only 'avoiding-sim/teacher-"));
  CHECK_THAT(read_text(jobs / "00_dataset.sbatch"), Catch::Contains("#SBATCH --ntasks=1\n"));
  CHECK_THAT(read_text(jobs / "eval.sbatch"), Catch::Contains("#SBATCH --array=0-1\n"));
  for (const auto& entry : fs::directory_iterator(jobs)) {
    const auto syntax = run_process("bash -n '" + entry.path().string() + "'", jobs);
    INFO(entry.path() << ": " << syntax.err);
    CHECK(syntax.exit_code == 0);
  }

  // --only refuses an unknown stage, and a stage whose upstream has not run.
  const auto unknown = run_hcp("run e.yaml --only avoiding-sim/teacher-0", dir.path());
  CHECK(unknown.exit_code == 2);
  CHECK_THAT(unknown.err, Catch::Contains("has no such stage (its stages: avoiding-sim/dataset-"));
  const std::regex student_id("--only '(avoiding-sim/student-[0-9a-f]+)'");
  std::smatch m;
  const std::string student_job = read_text(jobs / "02_student.sbatch");
  REQUIRE(std::regex_search(student_job, m, student_id));
  const auto early = run_hcp("run e.yaml --only " + m[1].str(), dir.path());
  CHECK(early.exit_code == 1);
  CHECK_THAT(early.err, Catch::Contains("which has not finished: run it first"));

  // Several ranks run one stage, not the whole pipeline.
  const auto whole = run_process("SLURM_NTASKS=2 SLURM_PROCID=0 MASTER_ADDR=127.0.0.1 '" +
                                     std::string(HCP_CLI_PATH) + "' run e.yaml",
                                 dir.path());
  CHECK(whole.exit_code == 2);
  CHECK_THAT(whole.err,
             Catch::Contains("hcp run under 2 ranks (slurm) trains one stage at a time"));

  // Run the jobs as Slurm would, in submit.sh's order (the array once per index).
  dir.write("bin/srun", kFakeSrun);
  fs::permissions(dir.path() / "bin/srun", fs::perms::owner_all, fs::perm_options::add);
  const std::string env = "PATH='" + (dir.path() / "bin").string() + "':$PATH FAKE_SRUN_PORT=" +
                          std::to_string(hcp::distributed::free_local_port()) + " ";
  const auto job = [&](const std::string& file, const std::string& vars) {
    const auto r = run_process(env + vars + " bash jobs/" + file, dir.path());
    INFO(file << "\n" << r.err);
    REQUIRE(r.exit_code == 0);
    return r;
  };
  job("00_dataset.sbatch", "SLURM_NTASKS=1");
  const auto trained = job("01_teacher.sbatch", "SLURM_NTASKS=2");
  CHECK_THAT(trained.err, Catch::Contains("rank 1 of 2: run folder"));
  CHECK_THAT(job("01_teacher.sbatch", "SLURM_NTASKS=2").err,
             Catch::Contains("Avoiding-Sim: teacher: cached"));  // a repeated job: no-op
  job("02_student.sbatch", "SLURM_NTASKS=2");
  job("eval.sbatch", "SLURM_NTASKS=1 SLURM_ARRAY_TASK_ID=0");
  job("eval.sbatch", "SLURM_NTASKS=1 SLURM_ARRAY_TASK_ID=1");
  const auto report = job("report.sbatch", "SLURM_NTASKS=1");
  CHECK_THAT(report.out, Catch::Contains("0 stage(s) ran, 5 cached"));
  CHECK_THAT(report.out, Catch::Contains("| HCP | 6 |"));
  CHECK(fs::is_regular_file(dir.path() / "runs" / "cluster" / "report.md"));
}
