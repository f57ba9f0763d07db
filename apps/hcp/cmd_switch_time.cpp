// hcp switch-time FILE.yaml --teacher CKPT [key=value ...]: selects the switch time t_s* of a
// trained teacher with the rule of docs/switch_time.md (the `switch:` section), and writes the
// curves, the phase figure and the result (switch_time.json: the median N_s over switch.seeds,
// and each seed's) to a run folder. The work is hcp/experiment/switch_time.h.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <iostream>

#include "command.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/switch_time.h"

namespace hcp::cli {

void add_switch_time_command(CLI::App& root, Commands& commands) {
  struct Args {
    ExperimentArgs experiment;
    std::string teacher;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "switch-time", "Select the switch time t_s* of a trained teacher (the switch section): "
                     "per-step mode gap, noise share and density change, curves and figure");
  add_experiment_args(*app, args->experiment);
  app->add_option("--teacher", args->teacher, "a teacher checkpoint (hcp train)")->required();
  commands.push_back({app, [args] {
    resolve_experiment_args(args->experiment, /*file_optional=*/false);
    const experiment::Experiment experiment =
        experiment::load_experiment(args->experiment.file, args->experiment.overrides);
    const experiment::ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);
    // Everything that can refuse the input comes before the run folder is made.
    experiment::SwitchTimeSelection selection(s, args->teacher, runtime.device);

    RunDir run = create_run_dir(s.run, s.name);
    write_file_atomic(run.config(), experiment.resolved_yaml());
    log_to_file(run.log());
    const auto& st = s.switch_time;
    spdlog::info("switch time of {}: {} observations ({}) x {} chains, {} seed(s), feature {}, "
                 "k_max {}, w {}, tau {}, eta {}, gamma {}",
                 args->teacher, st.observations, st.source, st.samples, st.seeds, st.feature,
                 st.k_max, st.window, st.tau, st.eta, st.gamma);
    const experiment::SwitchTimeOutcome out = selection.run(run.path);
    // The median N_s over the seeds, its range and every seed's N_s.
    std::printf("%s\n", experiment::format_switch_time(out).c_str());
    close_log_files();
    std::cout << run.path.string() << "\n";
    return 0;
  }});
}

}  // namespace hcp::cli
