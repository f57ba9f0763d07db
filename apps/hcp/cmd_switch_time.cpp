// hcp switch-time FILE.yaml --teacher CKPT [key=value ...]: selects the switch time t_s* of a
// trained teacher with the rule of docs/switch_time.md (the `switch:` section), and writes the
// curves, the phase figure and the result (switch_time.json: the median N_s over switch.seeds,
// and each seed's) to a run folder. The work is hcp/experiment/switch_time.h.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/switch_time.h"

namespace hcp::cli {

void add_switch_time_command(CLI::App& root, Commands& commands) {
  const ExperimentCommand command = add_experiment_command(
      root, "switch-time",
      "Select the switch time t_s* of a trained teacher (the switch section): per-step mode gap, "
      "noise share and density change, curves and figure",
      {"a teacher checkpoint (hcp train)", "", /*teacher_required=*/true});
  commands.push_back(command.runs([](ExperimentCommandArgs& args) {
    const experiment::Experiment experiment = load_experiment_args(args.experiment);
    const experiment::ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);
    // Everything that can refuse the input comes before the run folder is made.
    experiment::SwitchTimeSelection selection(s, args.teacher, runtime.device);

    const RunDir run = open_run_folder(experiment);
    const auto& st = s.switch_time;
    spdlog::info(
        "switch time of {}: {} observations ({}) x {} chains, {} seed(s), feature {}, "
        "k_max {}, w {}, tau {}, eta {}, gamma {}",
        args.teacher, st.observations, st.source, st.samples, st.seeds, st.feature, st.k_max,
        st.window, st.tau, st.eta, st.gamma);
    const experiment::SwitchTimeOutcome out = selection.run(run.path);
    // The median N_s over the seeds, its range and every seed's N_s.
    std::printf("%s\n", experiment::format_switch_time(out).c_str());
    return finish_run(run);
  }));
}

}  // namespace hcp::cli
