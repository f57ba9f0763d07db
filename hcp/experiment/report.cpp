#include "hcp/experiment/report.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <ctime>
#include <sstream>

#include "hcp/core/atomic_file.h"
#include "hcp/core/numerics.h"
#include "hcp/core/progress.h"
#include "hcp/core/system_info.h"
#include "hcp/experiment/stage_cache.h"
#ifdef HCP_WITH_OPENCV
#include "hcp/eval/line_plot.h"
#include "hcp/eval/metrics_csv.h"
#include "hcp/task/image_io.h"
#endif

namespace fs = std::filesystem;

namespace hcp::experiment {
namespace {

eval::MethodResult cell_of(const EvaluatedMethod& m) {
  eval::MethodResult c;
  const eval::RolloutMetrics& r = m.outcome.metrics;
  c.method = m.method;
  c.task = m.task;
  c.nfe = m.nfe;
  c.episodes = r.episodes;
  c.successes = r.successes;
  c.success_rate = r.success_rate;
  c.scored = r.scored;
  c.score = r.score;
  c.score_low = r.score_low;
  c.score_high = r.score_high;
  c.entropy_bits = r.diversity.entropy_bits;
  c.entropy_d3il = r.diversity.entropy_d3il;
  c.modes = r.diversity.distinct_modes;
  // The time to generate one action sequence (ms/seq in docs/experiments.md, "Metrics"): batch 1
  // where it was measured, else the batched call.
  if (m.outcome.latency.calls > 0) {
    c.ms_median = m.outcome.latency.median_ms;
    c.ms_p90 = m.outcome.latency.p90_ms;
    c.batch = 1;
  } else {
    c.ms_median = r.call_ms_median;
    c.ms_p90 = r.call_ms_p90;
    c.batch = r.mean_batch;
  }
  c.episode_s = r.episode_s_mean;
  c.untrained_jump_times = m.untrained_jump_times;
  return c;
}

// A student row's bounds: the task's hcp_ode and hcp_denoise rows at the same t_s (before any
// relabel) that do not relabel themselves, so that every jump is bracketed by the teacher from
// the very x_{t_s} the sampler reached.
void set_bounds(eval::MethodResult& cell, const EvaluatedMethod& m,
                const std::vector<EvaluatedMethod>& results) {
  if (!m.student || m.switch_time < 0) return;
  for (const EvaluatedMethod& other : results) {
    if (other.task != m.task || other.switch_time != m.switch_time || other.relabelled) continue;
    if (other.sampler_type == "hcp_ode" && cell.ceiling.empty()) cell.ceiling = other.method;
    if (other.sampler_type == "hcp_denoise" && cell.floor.empty()) cell.floor = other.method;
  }
}

#ifdef HCP_WITH_OPENCV
// Training losses against step from a stage's metrics.csv; empty when the file is missing.
std::vector<eval::PlotSeries> loss_series(const fs::path& folder, const std::string& who,
                                          const std::vector<std::string>& columns) {
  std::vector<eval::PlotSeries> out;
  std::error_code ec;
  if (!fs::is_regular_file(folder / "metrics.csv", ec)) return out;
  const eval::MetricsTable table = eval::read_metrics_csv(folder / "metrics.csv");
  if (!table.has("step")) return out;
  const std::vector<double> steps = table.column("step");
  for (const std::string& c : columns) {
    if (!table.has(c)) continue;
    eval::PlotSeries s;
    s.label = who + " " + c;
    s.x = steps;
    s.y = table.column(c);
    s.markers = false;
    out.push_back(std::move(s));
  }
  return out;
}

// Adds a panel of one run's losses on a log axis, unless its metrics hold none of `columns`.
void add_loss_panel(std::vector<task::Image>& panels, const std::string& title, const fs::path& run,
                    const std::string& who, const std::vector<std::string>& columns) {
  eval::LinePlot plot;
  plot.title = title;
  plot.x_label = "step";
  plot.y_label = "loss";
  plot.log_y = true;
  plot.series = loss_series(run, who, columns);
  if (!plot.series.empty()) panels.push_back(eval::render_line_plot(plot));
}

void write_training_figure(const TaskArtifacts& a, const fs::path& path) {
  std::vector<task::Image> panels;
  for (const fs::path& t : a.teachers) {
    add_loss_panel(panels, a.task + ": teacher (epsilon MSE)", t, "teacher", {"loss", "val_loss"});
  }
  for (const fs::path& s : a.students) {
    add_loss_panel(panels, a.task + ": student (CTM + DSM)", s, "student",
                   {"loss", "loss_ctm", "loss_dsm"});
  }
  if (!panels.empty()) task::write_png(path, eval::hstack(panels));
}

void write_sweep_figure(const PipelineResult& r, const std::string& task, const fs::path& path) {
  eval::LinePlot plot;
  plot.title = task + ": " + r.sweep_method + ", sweep of " + r.sweep_key;
  plot.x_label = "NFE per action sequence";
  plot.y_label = "success (%)";
  plot.y2_label = "entropy (bits)";
  eval::PlotSeries success{"success (%)", {}, {}, 0, true};
  eval::PlotSeries entropy{"entropy (bits)", {}, {}, 1, true};
  for (const EvaluatedMethod& m : r.sweep) {
    if (m.task != task) continue;
    success.x.push_back(m.nfe);
    success.y.push_back(100.0 * m.outcome.metrics.success_rate);
    entropy.x.push_back(m.nfe);
    entropy.y.push_back(m.outcome.metrics.diversity.entropy_bits);
  }
  plot.series = {success, entropy};
  task::write_png(path, eval::render_line_plot(plot));
}
#endif

std::string now_text() {
  const std::time_t t = std::time(nullptr);
  char text[64];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
  return text;
}

std::string rel(const fs::path& path, const fs::path& base) {
  return fs::relative(path, base).generic_string();
}

// The sweep tables (sweep.csv, sweep.md) of an experiment with a sweep; its markdown.
std::string write_report_sweeps(const PipelineResult& r) {
  const fs::path& dir = r.folder;
  std::vector<eval::SweepTable> sweeps;
  for (const std::string& task : r.tasks) {
    eval::SweepTable sweep{r.sweep_key, task, {}};
    for (const EvaluatedMethod& m : r.sweep) {
      if (m.task == task) sweep.points.push_back({m.sweep_value, cell_of(m)});
    }
    sweeps.push_back(sweep);
  }
  std::string csv, md;
  for (size_t i = 0; i < sweeps.size(); ++i) {
    const std::string c = eval::sweep_csv(sweeps[i]);
    csv += i == 0 ? c : c.substr(c.find('\n') + 1);  // one header
    md += eval::sweep_markdown(sweeps[i]) + "\n";
  }
  write_file_atomic(dir / "sweep.csv", csv);
  write_file_atomic(dir / "sweep.md", md);
  return md;
}

// Writes the training and sweep figures into `figures`; their markdown lines.
std::vector<std::string> write_report_figures([[maybe_unused]] const PipelineResult& r,
                                              [[maybe_unused]] const fs::path& figures) {
  std::vector<std::string> figure_lines;
#ifdef HCP_WITH_OPENCV
  const fs::path& dir = r.folder;
  for (const TaskArtifacts& a : r.artifacts) {
    const fs::path training = figures / ("training_" + slug(a.task) + ".png");
    write_training_figure(a, training);
    if (fs::exists(training)) {
      figure_lines.push_back("![training curves, " + a.task + "](" + rel(training, dir) + ")");
    }
    if (!r.sweep_key.empty()) {
      const fs::path sweep = figures / ("sweep_" + slug(a.task) + ".png");
      write_sweep_figure(r, a.task, sweep);
      figure_lines.push_back("![sweep, " + a.task + "](" + rel(sweep, dir) + ")");
    }
  }
#endif
  return figure_lines;
}

// Copies every evaluation's rollouts.png into `figures`; the table rows that show them.
std::vector<std::string> copy_report_rollouts(const PipelineResult& r, const fs::path& figures) {
  const fs::path& dir = r.folder;
  std::vector<std::string> rollout_lines;
  for (const auto* list : {&r.results, &r.sweep}) {
    for (const EvaluatedMethod& m : *list) {
      const fs::path from = m.folder / "rollouts.png";
      std::error_code ec;
      if (!fs::is_regular_file(from, ec)) continue;
      const fs::path to = figures / ("rollouts_" + slug(m.task) + "_" + slug(m.method) + ".png");
      write_path_atomic(to, [&](const fs::path& tmp) { fs::copy_file(from, tmp); });
      rollout_lines.push_back("| " + m.task + " | " + m.method + " | ![" + m.method + "](" +
                              rel(to, dir) + ") |");
    }
  }
  return rollout_lines;
}

// Appends the switch times of prefix_steps: auto to results.md (and rewrites it), copying their
// phase figures into `figures`.
void add_report_switch_times(const PipelineResult& r, const fs::path& figures, ReportText& text) {
  const fs::path& dir = r.folder;
  // Under the table: the N_s the methods with auto ran with and its range over the seeds, then one
  // line per selection with its values and every seed's N_s.
  std::string switch_lines, switch_ranges;
  for (const TaskArtifacts& a : r.artifacts) {
    for (size_t i = 0; i < a.switch_times.size(); ++i) {
      switch_ranges += (switch_ranges.empty() ? " " : "; ") + a.task + " " +
                       format_switch_range(a.switch_times[i]);
      switch_lines += "- " + a.task + ": " + format_switch_time(a.switch_times[i]) + "\n";
#ifdef HCP_WITH_OPENCV
      const fs::path from = a.switch_folders[i] / "phases.png";
      std::error_code ec;
      if (fs::is_regular_file(from, ec)) {
        const fs::path to = figures / ("switch_" + slug(a.task) + "_" + std::to_string(i) + ".png");
        write_path_atomic(to, [&](const fs::path& tmp) { fs::copy_file(from, tmp); });
        switch_lines += "\n  ![phases, " + a.task + "](" + rel(to, dir) + ")\n";
      }
#endif
    }
  }
  if (!switch_lines.empty()) {
    text.results_markdown +=
        "\nSwitch time (sampler.prefix_steps: auto):" + switch_ranges + "\n" + switch_lines;
    write_file_atomic(dir / "results.md", text.results_markdown);
  }
}

// report.md's title and the lines on how and where the experiment ran.
void write_report_header(std::ostringstream& md, const Experiment& experiment) {
  const ExperimentSettings& s = experiment.settings;
  const SystemInfo info = system_info();
  md << "# Experiment `" << s.name << "`\n\n";
  if (!s.description.empty()) md << s.description << "\n\n";
  md << "Written " << now_text() << " by `hcp run " << experiment.config.source() << "`"
     << (experiment.overrides.empty() ? "" : " with overrides") << ". hcp " << info.hcp_version
     << ", LibTorch " << info.torch_version << ", " << info.threads << " threads on " << info.cores
     << " cores, BLAS " << info.blas << ".\n\n";
  const NumericsState numerics = numerics_state();
  md << "CPU " << info.cpu << " (" << numerics.cpu_flags << "); numerics " << numerics.describe()
     << ". "
     << (numerics.mode == Numerics::portable
             ? "The weights, episodes, Acc., Entropy and Mode are the same bit for bit on any "
               "x86-64 CPU with AVX2 and FMA and at any thread count (digest.json has the run's "
               "digest to compare)"
             : "The weights, episodes, Acc., Entropy and Mode are the same bit for bit on reruns "
               "on this CPU kind, but may differ on another (runtime.numerics: portable pins them)")
     << "; times never are (docs/reproducibility.md).\n\n";
}

// report.md's results: the table, its legend and every evaluation's metrics in full.
void write_report_results(std::ostringstream& md, const PipelineResult& r,
                          const ExperimentSettings& s, const ReportText& text) {
  md << "## Results\n\n" << text.results_markdown << "\n";
  md << "Acc. = successful episodes of " << s.eval.episodes
     << " (fixed seeds), [low, high] its 95% "
     << "Wilson score interval in percent; Entropy = Shannon "
     << "entropy in bits over the modes of the successful rollouts; Mode = distinct modes among "
     << "them; NFE = network evaluations per action sequence; ms/seq = median time of one policy "
     << "call at batch 1 (observation normalization, encoders, sampler loop), after warm-up.\n\n";
  md << "| task | method | NFE | success | entropy (bits) | D3IL entropy | modes | ms/seq median "
        "| p90 | batched call ms (batch) | episode s "
        "|\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto* list : {&r.results, &r.sweep}) {
    for (const EvaluatedMethod& m : *list) {
      const eval::RolloutMetrics& x = m.outcome.metrics;
      char line[512];
      std::snprintf(
          line, sizeof line,
          "| %s | %s | %d | %d/%d | %.3f | %.3f | %d | %.2f | %.2f | %.1f (%.1f) | %.2f |\n",
          m.task.c_str(), m.method.c_str(), m.nfe, x.successes, x.episodes,
          x.diversity.entropy_bits, x.diversity.entropy_d3il, x.diversity.distinct_modes,
          m.outcome.latency.median_ms, m.outcome.latency.p90_ms, x.call_ms_median, x.mean_batch,
          x.episode_s_mean);
      md << line;
    }
  }
  md << "\n";
}

// report.md's sections after the results: sweep, figures, rollouts, stages and the configuration.
void write_report_sections(std::ostringstream& md, const PipelineResult& r,
                           const Experiment& experiment, const ReportText& text,
                           const std::vector<std::string>& figure_lines,
                           const std::vector<std::string>& rollout_lines) {
  const fs::path& dir = r.folder;
  if (!r.sweep_key.empty()) {
    md << "## Sweep of `" << r.sweep_key << "`\n\n" << text.sweep_markdown << "\n";
  }
  if (!figure_lines.empty()) {
    md << "## Figures\n\n";
    for (const auto& f : figure_lines) md << f << "\n\n";
  }
  if (!rollout_lines.empty()) {
    md << "## Rollouts (coloured by mode)\n\n| task | method | rollouts |\n|---|---|---|\n";
    for (const auto& l : rollout_lines) md << l << "\n";
    md << "\n";
  }
  md << "## Stages\n\n| stage | task | state | time | folder |\n|---|---|---|---|---|\n";
  for (const StageStatus& st : r.stages) {
    md << "| " << st.label << " | " << st.task << " | " << st.state << " | "
       << (st.seconds > 0 ? format_duration(st.seconds) : "") << " | "
       << (st.folder.empty() ? "" : rel(st.folder, dir)) << " |\n";
  }
  md << "\nA stage's folder holds its config.yaml, log.txt and stage.json (the digests it was "
        "keyed on, its time and its summary); training stages also metrics.csv and "
        "checkpoints/.\n\n";
  md << "## Resolved configuration\n\n```yaml\n" << experiment.resolved_yaml() << "```\n";
}

}  // namespace

