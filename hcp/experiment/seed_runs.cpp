#include "hcp/experiment/seed_runs.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <sstream>

#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/run_dir.h"
#include "hcp/core/text.h"
#include "hcp/eval/results_table.h"
#include "hcp/eval/wilson_interval.h"
#include "hcp/experiment/experiment_settings.h"

namespace fs = std::filesystem;

namespace hcp::experiment {
namespace {

std::string percent(double rate) {
  char text[16];
  std::snprintf(text, sizeof text, "%.0f", 100.0 * rate);
  return text;
}

std::string seed_list(const std::vector<std::int64_t>& seeds) {
  std::vector<std::string> items;
  for (const std::int64_t s : seeds) items.push_back(std::to_string(s));
  return join(items, ", ");
}

}  // namespace

std::vector<SeedSpreadRow> seed_spread(const std::vector<PipelineResult>& runs) {
  std::vector<SeedSpreadRow> rows;
  if (runs.empty()) return rows;
  for (const EvaluatedMethod& first : runs.front().results) {
    SeedSpreadRow row;
    row.task = first.task;
    row.method = first.method;
    row.nfe_min = row.nfe_max = first.nfe;
    for (const PipelineResult& run : runs) {
      const auto m = std::find_if(run.results.begin(), run.results.end(), [&](const auto& r) {
        return r.task == row.task && r.method == row.method;
      });
      HCP_CHECK(m != run.results.end(), "run.seeds: method '" << row.method << "' on '" << row.task
                                                              << "' is missing from a seed's run");
      const eval::RolloutMetrics& x = m->outcome.metrics;
      row.nfe.push_back(m->nfe);
      row.nfe_min = std::min(row.nfe_min, m->nfe);
      row.nfe_max = std::max(row.nfe_max, m->nfe);
      row.success.push_back(x.success_rate);
      row.entropy.push_back(x.diversity.entropy_bits);
      row.seed_successes.push_back(x.successes);
      row.seed_episodes.push_back(x.episodes);
      row.successes += x.successes;
      row.episodes += x.episodes;
    }
    double sum = 0;
    for (const double v : row.success) sum += v;
    row.mean = sum / static_cast<double>(row.success.size());
    row.min = *std::min_element(row.success.begin(), row.success.end());
    row.max = *std::max_element(row.success.begin(), row.success.end());
    if (const auto w = eval::wilson_interval(row.successes, row.episodes)) {
      row.pooled_low = w->low;
      row.pooled_high = w->high;
    }
    rows.push_back(row);
  }
  return rows;
}

std::string seed_spread_markdown(const std::vector<std::int64_t>& seeds,
                                 const std::vector<SeedSpreadRow>& rows, const std::string& name) {
  std::ostringstream md;
  md << "*" << name << ": success over training seeds " << seed_list(seeds) << "*\n\n";
  md << "| Task | Method | NFE | Acc. per seed | Mean [min, max] | Pooled Acc. [95% CI] | "
        "Entropy per seed |\n|:---|:---|---:|:---|:---|:---|:---|\n";
  for (const SeedSpreadRow& r : rows) {
    std::vector<std::string> per_seed, entropy;
    for (const double v : r.success) per_seed.push_back(percent(v));
    for (const double e : r.entropy) {
      char text[16];
      std::snprintf(text, sizeof text, "%.2f", e);
      entropy.push_back(text);
    }
    const std::string nfe = r.nfe_min == r.nfe_max
                                ? std::to_string(r.nfe_min)
                                : std::to_string(r.nfe_min) + "-" + std::to_string(r.nfe_max);
    md << "| " << r.task << " | " << r.method << " | " << nfe << " | " << join(per_seed, ", ")
       << " | " << percent(r.mean) << "% [" << percent(r.min) << ", " << percent(r.max) << "] | "
       << percent(r.episodes > 0 ? static_cast<double>(r.successes) / r.episodes : 0.0) << "% ["
       << percent(r.pooled_low) << ", " << percent(r.pooled_high) << "] (" << r.successes << "/"
       << r.episodes << ") | " << join(entropy, ", ") << " |\n";
  }
  md << "\nAcc. per seed: the row's success rate in percent with runtime.seed = each seed (the "
        "teacher and the student are retrained; the dataset and the evaluation's episodes, "
        "from collect.seed and eval.seed, stay). Mean [min, max]: over the seeds. Pooled: all "
        "seeds' episodes together, with "
        "its 95% Wilson interval, which measures the evaluation's sampling noise only; where the "
        "seeds' range is wider than it, retraining moves the row more than re-evaluating does.\n";
  return md.str();
}

SeedRunsResult run_seeds(const PipelineInput& input, const PipelineOptions& options) {
  if (!options.only.empty()) {
    throw UsageError("--only with run.seeds: give one runtime.seed=N (and run.seeds=[]) instead");
  }
  const Experiment base = load_experiment(input.file, input.overrides);
  const ExperimentSettings& s = base.settings;
  HCP_CHECK(!s.run.seeds.empty(), "run_seeds: run.seeds is empty");
  SeedRunsResult result;
  result.seeds = s.run.seeds;
  const std::string stages_of = s.run.stages_of.empty() ? s.name : s.run.stages_of;
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < s.run.seeds.size(); ++i) {
    const std::int64_t seed = s.run.seeds[i];
    PipelineInput one = input;
    one.overrides.push_back("runtime.seed=" + std::to_string(seed));
    one.overrides.push_back("run.seeds=[]");
    one.overrides.push_back("name=" + s.name + "_seed" + std::to_string(seed));
    one.overrides.push_back("run.stages_of=" + stages_of);
    spdlog::info("run.seeds: seed {} ({} of {}): experiment {}_seed{} on the stages of {}", seed,
                 i + 1, s.run.seeds.size(), s.name, seed, stages_of);
    result.runs.push_back(run_pipeline(one, options));
  }
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.folder = experiment_dir(s.run, s.name);
  if (options.dry_run) return result;
  result.rows = seed_spread(result.runs);
  result.markdown = seed_spread_markdown(result.seeds, result.rows, s.name);
  std::ostringstream csv;
  csv << "task,method,seed,nfe,successes,episodes,success_rate,entropy_bits\n";
  for (const SeedSpreadRow& r : result.rows) {
    for (size_t i = 0; i < r.success.size(); ++i) {
      csv << eval::csv_text(r.task) << "," << eval::csv_text(r.method) << "," << result.seeds[i]
          << "," << r.nfe[i] << "," << r.seed_successes[i] << "," << r.seed_episodes[i] << ","
          << r.success[i] << "," << r.entropy[i] << "\n";
    }
  }
  fs::create_directories(result.folder);
  write_file_atomic(result.folder / "seeds.md", result.markdown);
  write_file_atomic(result.folder / "seeds.csv", csv.str());
  return result;
}

}  // namespace hcp::experiment
