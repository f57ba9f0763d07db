// hcp eval FILE.yaml (--teacher CKPT | --student CKPT) [key=value ...]: rolls the policy of
// `sampler:` out in the env of `env:` with the vectorized runner (the `eval:` section) and writes
// the metrics of docs/evaluation.md, the figure of all rollouts coloured by mode and the chosen
// videos. The work is hcp/experiment/evaluate_policy.h.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "command.h"
#include "hcp/core/error.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/evaluate_policy.h"

namespace hcp::cli {

void add_eval_command(CLI::App& root, Commands& commands) {
  const ExperimentCommand command = add_experiment_command(
      root, "eval",
      "Roll a trained policy out in its env (env, sampler and eval sections): success, entropy, "
      "modes, NFE, latency, a figure of all rollouts and videos",
      {"a teacher checkpoint (for ddpm / ddim samplers)",
       "a student checkpoint (hcp distill; holds its teacher): any sampler"});
  commands.push_back(command.runs([](ExperimentCommandArgs& args) {
    if (args.teacher.empty() && args.student.empty()) {
      throw UsageError("hcp eval needs --teacher CKPT or --student CKPT");
    }
    const experiment::Experiment experiment = load_experiment_args(args.experiment);
    const experiment::ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);

    // Everything that can refuse the input comes before the run folder is made.
    experiment::PolicyEvaluation evaluation(s, {args.teacher, args.student}, runtime.device);

    const RunDir run = open_run_folder(experiment);
    spdlog::info(
        "evaluating sampler '{}' (NFE {}) in env '{}': {} episodes, {} envs side by side, "
        "device {}, {} threads, seed {}",
        s.sampler.type, evaluation.nfe(), s.env.type, s.eval.episodes, s.eval.num_envs,
        runtime.device.str(), runtime.threads, s.eval.seed);
    const experiment::EvaluationOutcome out =
        evaluation.run(run.path, "eval", {{"teacher", args.teacher}, {"student", args.student}});
    const eval::RolloutMetrics& m = out.metrics;

    std::printf("%-12s %5s %8s %14s %6s %12s %12s %12s %10s\n", "sampler", "NFE", "success",
                "entropy(bits)", "modes", "call ms med", "call ms p90", "batch-1 ms", "episode s");
    std::printf("%-12s %5.0f %7.1f%% %14.3f %6d %12.2f %12.2f %12.2f %10.2f\n",
                s.sampler.type.c_str(), m.nfe, 100.0 * m.success_rate, m.diversity.entropy_bits,
                m.diversity.distinct_modes, m.call_ms_median, m.call_ms_p90, out.latency.median_ms,
                m.episode_s_mean);
    std::printf(
        "D3IL-normalised entropy %.3f; %d of %d successful; batched calls of %.1f envs on "
        "average; %.1f s in all\n",
        m.diversity.entropy_d3il, m.successes, m.episodes, m.mean_batch, out.wall_s);
    if (m.scored) {
      std::printf("score (mean of each episode's max reward, DP's mean_score) %.3f [%.3f, %.3f]\n",
                  m.score, m.score_low, m.score_high);
    }
    return finish_run(run);
  }));
}

}  // namespace hcp::cli
