#include "hcp/experiment/slurm_jobs.h"

#include <cstdio>
#include <map>

#include "hcp/core/atomic_file.h"

namespace fs = std::filesystem;

namespace hcp::experiment {
namespace {

std::string header(const SlurmJobSettings& s, const std::string& name, int tasks,
                   const std::string& extra) {
  std::string text =
      "#!/bin/bash\n#SBATCH --job-name=" + shell_quote("hcp-" + s.experiment + "-" + name) +
      "\n#SBATCH --ntasks=" + std::to_string(tasks) + "\n" + extra;
  for (const std::string& option : s.sbatch) text += "#SBATCH " + option + "\n";
  text += "set -euo pipefail\ncd " + shell_quote(s.workdir.string()) + "\n";
  return text;
}

std::string run_line(const SlurmJobSettings& s, const std::string& only) {
  return s.hcp + " run " + s.run_arguments + (only.empty() ? "" : " --only " + only);
}

}  // namespace

std::string shell_quote(const std::string& text) {
  std::string out = "'";
  for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::vector<JobFile> slurm_job_files(const std::vector<JobStage>& stages,
                                     const SlurmJobSettings& s) {
  std::vector<JobFile> files;
  std::map<std::string, std::string> job_variable;  // stage id -> submit.sh variable
  std::string submit = "#!/bin/bash\n# Submits the jobs of experiment '" + s.experiment +
                       "' in order (written by hcp run --emit slurm).\nset -euo pipefail\ncd "
                       "\"$(dirname \"$0\")\"\n";
  std::vector<std::string> evals;
  std::vector<std::string> before_evals;  // the variables of every other job
  const auto dependency = [&](const std::vector<std::string>& variables) {
    std::string list;
    for (const std::string& v : variables) list += ":$" + v;
    return list.empty() ? std::string() : " --dependency=afterok" + list;
  };
  int n = 0;
  for (const JobStage& stage : stages) {
    if (stage.id.empty()) continue;  // a dataset given as a file
    if (stage.kind == "eval") {
      evals.push_back(stage.id);
      continue;
    }
    char number[16];
    std::snprintf(number, sizeof number, "%02d", n++);
    const std::string variable = "job_" + std::string(number);
    const std::string file = std::string(number) + "_" + stage.kind + ".sbatch";
    const bool training = stage.kind == "teacher" || stage.kind == "student";
    const int tasks = training ? s.train_ranks : 1;
    std::string text = header(s, stage.kind, tasks, "") + "# " + stage.task + ": " + stage.label +
                       "\n" + (tasks > 1 ? "srun --kill-on-bad-exit=1 " : "srun --ntasks=1 ") +
                       run_line(s, shell_quote(stage.id)) + "\n";
    files.push_back({file, text});
    std::vector<std::string> needs;
    for (const std::string& id : stage.needs) {
      if (job_variable.count(id)) needs.push_back(job_variable[id]);
    }
    submit += variable + "=$(sbatch --parsable" + dependency(needs) + " " + file + ")\n";
    job_variable[stage.id] = variable;
    before_evals.push_back(variable);
  }
  std::vector<std::string> last = before_evals;
  if (!evals.empty()) {
    std::string list;
    for (const std::string& id : evals) list += "  " + shell_quote(id) + "\n";
    const std::string text =
        header(s, "eval", 1, "#SBATCH --array=0-" + std::to_string(evals.size() - 1) + "\n") +
        "stages=(\n" + list + ")\nsrun --ntasks=1 " +
        run_line(s, "\"${stages[$SLURM_ARRAY_TASK_ID]}\"") + "\n";
    files.push_back({"eval.sbatch", text});
    submit += "evals=$(sbatch --parsable" + dependency(before_evals) + " eval.sbatch)\n";
    last = {"evals"};
  }
  files.push_back({"report.sbatch", header(s, "report", 1, "") +
                                        "# every stage is cached now: the tables, figures and "
                                        "report.md\nsrun --ntasks=1 " +
                                        run_line(s, "") + "\n"});
  submit += "report=$(sbatch --parsable" + dependency(last) + " report.sbatch)\n";
  submit += "echo \"submitted: the report is job $report\"\n";
  files.push_back({"submit.sh", submit});
  return files;
}

void write_slurm_jobs(const fs::path& folder, const std::vector<JobFile>& files) {
  fs::create_directories(folder);
  for (const JobFile& f : files) {
    write_file_atomic(folder / f.name, f.text);
    fs::permissions(folder / f.name,
                    fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                    fs::perm_options::add);
  }
}

}  // namespace hcp::experiment