eval::ResultsTable results_table(const PipelineResult& result, const std::string& caption) {
  eval::ResultsTable table;
  table.caption = caption;
  table.methods = result.methods;
  table.tasks = result.tasks;
  for (const EvaluatedMethod& m : result.results) {
    eval::MethodResult cell = cell_of(m);
    set_bounds(cell, m, result.results);
    table.cells.push_back(cell);
  }
  return table;
}

ReportText write_report(const PipelineResult& r, const Experiment& experiment) {
  const ExperimentSettings& s = experiment.settings;
  const fs::path& dir = r.folder;
  const eval::ResultsTable table =
      results_table(r, s.name + (s.description.empty() ? "" : ": " + s.description));
  write_file_atomic(dir / "results.csv", eval::results_csv(table));
  ReportText text;
  text.results_markdown = eval::results_markdown(table);
  write_file_atomic(dir / "results.md", text.results_markdown);
  write_file_atomic(dir / "results.tex", eval::results_latex(table));
  if (!r.sweep_key.empty()) text.sweep_markdown = write_report_sweeps(r);

  // ---- figures ----------------------------------------------------------------------------------
  const fs::path figures = dir / "figures";
  fs::create_directories(figures);
  const std::vector<std::string> figure_lines = write_report_figures(r, figures);
  const std::vector<std::string> rollout_lines = copy_report_rollouts(r, figures);

  // ---- the switch times of prefix_steps: auto (docs/switch_time.md) -----------------------------
  add_report_switch_times(r, figures, text);

  // ---- report.md --------------------------------------------------------------------------------
  std::ostringstream md;
  write_report_header(md, experiment);
  write_report_results(md, r, s, text);
  write_report_sections(md, r, experiment, text, figure_lines, rollout_lines);
  write_file_atomic(dir / "report.md", md.str());
  return text;
}

}  // namespace hcp::experiment
