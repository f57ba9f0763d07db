// Tables of evaluation results in the layout of the paper's Table I ("Main Results in Simulated
// Multi-Modal Tasks"): Methods, NFE, then per task Acc. / Entropy / Mode, then Overall Acc. /
// Entropy, where Overall is the mean over the tasks the method was evaluated on. Written as CSV
// (every field, for scripts), GitHub markdown (for reports) and LaTeX (booktabs, for the paper).
// Plus sweep tables: one method at several values of one config key (e.g. sampler.prefix_steps).
// Every Acc. carries its 95% Wilson score interval (hcp/eval/wilson_interval.h), from the cell's
// episodes and successes: 100 episodes leave about +-10 points of sampling noise at 50%.
//
// std only: callers fill MethodResult from eval::RolloutMetrics.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace hcp::eval {

/// One method evaluated on one task.
struct MethodResult {
  std::string method;       ///< display name, e.g. "DP-ddpm", "HCP w/o t_s*"
  std::string task;         ///< display name, e.g. "Avoiding-Sim"
  double nfe = 0;           ///< network evaluations per action sequence
  int episodes = 0;         ///< rollouts run
  int successes = 0;        ///< rollouts that succeeded
  double success_rate = 0;  ///< successes / episodes, 0..1 (the paper's Acc.)
  /// DP's Score where the task has one (RolloutMetrics::scored): the mean of each episode's
  /// maximum reward, with its 95% bootstrap interval. A task with a scored cell gets a Score
  /// column after its Acc.
  bool scored = false;
  double score = 0, score_low = 0, score_high = 0;
  double entropy_bits = 0;  ///< Shannon entropy (log2) over the modes of successful rollouts
  double entropy_d3il = 0;  ///< the same with ln, normalised by ln(num modes) (D3IL's figure)
  int modes = 0;            ///< distinct modes among successful rollouts
  double ms_median = 0;     ///< wall time (ms) of one policy call: one action sequence per env
  double ms_p90 = 0;        ///< 90th percentile of the same
  double batch = 1;         ///< envs served per timed call
  double episode_s = 0;     ///< mean wall time (s) of one episode
  /// A student row's bounds at the same t_s and seeds (docs/method.md): the methods of the
  /// teacher's ODE from its x_{t_s} (ceiling) and its one-step denoiser there (floor), empty
  /// when the row has none. They give its gap closed (gap_closed()).
  std::string ceiling, floor;
  /// Jump times its student was not distilled for ("74, 79"); the row is marked with a dagger.
  std::string untrained_jump_times;
};

struct ResultsTable {
  std::string caption;  ///< e.g. "Simulated multi-modal tasks (quickstart)"; may be empty
  std::vector<std::string> methods;  ///< row order; empty: the cells' methods in first-seen order
  std::vector<std::string> tasks;    ///< column-group order; empty: the cells' tasks, first seen
  std::vector<MethodResult> cells;   ///< any subset of methods x tasks; missing cells print "-"

  /// The first cell of (method, task), or nullptr.
  const MethodResult* find(const std::string& method, const std::string& task) const;
};

/// (student - floor) / (ceiling - floor) in Score when the cell and both bounds have one (Push-T),
/// else in success rate, for `cell`, from the cells of its
/// ceiling and floor methods on the same task. nullopt with `why` "undefined (ceiling <= floor)"
/// when the ceiling is not above the floor, or "-" when the cell has no bounds in the table.
std::optional<double> gap_closed(const ResultsTable& table, const MethodResult& cell,
                                 std::string* why);

/// Header, then one row per cell (in row order, task order; cells of unlisted methods or tasks
/// last), every MethodResult field, then success_rate_low and success_rate_high: the 95% Wilson
/// interval of successes / episodes as fractions like success_rate ("nan" for 0 episodes; last,
/// so that the earlier columns keep their positions), gap_closed (a number, "undefined" or empty)
/// and untrained_jump_times. Text fields are quoted per RFC 4180 when
/// they contain a comma, a quote or a line break; numbers are written with up to 10 significant
/// digits, "nan" and "inf" as they are. Lines end in "\n".
std::string results_csv(const ResultsTable& table);

/// One CSV field (RFC 4180): a text with a comma, a quote or a line break is quoted, quotes
/// doubled.
std::string csv_text(const std::string& text);

/// A GitHub markdown table, preceded by the caption in italics when there is one (with a
/// "<task> Gap closed" column after each task's Mode when any cell has bounds, and a dagger on the
/// rows with untrained jump times, explained under the table):
///   | Method | NFE | ms/seq (median) | <task> Acc. | <task> Entropy | <task> Mode | ... |
///   Overall Acc. | Overall Entropy |
/// Acc. in percent with at most one decimal ("89%", "87.5%"), followed by its 95% Wilson interval
/// in whole percent ("70% [60, 78]"; the rate alone for 0 episodes); entropy (bits) with two
/// decimals, NFE as an integer when integral; a method whose NFE (or ms) differs between tasks
/// shows the values joined by "/", in task order. Overall = mean over the tasks where the method
/// has a cell; Overall Acc.'s interval pools the episodes and successes of those tasks (its
/// centre is the mean when every task ran the same number of episodes, as `hcp run` does).
std::string results_markdown(const ResultsTable& table);

/// A complete table* environment (needs \usepackage{booktabs}) laid out like Table I with a
/// "Time (ms)" column after NFE: \toprule, a \multicolumn header per task group with \cmidrule
/// under it, \midrule, one row per method, \bottomrule. Cells as in results_markdown (Acc. as
/// "70\% [60, 78]"). LaTeX specials in names and caption are escaped, and "t_s*" in a name is
/// typeset as $t_s^\ast$.
std::string results_latex(const ResultsTable& table);

/// One point of a sweep: the config value (as written in the YAML override) and its result.
struct SweepPoint {
  std::string value;    ///< e.g. "5" for sampler.prefix_steps=5
  MethodResult result;  ///< the method at that value
};

struct SweepTable {
  std::string key;                 ///< the swept config key, e.g. "sampler.prefix_steps"
  std::string task;                ///< display name of the task; may be empty
  std::vector<SweepPoint> points;  ///< in sweep order
};

/// Header `<key>,method,task,nfe,...` (the columns of results_csv), one row per point.
std::string sweep_csv(const SweepTable& table);

/// `| <key> | NFE | Acc. | Entropy | Mode | ms/seq |`, one row per point (Acc. with its interval,
/// as in results_markdown), preceded by "*<task>*" in italics when the task is named.
std::string sweep_markdown(const SweepTable& table);

}  // namespace hcp::eval
