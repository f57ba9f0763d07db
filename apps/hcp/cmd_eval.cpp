// hcp eval FILE.yaml (--teacher CKPT | --student CKPT) [key=value ...]: rolls the policy of
// `sampler:` out in the env of `env:` with the vectorized runner (the `eval:` section) and writes
// the metrics of docs/evaluation.md, the figure of all rollouts coloured by mode and the chosen
// videos. The work is hcp/experiment/evaluate_policy.h.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <iostream>

#include "command.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/evaluate_policy.h"

namespace hcp::cli {

void add_eval_command(CLI::App& root, Commands& commands) {
  struct Args {
    ExperimentArgs experiment;
    std::string teacher;
    std::string student;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "eval", "Roll a trained policy out in its env (env, sampler and eval sections): success, "
              "entropy, modes, NFE, latency, a figure of all rollouts and videos");
  add_experiment_args(*app, args->experiment);
  app->add_option("--teacher", args->teacher, "a teacher checkpoint (for ddpm / ddim samplers)");
  app->add_option("--student", args->student,
                  "a student checkpoint (hcp distill; holds its teacher): any sampler");
  commands.push_back({app, [args] {
    if (args->teacher.empty() && args->student.empty()) {
      throw UsageError("hcp eval needs --teacher CKPT or --student CKPT");
    }
    resolve_experiment_args(args->experiment, /*file_optional=*/false);
    const experiment::Experiment experiment =
        experiment::load_experiment(args->experiment.file, args->experiment.overrides);
    const experiment::ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);

    // Everything that can refuse the input comes before the run folder is made.
    experiment::PolicyEvaluation evaluation(s, {args->teacher, args->student}, runtime.device);

    RunDir run = create_run_dir(s.run, s.name);
    write_file_atomic(run.config(), experiment.resolved_yaml());
    log_to_file(run.log());
    spdlog::info("evaluating sampler '{}' (NFE {}) in env '{}': {} episodes, {} envs side by side, "
                 "device {}, {} threads, seed {}",
                 s.sampler.type, evaluation.nfe(), s.env.type, s.eval.episodes, s.eval.num_envs,
                 runtime.device.str(), runtime.threads, s.eval.seed);
    const experiment::EvaluationOutcome out =
        evaluation.run(run.path, "eval", {{"teacher", args->teacher}, {"student", args->student}});
    const eval::RolloutMetrics& m = out.metrics;

    std::printf("%-12s %5s %8s %14s %6s %12s %12s %12s %10s\n", "sampler", "NFE", "success",
                "entropy(bits)", "modes", "call ms med", "call ms p90", "batch-1 ms", "episode s");
    std::printf("%-12s %5.0f %7.1f%% %14.3f %6d %12.2f %12.2f %12.2f %10.2f\n",
                s.sampler.type.c_str(), m.nfe, 100.0 * m.success_rate, m.diversity.entropy_bits,
                m.diversity.distinct_modes, m.call_ms_median, m.call_ms_p90, out.latency.median_ms,
                m.episode_s_mean);
    std::printf("D3IL-normalised entropy %.3f; %d of %d successful; batched calls of %.1f envs on "
                "average; %.1f s in all\n",
                m.diversity.entropy_d3il, m.successes, m.episodes, m.mean_batch, out.wall_s);
    close_log_files();
    std::cout << run.path.string() << "\n";
    return 0;
  }});
}

}  // namespace hcp::cli
