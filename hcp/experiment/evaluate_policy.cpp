#include "hcp/experiment/evaluate_policy.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include "envs/env_registry.h"
#include "hcp/core/atomic_file.h"
#include "hcp/core/progress.h"
#include "hcp/core/seeding.h"
#include "hcp/eval/rollout_runner.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/policy_loader.h"
#include "hcp/train/distill_settings.h"
#ifdef HCP_WITH_OPENCV
#include "hcp/eval/rollout_figures.h"
#endif

namespace hcp::experiment {

struct PolicyEvaluation::Impl {
  ExperimentSettings settings;
  std::unique_ptr<policy::HybridPolicy> policy;
  std::unique_ptr<task::ModeLabeller> labeller;
  std::unique_ptr<task::Env> figure_env;
  eval::PolicyChunking chunking;
  std::vector<std::int64_t> jump_times, untrained;
};

PolicyEvaluation::PolicyEvaluation(const ExperimentSettings& settings,
                                   const EvaluationCheckpoints& checkpoints, c10::Device device)
    : impl_(std::make_unique<Impl>()) {
  impl_->settings = settings;
  impl_->policy =
      policy::load_policy({checkpoints.teacher, checkpoints.student}, settings.sampler, device);
  impl_->jump_times = impl_->policy->plan().jump_times();
  if (!checkpoints.student.empty() && !impl_->jump_times.empty()) {
    const policy::Checkpoint student = policy::Checkpoint::open(checkpoints.student);
    impl_->untrained = train::untrained_jump_times(student.info().config_yaml,
                                                   checkpoints.student.string(), impl_->jump_times);
    if (!impl_->untrained.empty()) {
      std::string list;
      for (const std::int64_t t : impl_->untrained)
        list += (list.empty() ? "" : ", ") + std::to_string(t);
      spdlog::warn(
          "sampler '{}' jumps from t = {}, which its student {} was not distilled for "
          "(distill.jump_times); it runs, and its table row is marked",
          settings.sampler.type, list, checkpoints.student.string());
    }
  }
  impl_->policy->set_allow_nonfinite_obs(settings.runtime.allow_nonfinite_obs);
  impl_->policy->set_cuda_graph(settings.runtime.cuda_graph);
  // The architecture is the checkpoint's; the weights' precision is this run's (it changes no
  // weight: policy.unet.weights=bf16 evaluates a float32 checkpoint with bf16 batch-1 kernels).
  if (settings.policy.unet.weights != models::WeightPrecision::fp32) {
    spdlog::info("policy.unet.weights: {} (the batch-1 kernels read bfloat16 copies)",
                 enum_name(settings.policy.unet.weights));
    policy::set_weight_precision(impl_->policy->models(), settings.policy.unet.weights);
  }
  impl_->labeller = envs::make_labeller(settings.env);
  impl_->figure_env = envs::make_env(settings.env);
  const policy::DiffusionPolicySettings& architecture = impl_->policy->models().policy;
  impl_->chunking = {static_cast<int>(architecture.n_obs_steps),
                     static_cast<int>(architecture.n_action_steps)};
}

PolicyEvaluation::~PolicyEvaluation() = default;

int PolicyEvaluation::nfe() const { return impl_->policy->nfe().total(); }

EvaluationOutcome PolicyEvaluation::run(const std::filesystem::path& out_dir,
                                        const std::string& label, const nlohmann::json& extra,
                                        const ProgressSettings& progress_settings) {
  const ExperimentSettings& s = impl_->settings;
  std::filesystem::create_directories(out_dir);
  eval::RolloutTask task;
  task.make_env = [&] { return envs::make_env(s.env); };
  task.labeller = impl_->labeller.get();

  EvaluationOutcome outcome;
  ProgressReporter progress(label, s.eval.episodes, progress_settings);
  task.on_episode = [&](int done, int) { progress.update(done); };
  const eval::RolloutResult result =
      eval::run_rollouts(task, *impl_->policy, impl_->chunking, s.eval);
  progress.finish();
  const int num_modes = impl_->labeller->num_modes();
  outcome.metrics = eval::summarize_rollouts(result, num_modes);
  outcome.wall_s = result.wall_s;
  outcome.jump_times = impl_->jump_times;
  outcome.untrained_jump_times = impl_->untrained;

  // Batch 1: one more episode (its own seed) in a single env, cut after latency_calls decisions
  // plus the two warm-up calls summarize_rollouts leaves out.
  if (s.eval.latency_calls > 0) {
    eval::RolloutSettings single;
    single.episodes = 1;
    single.num_envs = 1;
    single.threads = 1;
    single.seed = derive_seed(s.eval.seed, "latency");
    single.max_steps = (s.eval.latency_calls + 2) * impl_->chunking.n_action_steps;
    task.on_episode = nullptr;
    const eval::RolloutResult one =
        eval::run_rollouts(task, *impl_->policy, impl_->chunking, single);
    const eval::RolloutMetrics m = eval::summarize_rollouts(one, num_modes);
    outcome.latency = {m.timed_calls, m.call_ms_median, m.call_ms_p90};
  }

  nlohmann::json report = extra;
  report["sampler"] = s.sampler.type;
  report["nfe"] = impl_->policy->nfe().total();
  report["env"] = s.env.type;
  report["wall_s"] = result.wall_s;
  report["jump_times"] = outcome.jump_times;
  report["untrained_jump_times"] = outcome.untrained_jump_times;
  report["metrics"] = eval::metrics_to_json(outcome.metrics);
  report["latency_batch1"] = eval::latency_to_json(outcome.latency);
  report["episodes"] = eval::episodes_to_json(result);
  write_file_atomic(out_dir / "eval.json", report.dump(2) + "\n");
#ifdef HCP_WITH_OPENCV
  eval::write_rollout_figure(out_dir / "rollouts.png", *impl_->figure_env, result);
  eval::write_rollout_videos(out_dir / "videos", result, 10.0);
#endif
  return outcome;
}

}  // namespace hcp::experiment
