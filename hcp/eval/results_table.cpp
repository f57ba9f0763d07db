#include "hcp/eval/results_table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <sstream>

#include "hcp/eval/wilson_interval.h"

namespace hcp::eval {
namespace {

// ---- number formatting --------------------------------------------------------------------------

std::string printf_string(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

/// "nan", "inf", "-inf" for non-finite values (a NaN must stay visible, as in metrics.csv).
std::string non_finite(double value) {
  if (std::isnan(value)) return "nan";
  return value > 0 ? "inf" : "-inf";
}

/// Full precision for CSV: up to 10 significant digits (as hcp/core/metrics_writer.cpp writes).
std::string csv_number(double value) {
  if (!std::isfinite(value)) return non_finite(value);
  return printf_string("%.10g", value);
}

/// `value` rounded to `decimals` places, halves away from zero. The nudge makes a mean such as
/// (0.99 + 2.52) / 2, stored as 1.75499999..., round as the 1.755 it stands for.
double round_to(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  const double scaled = value * scale;
  return std::round(scaled + std::copysign(1e-9 * std::max(1.0, std::abs(scaled)), scaled)) / scale;
}

/// Acc. in percent with at most one decimal: 0.89 -> "89%", 0.875 -> "87.5%".
std::string format_percent(double rate) {
  if (!std::isfinite(rate)) return non_finite(rate);
  const double percent = round_to(rate * 100.0, 1);
  if (percent == std::round(percent)) return printf_string("%.0f", percent) + "%";
  return printf_string("%.1f", percent) + "%";
}

/// Acc. with its 95% Wilson score interval in whole percent: 70 of 100 -> "70% [60, 78]". The
/// rate alone when there are no episodes to bound it.
std::string format_accuracy(double rate, int successes, int episodes) {
  const std::optional<WilsonInterval> interval = wilson_interval(successes, episodes);
  if (!interval) return format_percent(rate);
  return format_percent(rate) + " [" + printf_string("%.0f", round_to(100.0 * interval->low, 0)) +
         ", " + printf_string("%.0f", round_to(100.0 * interval->high, 0)) + "]";
}

/// Score (a mean of values in 0..1) with two decimals and its 95% bootstrap interval:
/// "0.82 [0.77, 0.86]"; "-" for a cell without one.
std::string format_score(const MethodResult* cell) {
  if (!cell || !cell->scored) return "-";
  const auto two = [](double v) {
    return std::isfinite(v) ? printf_string("%.2f", round_to(v, 2)) : non_finite(v);
  };
  return two(cell->score) + " [" + two(cell->score_low) + ", " + two(cell->score_high) + "]";
}

/// Entropy in bits with two decimals.
std::string format_entropy(double bits) {
  if (!std::isfinite(bits)) return non_finite(bits);
  return printf_string("%.2f", round_to(bits, 2));
}

/// NFE as an integer when integral, else with up to two decimals ("12.5").
std::string format_nfe(double nfe) {
  if (!std::isfinite(nfe)) return non_finite(nfe);
  if (std::abs(nfe - std::round(nfe)) < 1e-9) return printf_string("%.0f", nfe);
  std::string text = printf_string("%.2f", nfe);
  while (text.back() == '0') text.pop_back();
  if (text.back() == '.') text.pop_back();
  return text;
}

/// Milliseconds with two decimals below 10, one below 100, none above: "3.43", "24.4", "244".
std::string format_ms(double ms) {
  if (!std::isfinite(ms)) return non_finite(ms);
  const double magnitude = std::abs(ms);
  if (magnitude >= 99.95) return printf_string("%.0f", round_to(ms, 0));
  if (magnitude >= 9.995) return printf_string("%.1f", round_to(ms, 1));
  return printf_string("%.2f", round_to(ms, 2));
}

// ---- text escaping ------------------------------------------------------------------------------

}  // namespace

std::string csv_text(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

namespace {

/// A pipe would end the markdown cell.
std::string markdown_text(const std::string& text) {
  std::string escaped;
  for (const char c : text) {
    if (c == '|') escaped += '\\';
    escaped += c;
  }
  return escaped;
}

/// Escapes the LaTeX specials _ % & # $ { } ~ ^ \ for text mode.
std::string latex_escape(const std::string& text) {
  std::string escaped;
  for (const char c : text) {
    switch (c) {
      case '\\':
        escaped += "\\textbackslash{}";
        break;
      case '~':
        escaped += "\\textasciitilde{}";
        break;
      case '^':
        escaped += "\\textasciicircum{}";
        break;
      case '_':
      case '%':
      case '&':
      case '#':
      case '$':
      case '{':
      case '}':
        escaped += '\\';
        escaped += c;
        break;
      default:
        escaped += c;
    }
  }
  return escaped;
}

/// A method or task name for LaTeX: escaped, with the paper's switch time "t_s*" as $t_s^\ast$.
std::string latex_name(const std::string& name) {
  static const std::string switch_time = "t_s*";
  std::string out;
  size_t start = 0;
  for (size_t hit; (hit = name.find(switch_time, start)) != std::string::npos;
       start = hit + switch_time.size()) {
    out += latex_escape(name.substr(start, hit - start)) + "$t_s^\\ast$";
  }
  return out + latex_escape(name.substr(start));
}

std::string join(const std::vector<std::string>& items, const std::string& separator) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? separator : "") + items[i];
  return out;
}

// ---- table layout -------------------------------------------------------------------------------

/// `listed` when given, else the values of `field` over the cells in first-seen order.
std::vector<std::string> order_of(const std::vector<std::string>& listed,
                                  const std::vector<MethodResult>& cells,
                                  std::string MethodResult::*field) {
  if (!listed.empty()) return listed;
  std::vector<std::string> seen;
  for (const MethodResult& cell : cells) {
    if (std::find(seen.begin(), seen.end(), cell.*field) == seen.end()) seen.push_back(cell.*field);
  }
  return seen;
}

/// The rows and column groups a table prints, and the method's cells in task order.
struct Layout {
  std::vector<std::string> methods;
  std::vector<std::string> tasks;
  std::vector<bool> scored;  ///< per task: a cell has a Score, so the task gets its column

