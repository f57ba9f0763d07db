// The report stage of `hcp run`: what a finished pipeline leaves in the experiment folder.
//
//   results.csv / results.md / results.tex   methods x tasks, laid out like the paper's Table I
//   sweep.csv / sweep.md                     the sweep, when there is one
//   figures/rollouts_<task>_<method>.png     every rollout of a method, coloured by mode
//   figures/sweep_<task>.png                 success and entropy against NFE
//   figures/training_<task>.png              the teacher's and the student's losses
//   report.md                                all of it, with the stages and the resolved config
//
// Every file is written atomically and rewritten on every run (it costs nothing).
#pragma once

#include "hcp/eval/results_table.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/experiment/pipeline.h"

namespace hcp::experiment {

/// The results as a table (ResultsTable's method and task order, one cell per result).
eval::ResultsTable results_table(const PipelineResult& result, const std::string& caption);

/// What the report printed to the console is made of.
struct ReportText {
  std::string results_markdown;  ///< results.md
  std::string sweep_markdown;    ///< sweep.md (empty without a sweep)
};

/// Writes the files above into result.folder.
ReportText write_report(const PipelineResult& result, const Experiment& experiment);

}  // namespace hcp::experiment
