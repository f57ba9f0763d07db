// Results tables in the layout of the paper's Table I: exact CSV and markdown text, the LaTeX
// table's structure and escaping, Overall means over the tasks a method has, sweep tables.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "hcp/eval/results_table.h"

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
        "ms_median,ms_p90,batch,episode_s\n"
        "DP-ddpm,Push-T-Sim,80,100,69,0.69,0.99,0.5,2,244.4,250,10,1.5\n"
        "DP-ddpm,Avoiding-Sim,100,100,89,0.89,2.52,0.55,6,31.25,40,10,2.25\n"
        "HCP w/o t_s*,Avoiding-Sim,5,40,35,0.875,1.5,0.33,3,3.431,4,10,0.5\n");
}

TEST_CASE("results_table: CSV quotes text per RFC 4180 and keeps NaN visible", "[results_table]") {
  ResultsTable table;
  MethodResult r = cell("HCP, \"fast\"", "Push-T\nSim", 25, 10, 0, 0, 0, 0, 1, 2, 3);
  r.entropy_bits = std::nan("");
  table.cells = {r};
  const std::vector<std::string> lines = lines_of(hcp::eval::results_csv(table));
  REQUIRE(lines.size() == 3);  // the quoted line break splits the row in two text lines
  CHECK(lines[1] == "\"HCP, \"\"fast\"\"\",\"Push-T");
  CHECK(lines[2] == "Sim\",25,10,0,0,nan,0,0,1,2,10,3");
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
        // Overall: (69% + 89%) / 2 = 79%, (0.99 + 2.52) / 2 = 1.755 -> 1.76.
        "| DP-ddpm | 80/100 | 244/31.3 | 69% | 0.99 | 2 | 89% | 2.52 | 6 | 79% | 1.76 |\n"
        // Overall over the one task HCP has.
        "| HCP w/o t_s* | 5 | 3.43 | - | - | - | 87.5% | 1.50 | 3 | 87.5% | 1.50 |\n");
}

TEST_CASE("results_table: markdown without caption, derived order, a method without cells",
          "[results_table]") {
  ResultsTable table;
  table.cells = {cell("DP-ddim", "Avoiding-Sim", 50, 4, 4, 0, 0, 1, 12, 13, 1)};
  CHECK(hcp::eval::results_markdown(table) ==
        "| Method | NFE | ms/seq (median) | Avoiding-Sim Acc. | Avoiding-Sim Entropy | "
        "Avoiding-Sim Mode | Overall Acc. | Overall Entropy |\n"
        "|:---|---:|---:|---:|---:|---:|---:|---:|\n"
        "| DP-ddim | 50 | 12.0 | 100% | 0.00 | 1 | 100% | 0.00 |\n");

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
  CHECK(latex.find("HCP w/o $t_s^\\ast$ & 5 & 3.43 & - & - & - & 87.5\\% & 1.50 & 3 & 87.5\\% & "
                   "1.50 \\\\") != std::string::npos);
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
  CHECK(hcp::eval::sweep_csv(sweep) ==
        "sampler.prefix_steps,method,task,nfe,episodes,successes,success_rate,entropy_bits,"
        "entropy_d3il,modes,ms_median,ms_p90,batch,episode_s\n"
        "5,HCP,Avoiding-Sim,6,8,7,0.875,0.5,0.1,2,2.5,3,10,1\n"
        "25,HCP,Avoiding-Sim,26,8,6,0.75,1.25,0.2,3,10.25,11,10,2\n");
  CHECK(hcp::eval::sweep_markdown(sweep) ==
        "*Avoiding-Sim*\n"
        "\n"
        "| sampler.prefix_steps | NFE | Acc. | Entropy | Mode | ms/seq |\n"
        "|---:|---:|---:|---:|---:|---:|\n"
        "| 5 | 6 | 87.5% | 0.50 | 2 | 2.50 |\n"
        "| 25 | 26 | 75% | 1.25 | 3 | 10.3 |\n");
}
