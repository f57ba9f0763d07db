// What `hcp train` and `hcp distill` share: the experiment they run (a file, or the config stored
// in the checkpoint they resume) and the run folder they write into.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "command.h"
#include "hcp/core/run_dir.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::cli {

/// FILE + overrides; or, resuming without FILE, the config stored in `resume` + the overrides.
/// `extra` overrides come after the user's.
experiment::Experiment load_training_experiment(ExperimentArgs& args,
                                                const std::filesystem::path& resume,
                                                const std::vector<std::string>& extra = {});

/// A new run folder, or the one `resume` belongs to (RUN/checkpoints/step_N.ckpt or
/// RUN/<name>.ckpt); writes config.yaml and starts log.txt there.
RunDir open_training_run(const experiment::Experiment& experiment,
                         const std::filesystem::path& resume);

}  // namespace hcp::cli
