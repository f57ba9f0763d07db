// Results tables in the layout of the paper's Table I: exact CSV and markdown text, the LaTeX
// table's structure and escaping, Overall means over the tasks a method has, sweep tables, and
// the 95% Wilson interval every Acc. carries.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/eval/results_table.h"
#include "hcp/eval/wilson_interval.h"

using hcp::eval::MethodResult;
using hcp::eval::ResultsTable;

namespace {

MethodResult cell(const std::string& method, const std::string& task, double nfe, int episodes,
                  int successes, double entropy_bits, double entropy_d3il, int modes,
                  double ms_median, double ms_p90, double episode_s) {
  MethodResult r;
  r.method = method;
  r.task = task;
  r.nfe = nfe;
  r.episodes = episodes;
  r.successes = successes;
  r.success_rate = static_cast<double>(successes) / episodes;
  r.entropy_bits = entropy_bits;
  r.entropy_d3il = entropy_d3il;
  r.modes = modes;
  r.ms_median = ms_median;
  r.ms_p90 = ms_p90;
  r.batch = 10;
  r.episode_s = episode_s;
  return r;
}

// 2 methods x 2 tasks, HCP missing on Push-T-Sim; DP-ddpm's NFE and time differ between tasks.
ResultsTable two_by_two() {
  ResultsTable table;
  table.caption = "Table I";
  table.methods = {"DP-ddpm", "HCP w/o t_s*"};
  table.tasks = {"Push-T-Sim", "Avoiding-Sim"};
  table.cells = {cell("HCP w/o t_s*", "Avoiding-Sim", 5, 40, 35, 1.5, 0.33, 3, 3.431, 4, 0.5),
                 cell("DP-ddpm", "Push-T-Sim", 80, 100, 69, 0.99, 0.5, 2, 244.4, 250, 1.5),
                 cell("DP-ddpm", "Avoiding-Sim", 100, 100, 89, 2.52, 0.55, 6, 31.25, 40, 2.25)};
  return table;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

size_t count_of(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("results_table: find returns the cell or nullptr", "[results_table]") {
  const ResultsTable table = two_by_two();
  REQUIRE(table.find("DP-ddpm", "Avoiding-Sim") != nullptr);
  CHECK(table.find("DP-ddpm", "Avoiding-Sim")->modes == 6);
  CHECK(table.find("HCP w/o t_s*", "Push-T-Sim") == nullptr);
  CHECK(table.find("nobody", "Avoiding-Sim") == nullptr);
}

TEST_CASE("results_table: CSV has every field, rows in table order", "[results_table]") {
  CHECK(hcp::eval::results_csv(two_by_two()) ==
        "method,task,nfe,episodes,successes,success_rate,entropy_bits,entropy_d3il,modes,"
        "ms_median,ms_p90,batch,episode_s,success_rate_low,success_rate_high,gap_closed,"
        "untrained_jump_times,score,score_low,score_high\n"
        "DP-ddpm,Push-T-Sim,80,100,69,0.69,0.99,0.5,2,244.4,250,10,1.5,0.593739442,0.7722030285,,"
        ",,,\n"
        "DP-ddpm,Avoiding-Sim,100,100,89,0.89,2.52,0.55,6,31.25,40,10,2.25,0.8136870343,"
        "0.9374580367,,,,,\n"
        "HCP w/o t_s*,Avoiding-Sim,5,40,35,0.875,1.5,0.33,3,3.431,4,10,0.5,0.7388788003,"
        "0.9454049978,,,,,\n");
}

TEST_CASE("results_table: CSV quotes text per RFC 4180 and keeps NaN visible", "[results_table]") {
  ResultsTable table;
  MethodResult r = cell("HCP, \"fast\"", "Push-T\nSim", 25, 10, 0, 0, 0, 0, 1, 2, 3);
  r.entropy_bits = std::nan("");
  table.cells = {r};
  const std::vector<std::string> lines = lines_of(hcp::eval::results_csv(table));
  REQUIRE(lines.size() == 3);  // the quoted line break splits the row in two text lines
  CHECK(lines[1] == "\"HCP, \"\"fast\"\"\",\"Push-T");
  CHECK(lines[2] == "Sim\",25,10,0,0,nan,0,0,1,2,10,3,0,0.277532803,,,,,");
}

TEST_CASE("results_table: markdown is Table I with a missing cell and Overall means",
          "[results_table]") {
  CHECK(hcp::eval::results_markdown(two_by_two()) ==
        "*Table I*\n"
        "\n"
        "| Method | NFE | ms/seq (median) | Push-T-Sim Acc. | Push-T-Sim Entropy | "
        "Push-T-Sim Mode | Avoiding-Sim Acc. | Avoiding-Sim Entropy | Avoiding-Sim Mode | "
        "Overall Acc. | Overall Entropy |\n"
        "|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
        // Overall: (69% + 89%) / 2 = 79%, (0.99 + 2.52) / 2 = 1.755 -> 1.76; the interval of
        // 158 of 200.
        "| DP-ddpm | 80/100 | 244/31.3 | 69% [59, 77] | 0.99 | 2 | 89% [81, 94] | 2.52 | 6 | "
        "79% [73, 84] | 1.76 |\n"
        // Overall over the one task HCP has.
        "| HCP w/o t_s* | 5 | 3.43 | - | - | - | 87.5% [74, 95] | 1.50 | 3 | 87.5% [74, 95] | "
        "1.50 |\n");
}

TEST_CASE("results_table: markdown without caption, derived order, a method without cells",
          "[results_table]") {
  ResultsTable table;
  table.cells = {cell("DP-ddim", "Avoiding-Sim", 50, 4, 4, 0, 0, 1, 12, 13, 1)};
  CHECK(hcp::eval::results_markdown(table) ==
        "| Method | NFE | ms/seq (median) | Avoiding-Sim Acc. | Avoiding-Sim Entropy | "
        "Avoiding-Sim Mode | Overall Acc. | Overall Entropy |\n"
        "|:---|---:|---:|---:|---:|---:|---:|---:|\n"
        "| DP-ddim | 50 | 12.0 | 100% [51, 100] | 0.00 | 1 | 100% [51, 100] | 0.00 |\n");

  table.methods = {"DP-ddim", "Never | run"};
  const std::vector<std::string> lines = lines_of(hcp::eval::results_markdown(table));
  REQUIRE(lines.size() == 4);
  CHECK(lines[3] == "| Never \\| run | - | - | - | - | - | - | - |");
}

TEST_CASE("results_table: LaTeX is a booktabs table* with consistent columns", "[results_table]") {
  ResultsTable table = two_by_two();
  table.caption = "Results 100% & more";
  table.methods.push_back("x_1 #2 $3 {4} ~5 ^6 \\7");
  table.cells.push_back(
      cell("x_1 #2 $3 {4} ~5 ^6 \\7", "Push-T-Sim", 12.5, 10, 5, 0.5, 0.1, 2, 1.0, 1.0, 1.0));
  const std::string latex = hcp::eval::results_latex(table);
  INFO(latex);

  CHECK(latex.find("\\begin{table*}") != std::string::npos);
  CHECK(latex.find("\\end{table*}") != std::string::npos);
  CHECK(count_of(latex, "\\toprule") == 1);
  CHECK(count_of(latex, "\\midrule") == 1);
  CHECK(count_of(latex, "\\bottomrule") == 1);
  CHECK(latex.find("\\caption{\\textbf{Results 100\\% \\& more}}") != std::string::npos);
  CHECK(latex.find("\\multicolumn{3}{c}{Push-T-Sim}") != std::string::npos);
  CHECK(latex.find("\\multicolumn{3}{c}{Avoiding-Sim}") != std::string::npos);
  CHECK(latex.find("\\multicolumn{2}{c}{Overall}") != std::string::npos);
  CHECK(latex.find("\\cmidrule(lr){4-6} \\cmidrule(lr){7-9} \\cmidrule(lr){10-11}") !=
        std::string::npos);
  CHECK(latex.find("Time (ms)") != std::string::npos);
  CHECK(latex.find("HCP w/o $t_s^\\ast$ & 5 & 3.43 & - & - & - & 87.5\\% [74, 95] & 1.50 & 3 & "
                   "87.5\\% [74, 95] & 1.50 \\\\") != std::string::npos);
  CHECK(latex.find("x\\_1 \\#2 \\$3 \\{4\\} \\textasciitilde{}5 \\textasciicircum{}6 "
                   "\\textbackslash{}7 & 12.5 &") != std::string::npos);

  // The tabular spec's column count against the cells of every row.
  const size_t spec_at = latex.find("\\begin{tabular}{");
  REQUIRE(spec_at != std::string::npos);
  const size_t spec_begin = spec_at + std::string("\\begin{tabular}{").size();
  const std::string spec = latex.substr(spec_begin, latex.find('}', spec_begin) - spec_begin);
  const auto columns = static_cast<size_t>(std::count_if(
      spec.begin(), spec.end(), [](char c) { return c == 'l' || c == 'c' || c == 'r'; }));
  CHECK(columns == 3 + 3 * 2 + 2);
  int rows = 0;
  for (const std::string& line : lines_of(latex)) {
    if (line.find("\\\\") == std::string::npos) continue;
    std::string cells_line = line;
    // Escaped ampersands are text, not cell separators.
    for (size_t at; (at = cells_line.find("\\&")) != std::string::npos;) cells_line.erase(at, 2);
    size_t spanned = count_of(cells_line, "&") + 1;
    // A \multicolumn{n} cell covers n columns.
    for (size_t at = cells_line.find("\\multicolumn{"); at != std::string::npos;
         at = cells_line.find("\\multicolumn{", at + 1)) {
      spanned += static_cast<size_t>(std::stoi(cells_line.substr(at + 13))) - 1;
    }
    CHECK(spanned == columns);
    ++rows;
  }
  CHECK(rows == 2 + 3);  // two header rows, three methods
}

TEST_CASE("results_table: sweep CSV and markdown", "[results_table]") {
  hcp::eval::SweepTable sweep;
  sweep.key = "sampler.prefix_steps";
  sweep.task = "Avoiding-Sim";
  sweep.points = {{"5", cell("HCP", "Avoiding-Sim", 6, 8, 7, 0.5, 0.1, 2, 2.5, 3, 1)},
                  {"25", cell("HCP", "Avoiding-Sim", 26, 8, 6, 1.25, 0.2, 3, 10.25, 11, 2)}};
  CHECK(
      hcp::eval::sweep_csv(sweep) ==
      "sampler.prefix_steps,method,task,nfe,episodes,successes,success_rate,entropy_bits,"
      "entropy_d3il,modes,ms_median,ms_p90,batch,episode_s,success_rate_low,success_rate_high,"
      "gap_closed,untrained_jump_times,score,score_low,score_high\n"
      "5,HCP,Avoiding-Sim,6,8,7,0.875,0.5,0.1,2,2.5,3,10,1,0.5291118149,0.9775825088,,,,,\n"
      "25,HCP,Avoiding-Sim,26,8,6,0.75,1.25,0.2,3,10.25,11,10,2,0.4092754279,0.9285207879,,,,,\n");
  CHECK(hcp::eval::sweep_markdown(sweep) ==
        "*Avoiding-Sim*\n"
        "\n"
        "| sampler.prefix_steps | NFE | Acc. | Entropy | Mode | ms/seq |\n"
        "|---:|---:|---:|---:|---:|---:|\n"
        "| 5 | 6 | 87.5% [53, 98] | 0.50 | 2 | 2.50 |\n"
        "| 25 | 26 | 75% [41, 93] | 1.25 | 3 | 10.3 |\n");
}

TEST_CASE("wilson_interval: known values at 95%", "[results_table][wilson]") {
  using hcp::eval::wilson_interval;
  // {successes, n, low, high}; unlike the normal approximation, no zero-width interval at 0 or n.
  const double known[][4] = {
      {70, 100, 0.604, 0.781}, {0, 100, 0.0, 0.037}, {100, 100, 0.963, 1.0}, {1, 3, 0.061, 0.792}};
  for (const auto& [k, n, low, high] : known) {
    INFO(k << " of " << n);
    const auto interval = wilson_interval(static_cast<int>(k), static_cast<int>(n));
    REQUIRE(interval);
    CHECK(interval->low == Approx(low).margin(5e-4));
    CHECK(interval->high == Approx(high).margin(5e-4));
    CHECK(interval->high <= 1.0);
  }
  CHECK(wilson_interval(0, 100)->low == 0.0);
  CHECK(wilson_interval(100, 100)->high == Approx(1.0).margin(1e-12));
  // 100 episodes at 50%: about +-9.6 points.
  const auto half = wilson_interval(50, 100);
  REQUIRE(half);
  CHECK(half->high - half->low == Approx(0.192).margin(5e-4));
}

TEST_CASE("wilson_interval: none for 0 trials, impossible counts throw",
          "[results_table][wilson]") {
  CHECK_FALSE(hcp::eval::wilson_interval(0, 0).has_value());
  CHECK_THROWS_AS(hcp::eval::wilson_interval(4, 3), hcp::Error);
  CHECK_THROWS_AS(hcp::eval::wilson_interval(-1, 3), hcp::Error);
  CHECK_THROWS_AS(hcp::eval::wilson_interval(0, -1), hcp::Error);
}

TEST_CASE("results_table: Acc. cells carry the interval in markdown, LaTeX and CSV",
          "[results_table][wilson]") {
  ResultsTable table;
  table.cells = {cell("DP-ddpm", "Avoiding-Sim", 80, 100, 70, 4.13, 0.9, 20, 205, 210, 3)};
  const std::vector<std::string> md = lines_of(hcp::eval::results_markdown(table));
  REQUIRE(md.size() == 3);
  CHECK(md[2] == "| DP-ddpm | 80 | 205 | 70% [60, 78] | 4.13 | 20 | 70% [60, 78] | 4.13 |");

  CHECK(hcp::eval::results_latex(table).find(
            "DP-ddpm & 80 & 205 & 70\\% [60, 78] & 4.13 & 20 & 70\\% [60, 78] & 4.13 \\\\") !=
        std::string::npos);

  const std::vector<std::string> csv = lines_of(hcp::eval::results_csv(table));
  REQUIRE(csv.size() == 2);
  CHECK(csv[1] ==
        "DP-ddpm,Avoiding-Sim,80,100,70,0.7,4.13,0.9,20,205,210,10,3,0.6041514529,"
        "0.7810511476,,,,,");
}

TEST_CASE("results_table: a cell without episodes prints the rate alone",
          "[results_table][wilson]") {
  ResultsTable table;
  MethodResult r = cell("HCP", "Push-T-Sim", 26, 1, 0, 1, 0.5, 2, 50, 60, 2);
  r.episodes = 0;  // a caller that filled only the rate
  r.success_rate = 0.5;
  table.cells = {r};
  const std::vector<std::string> md = lines_of(hcp::eval::results_markdown(table));
  REQUIRE(md.size() == 3);
  CHECK(md[2] == "| HCP | 26 | 50.0 | 50% | 1.00 | 2 | 50% | 1.00 |");
  CHECK(hcp::eval::results_latex(table).find(
            "HCP & 26 & 50.0 & 50\\% & 1.00 & 2 & 50\\% & 1.00 \\\\") != std::string::npos);
  const std::vector<std::string> csv = lines_of(hcp::eval::results_csv(table));
  REQUIRE(csv.size() == 2);
  CHECK(csv[1] == "HCP,Push-T-Sim,26,0,0,0.5,1,0.5,2,50,60,10,2,nan,nan,,,,,");
}

TEST_CASE("results_table: Overall Acc.'s interval pools episodes and successes over the tasks",
          "[results_table][wilson]") {
  // 69 of 100 gives [59, 77], 89 of 100 gives [81, 94]; pooled, 158 of 200 gives [73, 84],
  // narrower than either: not the mean of the bounds ([70, 85]), nor 79 of 100 ([70, 86]).
  const ResultsTable table = two_by_two();
  const std::vector<std::string> md = lines_of(hcp::eval::results_markdown(table));
  REQUIRE(md.size() == 6);
  CHECK(md[4].find("| 79% [73, 84] | 1.76 |") != std::string::npos);
  CHECK(hcp::eval::results_latex(table).find("& 79\\% [73, 84] & 1.76 \\\\") != std::string::npos);
}

TEST_CASE("results_table: a student row's gap closed between its floor and ceiling",
          "[results_table]") {
  ResultsTable table;
  table.tasks = {"Avoiding-Sim"};
  MethodResult student = cell("HCP", "Avoiding-Sim", 26, 100, 74, 4.28, 0.9, 22, 26.7, 30, 1);
  student.ceiling = "HCP ODE ceiling";
  student.floor = "HCP denoiser floor";
  MethodResult flipped = cell("HCP 5+1", "Avoiding-Sim", 6, 100, 30, 3.0, 0.7, 10, 6, 7, 1);
  flipped.ceiling = "5+1 ODE ceiling";
  flipped.floor = "5+1 denoiser floor";
  flipped.untrained_jump_times = "74";
  table.cells = {student,
                 flipped,
                 cell("HCP ODE ceiling", "Avoiding-Sim", 80, 100, 92, 4.26, 0.9, 21, 77, 80, 2),
                 cell("HCP denoiser floor", "Avoiding-Sim", 26, 100, 62, 3.87, 0.8, 17, 25, 26, 1),
                 cell("5+1 ODE ceiling", "Avoiding-Sim", 80, 100, 40, 4.0, 0.9, 20, 77, 80, 2),
                 cell("5+1 denoiser floor", "Avoiding-Sim", 6, 100, 40, 2.5, 0.5, 7, 6, 6, 1)};
  std::string why;
  const auto gap = hcp::eval::gap_closed(table, table.cells[0], &why);
  REQUIRE(gap.has_value());
  CHECK(*gap == Approx((0.74 - 0.62) / (0.92 - 0.62)));
  CHECK_FALSE(hcp::eval::gap_closed(table, table.cells[1], &why).has_value());
  CHECK(why == "undefined (ceiling <= floor)");
  CHECK_FALSE(hcp::eval::gap_closed(table, table.cells[2], &why).has_value());
  CHECK(why == "-");

  const std::string md = hcp::eval::results_markdown(table);
  CHECK_THAT(md, Catch::Contains("| Avoiding-Sim Gap closed |"));
  CHECK_THAT(md, Catch::Contains("| HCP | 26 | 26.7 | 74% [65, 82] | 4.28 | 22 | 0.40 |"));
  CHECK_THAT(md, Catch::Contains("| HCP 5+1 \u2020 | 6 | 6.00 | 30% [22, 40] | 3.00 | 10 | "
                                 "undefined (ceiling <= floor) |"));
  CHECK_THAT(
      md, Catch::Contains(
              "\u2020 jumps from times its student was not distilled for: HCP 5+1 from t = 74."));
  CHECK_THAT(md, Catch::Contains("| HCP ODE ceiling | 80 | 77.0 | 92% [85, 96] | 4.26 | 21 | - |"));
  const std::string csv = hcp::eval::results_csv(table);
  CHECK_THAT(csv, Catch::Contains(",0.4,,,,\n"));
  CHECK_THAT(csv, Catch::Contains(",undefined,74,,,\n"));
  const std::string tex = hcp::eval::results_latex(table);
  CHECK_THAT(tex, Catch::Contains("\\multicolumn{4}{c}{Avoiding-Sim}"));
  CHECK_THAT(tex, Catch::Contains("Gap$\\uparrow$"));
  CHECK_THAT(tex, Catch::Contains("& 0.40 "));
  CHECK_THAT(tex, Catch::Contains("undef."));
  CHECK_THAT(tex, Catch::Contains("HCP 5+1$^\\dagger$"));
}

TEST_CASE("results_table: a scored task gets a Score column, and its gap is measured in Score",
          "[results_table]") {
  ResultsTable table;
  table.tasks = {"Push-T-Sim", "Avoiding-Sim"};
  const auto scored = [](MethodResult r, double score, double low, double high) {
    r.scored = true;
    r.score = score;
    r.score_low = low;
    r.score_high = high;
    return r;
  };
  MethodResult student =
      scored(cell("HCP", "Push-T-Sim", 26, 100, 10, 1, 1, 2, 20, 21, 1), 0.70, 0.65, 0.75);
  student.ceiling = "HCP ODE ceiling";
  student.floor = "HCP denoiser floor";
  table.cells = {student,
                 scored(cell("HCP ODE ceiling", "Push-T-Sim", 80, 100, 20, 1, 1, 2, 70, 71, 1),
                        0.80, 0.76, 0.84),
                 scored(cell("HCP denoiser floor", "Push-T-Sim", 26, 100, 2, 0, 0, 1, 20, 21, 1),
                        0.40, 0.35, 0.45),
                 cell("HCP", "Avoiding-Sim", 26, 100, 74, 4.28, 0.9, 22, 26.7, 30, 1)};
  // (0.70 - 0.40) / (0.80 - 0.40) in Score; in Acc. it would be (0.10 - 0.02) / (0.20 - 0.02).
  const auto gap = hcp::eval::gap_closed(table, table.cells[0], nullptr);
  REQUIRE(gap.has_value());
  CHECK(*gap == Approx(0.75));

  const std::string md = hcp::eval::results_markdown(table);
  CHECK_THAT(md, Catch::Contains("| Push-T-Sim Acc. | Push-T-Sim Score | Push-T-Sim Entropy |"));
  CHECK_THAT(md, Catch::Contains("| Avoiding-Sim Acc. | Avoiding-Sim Entropy |"));
  CHECK_THAT(md, Catch::Contains("| 10% [6, 17] | 0.70 [0.65, 0.75] | 1.00 | 2 | 0.75 |"));
  CHECK_THAT(md,
             Catch::Contains("| HCP ODE ceiling | 80 | 70.0 | 20% [13, 29] | 0.80 [0.76, 0.84] |"));
  const std::string csv = hcp::eval::results_csv(table);
  CHECK_THAT(csv, Catch::Contains(",0.75,,0.7,0.65,0.75\n"));
  const std::string tex = hcp::eval::results_latex(table);
  CHECK_THAT(tex, Catch::Contains("\\multicolumn{5}{c}{Push-T-Sim}"));
  CHECK_THAT(tex, Catch::Contains("\\multicolumn{4}{c}{Avoiding-Sim}"));
  CHECK_THAT(tex, Catch::Contains("Score$\\uparrow$"));
  CHECK_THAT(tex, Catch::Contains("& 0.70 [0.65, 0.75] &"));
}
