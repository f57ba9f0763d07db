// The stage pipeline behind `hcp run`. Today it prepares the run (runtime, run folder, resolved
// config, log) and runs the system check; the dataset, teacher, switch-time, student and
// evaluation stages plug in here with the experiment issue (the teacher already trains through
// `hcp train`).
#pragma once

#include "hcp/core/run_dir.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/experiment/system_check.h"

namespace hcp {

struct PipelineResult {
  RunDir run;                     ///< the run folder that was written
  SystemCheckResult system_check; ///< measured matmul time
};

PipelineResult run_pipeline(const Experiment& experiment);

}  // namespace hcp