  explicit Layout(const ResultsTable& table)
      : methods(order_of(table.methods, table.cells, &MethodResult::method)),
        tasks(order_of(table.tasks, table.cells, &MethodResult::task)) {
    for (const std::string& task : tasks) {
      scored.push_back(
          std::any_of(table.cells.begin(), table.cells.end(),
                      [&](const MethodResult& c) { return c.task == task && c.scored; }));
    }
  }

  std::vector<const MethodResult*> cells_of(const ResultsTable& table,
                                            const std::string& method) const {
    std::vector<const MethodResult*> found;
    for (const std::string& task : tasks) {
      if (const MethodResult* cell = table.find(method, task)) found.push_back(cell);
    }
    return found;
  }
};

/// One method's cells of one task: Acc. (with its interval), Score where the task has one,
/// Entropy and Mode; "-" for each when the method has no cell there. `escape` prepares the Acc.
/// text for the table's format.
void append_task_cells(std::vector<std::string>& row, const MethodResult* cell, bool scored,
                       const std::function<std::string(std::string)>& escape) {
  row.push_back(cell ? escape(format_accuracy(cell->success_rate, cell->successes, cell->episodes))
                     : "-");
  if (scored) row.push_back(format_score(cell));
  if (cell) {
    row.insert(row.end(), {format_entropy(cell->entropy_bits), std::to_string(cell->modes)});
  } else {
    row.insert(row.end(), {"-", "-"});
  }
}

/// One value for the whole row when all tasks agree, else every task's value joined by "/"
/// (in task order; "-" when the method has no cell at all).
std::string row_value(const std::vector<const MethodResult*>& cells,
                      const std::function<std::string(const MethodResult&)>& format) {
  if (cells.empty()) return "-";
  std::vector<std::string> values;
  for (const MethodResult* cell : cells) values.push_back(format(*cell));
  const bool all_same = std::all_of(values.begin(), values.end(),
                                    [&](const std::string& v) { return v == values[0]; });
  return all_same ? values[0] : join(values, "/");
}

/// The paper's Overall columns: mean Acc. and mean entropy over the tasks the method has, and
/// the episodes and successes pooled over those tasks for Acc.'s interval.
struct Overall {
  bool any = false;
  double success_rate = 0;
  double entropy_bits = 0;
  int episodes = 0;
  int successes = 0;
};

Overall overall_of(const std::vector<const MethodResult*>& cells) {
  Overall overall;
  if (cells.empty()) return overall;
  overall.any = true;
  for (const MethodResult* cell : cells) {
    overall.success_rate += cell->success_rate;
    overall.entropy_bits += cell->entropy_bits;
    overall.episodes += cell->episodes;
    overall.successes += cell->successes;
  }
  overall.success_rate /= static_cast<double>(cells.size());
  overall.entropy_bits /= static_cast<double>(cells.size());
  return overall;
}

// Appends the Overall columns (success over the tasks, entropy) of a row of `cells`, "-" without
// any; `accuracy(rate, successes, episodes)` writes the success cell in the table's format.
template <class Accuracy>
void append_overall(std::vector<std::string>& row, const std::vector<const MethodResult*>& cells,
                    Accuracy accuracy) {
  const Overall overall = overall_of(cells);
  row.push_back(overall.any ? accuracy(overall.success_rate, overall.successes, overall.episodes)
                            : "-");
  row.push_back(overall.any ? format_entropy(overall.entropy_bits) : "-");
}

// ---- CSV rows -----------------------------------------------------------------------------------

const char* const kResultFields =
    "method,task,nfe,episodes,successes,success_rate,entropy_bits,entropy_d3il,modes,ms_median,"
    "ms_p90,batch,episode_s,success_rate_low,success_rate_high,gap_closed,untrained_jump_times,"
    "score,score_low,score_high";

/// A bound of the 95% Wilson interval as a fraction; "nan" without episodes.
std::string csv_bound(const MethodResult& r, double WilsonInterval::*bound) {
  const std::optional<WilsonInterval> interval = wilson_interval(r.successes, r.episodes);
  return csv_number(interval ? (*interval).*bound : std::nan(""));
}

std::string csv_fields(const MethodResult& r, const ResultsTable* table = nullptr) {
  std::vector<std::string> cells = {csv_text(r.method),
                                    csv_text(r.task),
                                    csv_number(r.nfe),
                                    std::to_string(r.episodes),
                                    std::to_string(r.successes),
                                    csv_number(r.success_rate),
                                    csv_number(r.entropy_bits),
                                    csv_number(r.entropy_d3il),
                                    std::to_string(r.modes),
                                    csv_number(r.ms_median),
                                    csv_number(r.ms_p90),
                                    csv_number(r.batch),
                                    csv_number(r.episode_s),
                                    csv_bound(r, &WilsonInterval::low),
                                    csv_bound(r, &WilsonInterval::high)};
  std::string gap;
  if (table) {
    std::string why;
    const std::optional<double> g = gap_closed(*table, r, &why);
    gap = g ? csv_number(*g) : (why == "-" ? "" : "undefined");
  }
  cells.push_back(gap);
  cells.push_back(csv_text(r.untrained_jump_times));
  for (const double v : {r.score, r.score_low, r.score_high}) {
    cells.push_back(r.scored ? csv_number(v) : "");
  }
  return join(cells, ",");
}

/// The method column: the name, with a dagger when the row jumps from untrained times.
std::string method_label(const ResultsTable& table, const std::string& method) {
  for (const MethodResult& c : table.cells) {
    if (c.method == method && !c.untrained_jump_times.empty()) return method + " \u2020";
  }
  return method;
}

/// The footnote under a table with marked rows.
std::string untrained_note(const ResultsTable& table) {
  std::string out;
  std::vector<std::string> seen;
  for (const MethodResult& c : table.cells) {
    if (c.untrained_jump_times.empty() ||
        std::find(seen.begin(), seen.end(), c.method) != seen.end()) {
      continue;
    }
    seen.push_back(c.method);
    out += (out.empty() ? "" : "; ") + c.method + " from t = " + c.untrained_jump_times;
  }
  return out.empty() ? out
                     : "\u2020 jumps from times its student was not distilled for: " + out + ".";
}

bool any_bounds(const ResultsTable& table) {
  return std::any_of(table.cells.begin(), table.cells.end(),
                     [](const MethodResult& c) { return !c.ceiling.empty() || !c.floor.empty(); });
}

std::string format_gap(const ResultsTable& table, const MethodResult* cell) {
  if (!cell) return "-";
  std::string why;
  const std::optional<double> g = gap_closed(table, *cell, &why);
  if (!g) return why;
  return printf_string("%.2f", round_to(*g, 2));
}

}  // namespace

std::optional<double> gap_closed(const ResultsTable& table, const MethodResult& cell,
                                 std::string* why) {
  const MethodResult* ceiling =
      cell.ceiling.empty() ? nullptr : table.find(cell.ceiling, cell.task);
  const MethodResult* floor = cell.floor.empty() ? nullptr : table.find(cell.floor, cell.task);
  if (!ceiling || !floor) {
    if (why) *why = "-";
    return std::nullopt;
  }
  // In Score where the three have one (Push-T: Acc. at 0.95 coverage is near 0 for most rows,
  // the Score grades every episode), else in Acc.
  const bool by_score = cell.scored && ceiling->scored && floor->scored;
  const auto value = [by_score](const MethodResult& r) {
    return by_score ? r.score : r.success_rate;
  };
  const double span = value(*ceiling) - value(*floor);
  if (!(span > 0)) {
    if (why) *why = "undefined (ceiling <= floor)";
    return std::nullopt;
  }
  return (value(cell) - value(*floor)) / span;
}

const MethodResult* ResultsTable::find(const std::string& method, const std::string& task) const {
  for (const MethodResult& cell : cells) {
    if (cell.method == method && cell.task == task) return &cell;
  }
  return nullptr;
}

std::string results_csv(const ResultsTable& table) {
  const Layout layout(table);
  std::ostringstream out;
  out << kResultFields << "\n";
  // Cells in table order first, then any cell outside the listed methods and tasks, so that
  // nothing evaluated is dropped from the machine-readable file.
  std::vector<bool> written(table.cells.size(), false);
  for (const std::string& method : layout.methods) {
    for (const std::string& task : layout.tasks) {
      for (size_t i = 0; i < table.cells.size(); ++i) {
        if (!written[i] && table.cells[i].method == method && table.cells[i].task == task) {
          out << csv_fields(table.cells[i], &table) << "\n";
          written[i] = true;
        }
      }
    }
  }
  for (size_t i = 0; i < table.cells.size(); ++i) {
    if (!written[i]) out << csv_fields(table.cells[i], &table) << "\n";
  }
  return out.str();
}

std::string results_markdown(const ResultsTable& table) {
  const Layout layout(table);
  std::ostringstream out;
  if (!table.caption.empty()) out << "*" << markdown_text(table.caption) << "*\n\n";

  const bool gaps = any_bounds(table);
  std::vector<std::string> header = {"Method", "NFE", "ms/seq (median)"};
  for (size_t t = 0; t < layout.tasks.size(); ++t) {
    const std::string name = markdown_text(layout.tasks[t]);
    header.push_back(name + " Acc.");
    if (layout.scored[t]) header.push_back(name + " Score");
    header.insert(header.end(), {name + " Entropy", name + " Mode"});
    if (gaps) header.push_back(name + " Gap closed");
  }
  header.insert(header.end(), {"Overall Acc.", "Overall Entropy"});
  out << "| " << join(header, " | ") << " |\n";
  // The method column left-aligned, the numbers right-aligned.
  out << "|:---";
  for (size_t i = 1; i < header.size(); ++i) out << "|---:";
  out << "|\n";

  for (const std::string& method : layout.methods) {
    const auto cells = layout.cells_of(table, method);
    std::vector<std::string> row = {
        markdown_text(method_label(table, method)),
        row_value(cells, [](const MethodResult& r) { return format_nfe(r.nfe); }),
        row_value(cells, [](const MethodResult& r) { return format_ms(r.ms_median); })};
    for (size_t t = 0; t < layout.tasks.size(); ++t) {
      const MethodResult* cell = table.find(method, layout.tasks[t]);
      append_task_cells(row, cell, layout.scored[t], [](std::string text) { return text; });
      if (gaps) row.push_back(format_gap(table, cell));
    }
    append_overall(row, cells, format_accuracy);
    out << "| " << join(row, " | ") << " |\n";
  }
  const std::string note = untrained_note(table);
  if (!note.empty()) out << "\n" << note << "\n";
  return out.str();
}

std::string results_latex(const ResultsTable& table) {
  const Layout layout(table);
  const bool gaps = any_bounds(table);
  // Acc., (Score,) Entropy, Mode (, Gap) per task.
  const auto per_task = [&](size_t t) { return 3 + (layout.scored[t] ? 1 : 0) + (gaps ? 1 : 0); };
  std::ostringstream out;
  out << "% needs \\usepackage{booktabs}\n";
  out << "\\begin{table*}[t]\n";
  out << "  \\centering\n";
  if (!table.caption.empty())
    out << "  \\caption{\\textbf{" << latex_escape(table.caption) << "}}\n";
  out << "  \\small\n";
  // Methods, NFE, Time; three columns per task; two for Overall.
  out << "  \\begin{tabular}{lcc";
  for (size_t t = 0; t < layout.tasks.size(); ++t) out << " " << std::string(per_task(t), 'c');
  out << " cc}\n";
  out << "    \\toprule\n";

  // Group header: the task names over their three columns, Overall over its two.
  out << "     & &";
  for (size_t t = 0; t < layout.tasks.size(); ++t) {
    out << " & \\multicolumn{" << per_task(t) << "}{c}{" << latex_name(layout.tasks[t]) << "}";
  }
  out << " & \\multicolumn{2}{c}{Overall} \\\\\n";
  out << "    ";
  size_t first = 4;  // 1-based column of the first task's Acc.
  for (size_t t = 0; t <= layout.tasks.size(); ++t) {
    const size_t width = t < layout.tasks.size() ? per_task(t) : 2;
    out << (t ? " " : "") << "\\cmidrule(lr){" << first << "-" << first + width - 1 << "}";
    first += width;
  }
  out << "\n";

  std::vector<std::string> header = {"Methods", "NFE$\\downarrow$", "Time (ms)$\\downarrow$"};
  for (size_t t = 0; t < layout.tasks.size(); ++t) {
    header.push_back("Acc.$\\uparrow$");
    if (layout.scored[t]) header.push_back("Score$\\uparrow$");
    header.insert(header.end(), {"Entropy$\\uparrow$", "Mode$\\uparrow$"});
    if (gaps) header.push_back("Gap$\\uparrow$");
  }
  header.insert(header.end(), {"Acc.$\\uparrow$", "Entropy$\\uparrow$"});
  out << "    " << join(header, " & ") << " \\\\\n";
  out << "    \\midrule\n";

  const auto latex_accuracy = [](double rate, int successes, int episodes) {
    return latex_escape(format_accuracy(rate, successes, episodes));
  };
  for (const std::string& method : layout.methods) {
    const auto cells = layout.cells_of(table, method);
    std::vector<std::string> row = {
        latex_name(method) + (method_label(table, method) == method ? "" : "$^\\dagger$"),
        row_value(cells, [](const MethodResult& r) { return format_nfe(r.nfe); }),
        row_value(cells, [](const MethodResult& r) { return format_ms(r.ms_median); })};
    for (size_t t = 0; t < layout.tasks.size(); ++t) {
      const MethodResult* cell = table.find(method, layout.tasks[t]);
      append_task_cells(row, cell, layout.scored[t], latex_escape);
      if (gaps) {
        const std::string gap = format_gap(table, cell);
        row.push_back(gap.rfind("undefined", 0) == 0 ? "undef." : gap);
      }
    }
    append_overall(row, cells, latex_accuracy);
    out << "    " << join(row, " & ") << " \\\\\n";
  }
  out << "    \\bottomrule\n";
  out << "  \\end{tabular}\n";
  const std::string note = untrained_note(table);
  if (!note.empty())
    out << "  \\par\\footnotesize $^\\dagger$" << latex_escape(note.substr(note.find(' '))) << "\n";
  out << "\\end{table*}\n";
  return out.str();
}

std::string sweep_csv(const SweepTable& table) {
  std::ostringstream out;
  out << csv_text(table.key) << "," << kResultFields << "\n";
  for (const SweepPoint& point : table.points) {
    out << csv_text(point.value) << "," << csv_fields(point.result) << "\n";
  }
  return out.str();
}

std::string sweep_markdown(const SweepTable& table) {
  std::ostringstream out;
  if (!table.task.empty()) out << "*" << markdown_text(table.task) << "*\n\n";
  const bool scored = std::any_of(table.points.begin(), table.points.end(),
                                  [](const SweepPoint& p) { return p.result.scored; });
  out << "| " << markdown_text(table.key) << " | NFE | Acc. | " << (scored ? "Score | " : "")
      << "Entropy | Mode | ms/seq |\n";
  out << (scored ? "|---:|---:|---:|---:|---:|---:|---:|\n" : "|---:|---:|---:|---:|---:|---:|\n");
  for (const SweepPoint& point : table.points) {
    const MethodResult& r = point.result;
    out << "| " << markdown_text(point.value) << " | " << format_nfe(r.nfe) << " | "
        << format_accuracy(r.success_rate, r.successes, r.episodes) << " | "
        << (scored ? format_score(&r) + " | " : "") << format_entropy(r.entropy_bits) << " | "
        << r.modes << " | " << format_ms(r.ms_median) << " |\n";
  }
  return out.str();
}

}  // namespace hcp::eval
