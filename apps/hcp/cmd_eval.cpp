// hcp eval FILE.yaml (--teacher CKPT | --student CKPT) [key=value ...]: rolls the policy of
// `sampler:` out in the env of `env:` with the vectorized runner (the `eval:` section) and writes
// the metrics of DESIGN §9, the figure of all rollouts coloured by mode and the chosen videos.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <iostream>

#include "command.h"
#include "envs/env_registry.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/logging.h"
#include "hcp/core/progress.h"
#include "hcp/core/runtime.h"
#include "hcp/eval/rollout_metrics.h"
#include "hcp/eval/rollout_runner.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/train/policy_loader.h"
#ifdef HCP_WITH_OPENCV
#include "hcp/eval/rollout_figures.h"
#endif

namespace fs = std::filesystem;

namespace hcp::cli {
namespace {

nlohmann::json metrics_json(const eval::RolloutMetrics& m) {
  return {{"episodes", m.episodes},
          {"successes", m.successes},
          {"success_rate", m.success_rate},
          {"entropy_bits", m.diversity.entropy_bits},
          {"entropy_d3il", m.diversity.entropy_d3il},
          {"modes", m.diversity.distinct_modes},
          {"mode_histogram", m.diversity.histogram},
          {"nfe", m.nfe},
          {"call_ms_median", m.call_ms_median},
          {"call_ms_p90", m.call_ms_p90},
          {"timed_calls", m.timed_calls},
          {"mean_batch", m.mean_batch},
          {"episode_s_mean", m.episode_s_mean},
          {"steps_mean", m.steps_mean}};
}

nlohmann::json episodes_json(const eval::RolloutResult& result) {
  nlohmann::json out = nlohmann::json::array();
  for (const eval::EpisodeRecord& e : result.episodes) {
    out.push_back({{"index", e.index},
                   {"seed", e.seed},
                   {"success", e.success},
                   {"timed_out", e.timed_out},
                   {"steps", e.steps},
                   {"mode", e.mode.mode},
                   {"mode_name", e.mode.name},
                   {"policy_calls", e.policy_calls},
                   {"nfe", e.nfe},
                   {"wall_s", e.wall_s},
                   {"info", e.last_info}});
  }
  return out;
}

}  // namespace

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
    const Experiment experiment = load_experiment(args->experiment.file, args->experiment.overrides);
    const ExperimentSettings& s = experiment.settings;
    const Runtime runtime = apply_runtime(s.runtime);

    // Everything that can refuse the input comes before the run folder is made.
    const auto policy =
        train::load_policy({args->teacher, args->student}, s.sampler, runtime.device);
    const auto labeller = envs::make_labeller(s.env);
    const auto figure_env = envs::make_env(s.env);
    const policy::DiffusionPolicySettings& architecture = policy->models().policy;
    const eval::PolicyChunking chunking{static_cast<int>(architecture.n_obs_steps),
                                        static_cast<int>(architecture.n_action_steps)};

    RunDir run = create_run_dir(s.run, s.name);
    write_file_atomic(run.config(), experiment.resolved_yaml());
    log_to_file(run.log());
    spdlog::info("evaluating sampler '{}' (NFE {}) in env '{}': {} episodes, {} envs side by side, "
                 "device {}, {} threads, seed {}",
                 s.sampler.type, policy->nfe().total(), s.env.type, s.eval.episodes,
                 s.eval.num_envs, runtime.device.str(), runtime.threads, s.eval.seed);

    ProgressReporter progress("eval", s.eval.episodes);
    eval::RolloutTask task;
    task.make_env = [&] { return envs::make_env(s.env); };
    task.labeller = labeller.get();
    task.on_episode = [&](int done, int) { progress.update(done); };
    const eval::RolloutResult result = eval::run_rollouts(task, *policy, chunking, s.eval);
    progress.finish();
    const eval::RolloutMetrics m = eval::summarize_rollouts(result, labeller->num_modes());

    nlohmann::json report = {{"sampler", s.sampler.type},
                             {"env", s.env.type},
                             {"teacher", args->teacher},
                             {"student", args->student},
                             {"wall_s", result.wall_s},
                             {"metrics", metrics_json(m)},
                             {"episodes", episodes_json(result)}};
    write_file_atomic(run.path / "eval.json", report.dump(2) + "\n");
#ifdef HCP_WITH_OPENCV
    eval::write_rollout_figure(run.path / "rollouts.png", *figure_env, result);
    eval::write_rollout_videos(run.path / "videos", result, 10.0);
#endif

    std::printf("%-12s %5s %8s %14s %6s %12s %12s %10s\n", "sampler", "NFE", "success",
                "entropy(bits)", "modes", "call ms med", "call ms p90", "episode s");
    std::printf("%-12s %5.0f %7.1f%% %14.3f %6d %12.2f %12.2f %10.2f\n", s.sampler.type.c_str(),
                m.nfe, 100.0 * m.success_rate, m.diversity.entropy_bits, m.diversity.distinct_modes,
                m.call_ms_median, m.call_ms_p90, m.episode_s_mean);
    std::printf("D3IL-normalised entropy %.3f; %d of %d successful; batched calls of %.1f envs on "
                "average; %.1f s in all\n",
                m.diversity.entropy_d3il, m.successes, m.episodes, m.mean_batch, result.wall_s);
    close_log_files();
    std::cout << run.path.string() << "\n";
    return 0;
  }});
}

}  // namespace hcp::cli
