#include "hcp/train/distill_trainer.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

#include "hcp/core/error.h"
#include "hcp/core/metrics_writer.h"
#include "hcp/core/runtime.h"
#include "hcp/core/seeding.h"
#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/sigma_schedule.h"
#include "hcp/models/ema.h"
#include "hcp/models/unet_layers.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/policy/consistency_model.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/policy_loader.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/consistency_loss.h"
#include "hcp/train/data_parallel.h"
#include "hcp/train/distill_validation.h"
#include "hcp/train/gradient_shards.h"
#include "hcp/train/teacher_trajectories.h"
#include "hcp/train/trainer_setup.h"
#include "hcp/train/training_data.h"
#include "hcp/train/training_loop.h"

namespace fs = std::filesystem;

namespace hcp::train {

std::vector<std::int64_t> resolved_jump_times(const DistillSettings& d,
                                              const std::vector<policy::SamplerSettings>& samplers,
                                              const policy::DiffusionPolicySettings& policy) {
  std::vector<std::int64_t> out = d.jump_times;
  if (out.empty() && d.t_sampling == TimeSampling::windows) {
    std::string types;
    for (const policy::SamplerSettings& sampler : samplers) {
      for (const std::int64_t t : policy::sampler_plan(sampler, policy).jump_times()) {
        if (t >= 1) out.push_back(t);
      }
      types += (types.empty() ? "'" : ", '") + sampler.type + "'";
    }
    if (out.empty()) {
      throw ConfigError("distill.jump_times: empty, and the sampler (type " + types +
                        ") has no jump time to train around; set distill.jump_times, a sampler "
                        "with a jump (sampler.type: hcp), or distill.t_sampling: uniform");
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

namespace {

// Where the teacher's trajectories start: the plan of every jump sampler (distinct plans once),
// then for each window centre no plan jumps from, the plain DDPM prefix from t = K - 1 down to it.
std::vector<TrajectorySource> trajectory_sources(
    const std::vector<policy::SamplerSettings>& samplers,
    const std::vector<std::int64_t>& jump_times, const policy::DiffusionPolicySettings& policy) {
  std::vector<TrajectorySource> out;
  std::vector<std::int64_t> covered;
  const auto same_plan = [](const policy::SamplerPlan& a, const policy::SamplerPlan& b) {
    return a.jump_times() == b.jump_times() && a.teacher_steps == b.teacher_steps;
  };
  const auto add = [&](const policy::SamplerPlan& plan, const std::string& label) {
    if (plan.jump_timestep < 1) return;
    for (const TrajectorySource& s : out) {
      if (same_plan(s.plan, plan)) return;
    }
    out.push_back({plan, label});
    for (const std::int64_t t : plan.jump_times()) covered.push_back(t);
  };
  for (const policy::SamplerSettings& sampler : samplers) {
    const policy::SamplerPlan plan = policy::sampler_plan(sampler, policy);
    std::string label = sampler.type + " from t = " + std::to_string(plan.jump_timestep);
    if (plan.relabelled_from >= 0)
      label += " (relabelled from " + std::to_string(plan.relabelled_from) + ")";
    add(plan, label);
  }
  const std::int64_t K = policy.noise_scheduler.num_train_timesteps;
  for (const std::int64_t t : jump_times) {
    if (std::find(covered.begin(), covered.end(), t) != covered.end()) continue;
    policy::SamplerSettings hcp;
    hcp.type = "hcp";
    hcp.prefix_steps.steps = K - 1 - t;  // the K-step chain's timesteps are K - 1 .. 0
    add(policy::sampler_plan(hcp, policy), "ddpm prefix to t = " + std::to_string(t));
  }
  return out;
}

// `config_yaml` with distill.jump_times set to `times` when it has a distill section whose
// jump_times are empty (unparsable text is returned as it is).
std::string with_jump_times(const std::string& config_yaml,
                            const std::vector<std::int64_t>& times) {
  if (times.empty() || config_yaml.empty()) return config_yaml;
  try {
    YAML::Node root = YAML::Load(config_yaml);
    if (!root.IsMap() || !root["distill"] || !root["distill"].IsMap()) return config_yaml;
    const YAML::Node given = root["distill"]["jump_times"];
    if (given && given.IsSequence() && given.size() > 0) return config_yaml;
    YAML::Node list(YAML::NodeType::Sequence);
    for (const std::int64_t t : times) list.push_back(t);
    list.SetStyle(YAML::EmitterStyle::Flow);
    root["distill"]["jump_times"] = list;
    YAML::Emitter out;
    out << root;
    return std::string(out.c_str()) + "\n";
  } catch (const YAML::Exception&) {
    return config_yaml;
  }
}

// Refuses inputs a student cannot be distilled from: bad distill settings, bf16 weights, neither
// a teacher checkpoint nor a student to resume.
void check_distill_inputs(const DistillInputs& in) {
  validate_distill_settings(in.distill, in.policy.noise_scheduler.num_train_timesteps);
  require_fp32_training(in.policy);
  if (in.resume_from.empty() && in.teacher.empty()) {
    throw UsageError("distillation needs the teacher checkpoint (--teacher CKPT)");
  }
}

// A distillation's data and schedules: the windows (validation: the validation split, else the
// training windows), the noise schedules, the policy shape's JSON, the samplers and jump times.
struct DistillData {
  explicit DistillData(const DistillInputs& in)
      : training(load_training_data(in.dataset, in.policy, in.seed)),
        val_windows(training.val ? training.val.get() : training.train.get()),
        ddpm(in.policy.noise_scheduler),
        ddim(in.policy.noise_scheduler),
        sigmas(ddpm),
        shape_json(policy::policy_shape_json(training.shape)),
        jump_samplers(in.jump_samplers.empty() ? std::vector<policy::SamplerSettings>{in.sampler}
                                               : in.jump_samplers),
        jump_times(resolved_jump_times(in.distill, jump_samplers, in.policy)) {}

  TrainingData training;
  const data::SequenceSampler* val_windows;
  diffusion::DdpmScheduler ddpm;
  diffusion::DdimScheduler ddim;
  diffusion::SigmaSchedule sigmas;
  std::string shape_json;
  std::vector<policy::SamplerSettings> jump_samplers;
  std::vector<std::int64_t> jump_times;
};

// The networks of a distillation: the frozen teacher, the student, its EMA and (target_decay > 0)
// its target network, the normalizer and the step to start from; a resumed checkpoint stays open
// until the optimizer's state is loaded from it.
struct DistillNetworks {
  policy::DiffusionModel teacher{nullptr};
  policy::ConsistencyModel student{nullptr};
  policy::ConsistencyModel ema{nullptr};
  policy::ConsistencyModel target{nullptr};
  data::Normalizer normalizer;
  std::int64_t start = 0;
  std::unique_ptr<policy::Checkpoint> resumed;
};

// Opens the student checkpoint to resume from (its kind and shape checked) and loads the teacher
// and the student from it, with its normalizer and step.
void load_resumed_student(const DistillInputs& in, const policy::PolicyShape& shape,
                          const std::string& shape_json, DistillNetworks& net) {
  net.resumed = std::make_unique<policy::Checkpoint>(policy::Checkpoint::open(in.resume_from));
  check_resume_checkpoint(*net.resumed, in.resume_from, "student",
                          "distillation (give a student checkpoint)", "the student was distilled",
                          shape_json);
  net.teacher = policy::DiffusionModel(shape, in.policy);
  net.resumed->load_module("teacher", *net.teacher);
  net.resumed->load_model(*net.student);
  net.normalizer = net.resumed->normalizer();
  net.start = net.resumed->info().step;
}

// The networks on the device: fresh (the student from the teacher checkpoint) or resumed; the
// teacher, the EMA and the target network frozen.
DistillNetworks distill_networks(const DistillInputs& in, const policy::PolicyShape& shape,
                                 const std::string& shape_json) {
  seed_torch(derive_seed(in.seed, "distill.init"));
  DistillNetworks net;
  net.student = policy::ConsistencyModel(shape, in.policy);
  net.ema = policy::ConsistencyModel(shape, in.policy);
  if (in.distill.target_decay > 0) net.target = policy::ConsistencyModel(shape, in.policy);
  if (!in.resume_from.empty()) {
    load_resumed_student(in, shape, shape_json, net);
  } else {
    policy::Checkpoint teacher_file = policy::Checkpoint::open(in.teacher);
    net.teacher = policy::load_teacher_model(teacher_file, shape, in.policy);
    net.student->init_from_teacher(
        net.teacher);  // phi <- the teacher's EMA weights (docs/method.md)
    net.normalizer = teacher_file.normalizer();
  }
  freeze_module(*net.teacher);
  models::copy_module_state(*net.ema, *net.student);
  if (net.target) models::copy_module_state(*net.target, *net.student);
  if (net.resumed && in.distill.optim.use_ema) net.resumed->load_ema(*net.ema);
  if (net.resumed && net.target) net.resumed->load_module("target", *net.target);
  net.teacher->to(in.device);
  net.student->to(in.device);
  net.ema->to(in.device);
  for (policy::ConsistencyModel* m : {&net.ema, &net.target}) {
    if (!*m) continue;
    (*m)->to(in.device);
    freeze_module(**m);
  }
  return net;
}

// Resuming: loads the optimizer's state and logs the step resumed from (warning when nothing is
// left to do); then closes the checkpoint.
void finish_distill_resume(DistillNetworks& net, torch::optim::Optimizer& optimizer,
                           const DistillInputs& in) {
  const TrainSettings& ts = in.distill.optim;
  if (net.resumed) {
    net.resumed->load_optimizer(optimizer);
    spdlog::info("resuming distillation from {} at step {}", in.resume_from.string(), net.start);
    if (net.start >= ts.steps) {
      spdlog::warn("the checkpoint is at step {} >= distill.steps {}: nothing to do", net.start,
                   ts.steps);
    }
  }
  net.resumed.reset();
}

// The distillation's log line: K, the time sampling around the jump times, the targets, the
// gradient's branch, alpha, beta, the metric and the device.
void log_distill_plan(const DistillSettings& ds, std::int64_t K,
                      const std::vector<std::int64_t>& jump_times, const c10::Device& device) {
  const auto list = [](const std::vector<std::int64_t>& v) {
    std::string out;
    for (const std::int64_t x : v) out += (out.empty() ? "" : ", ") + std::to_string(x);
    return "[" + out + "]";
  };
  const std::string targets_text =
      ds.targets == DistillTargets::trajectories
          ? "targets from " + std::to_string(ds.trajectories) +
                " teacher trajectories (clipped DDIM over every grid step; no L_DSM)"
          : "targets by the forward process and solver " + std::string(enum_name(ds.solver)) +
                " (" + std::to_string(ds.ode_steps) + " steps at most)";
  spdlog::info(
      "distilling: K = {}, t {} around {}, u = 0 for {:.0f}% of pairs, {}, gradient on the "
      "{} branch, alpha {}, beta {} (t < {:.0f}), {}, device {}",
      K, enum_name(ds.t_sampling), list(jump_times), 100.0 * ds.to_zero_share, targets_text,
      enum_name(ds.ctm_gradient), ds.alpha, ds.beta, ds.dsm_below * static_cast<double>(K),
      enum_name(ds.metric), device.str());
}

// Rank 0's validation: its times and the denoiser's floor go in `result`, and on a fresh run the
// scores before training in `result` and the step-0 metrics row.
void start_distill_validation(std::optional<DistillValidation>& validation, DistillResult& result,
                              MetricsWriter& metrics, const DistillInputs& in,
                              const DistillData& data, const DistillNetworks& net,
                              policy::ConsistencyModel& sampling_model) {
  const DistillSettings& ds = in.distill;
  const TrainSettings& ts = ds.optim;
  const std::int64_t K = in.policy.noise_scheduler.num_train_timesteps;
  validation.emplace(DistillValidationSpec{resolved_val_times(ds, data.jump_times, K),
                                           ts.val_batches, ts.batch_size, in.seed, in.device,
                                           ds.targets == DistillTargets::forward ? &ds : nullptr},
                     *data.val_windows, data.training.shape, in.policy, net.normalizer,
                     net.teacher);
  result.val_times = validation->times();
  result.denoiser_ode_mse = validation->denoiser_ode_mse();
  if (net.start == 0) {
    const DistillScores scores = validation->score(sampling_model);
    result.initial_val_ode_mse = scores.ode;
    std::vector<Metric> row = validation->row(scores, /*with_denoiser=*/true);
    row.insert(row.begin(), {"step", 0.0});
    metrics.append(row);
  }
}

// The teacher's trajectories from every start of the samplers' plans (targets: trajectories);
// their count and the time they took go in `result`.
void make_distill_trajectories(std::optional<TeacherTrajectories>& trajectories,
                               DistillResult& result, const DistillInputs& in,
                               const DistillData& data, const DistillNetworks& net) {
  const DistillSettings& ds = in.distill;
  const std::int64_t K = in.policy.noise_scheduler.num_train_timesteps;
  std::vector<std::int64_t> centres = data.jump_times;
  if (centres.empty())
    centres.push_back(K - 1);  // t_sampling: uniform, no jump time: the whole grid
  trajectories.emplace(
      TrajectoryCacheSpec{ds.trajectories, ds.trajectory_batch, in.seed, in.device},
      *data.training.train, data.training.shape, in.policy, net.normalizer, net.teacher,
      trajectory_sources(data.jump_samplers, centres, in.policy));
  result.trajectories = trajectories->size();
  result.trajectory_seconds = trajectories->seconds();
}

// One gradient shard's networks and its loss over them (shard 0: the run's own networks).
struct DistillShardNetworks {
  policy::ConsistencyModel student{nullptr};
  policy::DiffusionModel teacher{nullptr};
  policy::ConsistencyModel target{nullptr};
  std::unique_ptr<ConsistencyLoss> loss;
};

// The networks of every gradient shard: the first computes on the run's networks, every other
// one on replicas (the teacher copied once; the student and the target refreshed every step).
std::vector<DistillShardNetworks> distill_shard_networks(const DistillInputs& in,
                                                         const DistillData& data,
                                                         const DistillNetworks& net) {
  const DistillSettings& ds = in.distill;
  const int n_shards = static_cast<int>(ds.optim.shards);
  const policy::PolicyShape& shape = data.training.shape;
  std::vector<DistillShardNetworks> networks(static_cast<size_t>(n_shards));
  networks[0] = {net.student, net.teacher, net.target,
                 std::make_unique<ConsistencyLoss>(ds, net.teacher, data.ddim, data.sigmas)};
  for (int s = 1; s < n_shards; ++s) {
    DistillShardNetworks& n = networks[static_cast<size_t>(s)];
    n.student = policy::ConsistencyModel(shape, in.policy);
    n.student->to(in.device);
    n.student->train();
    n.teacher = policy::DiffusionModel(shape, in.policy);  // the teacher, copied once
    models::copy_module_state(*n.teacher, *net.teacher);
    n.teacher->to(in.device);
    freeze_module(*n.teacher);
    if (net.target) {
      n.target = policy::ConsistencyModel(shape, in.policy);
      n.target->to(in.device);
      freeze_module(*n.target);
    }
    n.loss = std::make_unique<ConsistencyLoss>(ds, n.teacher, data.ddim, data.sigmas);
  }
  return networks;
}

// The tensors matched by name once: every step refreshes the replicas, the EMA and the target
// network from them.
struct DistillModulePairs {
  DistillModulePairs(std::vector<DistillShardNetworks>& networks, DistillNetworks& net)
      : replicas(networks.size()) {
    for (size_t s = 1; s < networks.size(); ++s) {
      replicas[s].emplace_back(*networks[s].student, *net.student);
      if (networks[s].target) replicas[s].emplace_back(*networks[s].target, *net.target);
    }
    ema.emplace(*net.ema, *net.student);
    if (net.target) target.emplace(*net.target, *net.student);
  }

  std::vector<std::vector<models::ModulePairs>> replicas;
  std::optional<models::ModulePairs> ema;
  std::optional<models::ModulePairs> target;
};

// A distillation once its networks, optimizer, run folder, validation and trajectories are set
// up: what the loop and its hooks use (every member outlives the loop).
struct DistillLoopSetup {
  const DistillInputs& in;
  const DataParallel& parallel;
  const std::vector<BatchShard>& shards;
  const DistillData& data;
  DistillNetworks& net;
  torch::optim::Optimizer& optimizer;
  TrainerRun& run;
  const std::string& stored_config;
  const std::optional<TeacherTrajectories>& trajectories;
  const std::optional<DistillValidation>& validation;
  policy::ConsistencyModel& sampling_model;  // what sampling uses: the EMA or the student
};

// The consistency loss's terms as a step's loss, with loss_ctm and loss_dsm as its parts.
StepLoss distill_step_loss(const ConsistencyLossTerms& terms) {
  return StepLoss{terms.total,
                  {{"loss_ctm", terms.ctm.detach()}, {"loss_dsm", terms.dsm.detach()}}};
}

// A shard's loss on pairs drawn from the teacher's trajectories (targets: trajectories).
StepLoss trajectory_pairs_loss(const DistillLoopSetup& setup, DistillShardNetworks& n,
                               const BatchShard& shard, at::Generator& g) {
  const DistillInputs& in = setup.in;
  const policy::PolicyShape& shape = setup.data.training.shape;
  policy::ConsistencyModel* tgt = n.target ? &n.target : nullptr;
  const TrajectoryPairs pairs =
      setup.trajectories->draw(in.distill, in.distill.optim.batch_size, g, shard);
  const policy::ObsBatch obs = policy::prepare_obs(
      policy::to_policy_obs(setup.data.training.train->batch(pairs.windows).obs, shape), shape,
      in.policy, setup.net.normalizer, in.device);
  ConsistencyBatch b;
  b.times = {pairs.t, pairs.u};
  b.x_t = pairs.x_t;
  b.x_u = pairs.x_u;
  b.endpoint = pairs.endpoint;
  if (tgt) {
    torch::NoGradGuard no_grad;
    b.target_cond = (*tgt)->encode(obs);
  }
  b.student_cond = n.student->encode(obs);
  const ConsistencyLossTerms terms = (*n.loss)(n.student, tgt, b);
  return distill_step_loss(terms);
}

// A shard's loss on pairs of the dataset's actions noised by the forward process (targets:
// forward).
StepLoss forward_pairs_loss(const DistillLoopSetup& setup, DistillShardNetworks& n,
                            const BatchShard& shard, at::Generator& g) {
  const DistillInputs& in = setup.in;
  const DistillSettings& ds = in.distill;
  const TrainSettings& ts = ds.optim;
  const std::int64_t K = in.policy.noise_scheduler.num_train_timesteps;
  const policy::PolicyShape& shape = setup.data.training.shape;
  const data::Normalizer& normalizer = setup.net.normalizer;
  policy::ConsistencyModel* tgt = n.target ? &n.target : nullptr;
  const auto batch = draw_batch(*setup.data.training.train, ts.batch_size, g, shard);
  const policy::ObsBatch obs = policy::prepare_obs(policy::to_policy_obs(batch.obs, shape), shape,
                                                   in.policy, normalizer, in.device);
  ConsistencyBatch b;
  b.x0 = normalizer.normalize(data::Normalizer::kActionKey, batch.action.to(in.device));
  // Drawn for the whole batch, then cut to this shard's rows (as one process draws them).
  const TimePairs times = sample_time_pairs(ds, K, setup.data.jump_times, ts.batch_size, g);
  b.times = {shard.of(times.t), shard.of(times.u)};
  b.noise = shard.of(policy::cpu_randn({ts.batch_size, b.x0.size(1), b.x0.size(2)}, g, in.device));
  {
    torch::NoGradGuard no_grad;
    b.teacher_cond = n.teacher->encode(obs);
    if (tgt) b.target_cond = (*tgt)->encode(obs);
  }
  b.student_cond = n.student->encode(obs);
  const ConsistencyLossTerms terms = (*n.loss)(n.student, tgt, b);
  return distill_step_loss(terms);
}

// The loop's validation hook (rank 0): the one-jump scores, logged, their ODE MSE in `result`.
std::function<std::vector<Metric>(std::int64_t)> distill_validate_hook(
    const DistillLoopSetup& setup, DistillResult& result) {
  return [&setup, &result](std::int64_t done) {
    const DistillValidation& validation = *setup.validation;
    const DistillScores scores = validation.score(setup.sampling_model);
    result.final_val_ode_mse = scores.ode;
    spdlog::info(
        "step {}: one-jump MSE to the teacher's ODE endpoint at t = {}: {:.5f} (denoiser {:.5f})",
        done, validation.times().back(), scores.ode.back(), validation.denoiser_ode_mse().back());
    return validation.row(scores, /*with_denoiser=*/false);
  };
}

// The loop's save hook: the student, its EMA (use_ema), the optimizer, the normalizer, the
// teacher and the target network, with the config that records the jump times trained for.
std::function<fs::path(std::int64_t)> distill_save_hook(const DistillLoopSetup& setup) {
  const DistillNetworks& net = setup.net;
  policy::CheckpointContents contents;
  contents.model = net.student.ptr().get();
  contents.ema = setup.in.distill.optim.use_ema ? net.ema.ptr().get() : nullptr;
  contents.optimizer = &setup.optimizer;
  contents.normalizer = &net.normalizer;
  contents.modules.push_back({"teacher", net.teacher.ptr().get()});
  if (net.target) contents.modules.push_back({"target", net.target.ptr().get()});
  return [&setup, contents](std::int64_t step) {
    return save_trainer_checkpoint(
        setup.parallel, setup.run.run, contents,
        policy::CheckpointInfo{"student", step, setup.stored_config, setup.data.shape_json},
        setup.in.distill.optim.keep_last);
  };
}

// The gradient shards, the loop's hooks (each shard's loss, the replicas', EMA's and target's
// refresh, rank 0's validation, the checkpoints) and the loop; its loss, checkpoint and steps go
// in `result`.
void run_distill_loop(const DistillLoopSetup& setup, DistillResult& result) {
  const DistillInputs& in = setup.in;
  const TrainSettings& ts = in.distill.optim;
  DistillNetworks& net = setup.net;
  // ---- gradient shards: every shard but the first computes on replicas of the networks -------
  GradientShards gradient_shards(static_cast<int>(ts.shards),
                                 in.device.is_cpu() ? worker_threads() : 1);
  std::vector<DistillShardNetworks> networks = distill_shard_networks(in, setup.data, net);
  log_shard_layout(ts, setup.parallel, gradient_shards, in.policy,
                   net.student->net->unet->input_dim(), in.device, "pairs");

  // ---- the loop
  // ----------------------------------------------------------------------------------
  net.student->train();
  TrainingLoopHooks hooks;
  hooks.loss = [&](std::int64_t, at::Generator& g, int s) {
    const BatchShard& shard = setup.shards[static_cast<size_t>(s)];
    DistillShardNetworks& n = networks[static_cast<size_t>(s)];
    return setup.trajectories ? trajectory_pairs_loss(setup, n, shard, g)
                              : forward_pairs_loss(setup, n, shard, g);
  };
  hooks.shard_parameters = [&](int s) {
    return networks[static_cast<size_t>(s)].student->parameters();
  };
  const DistillModulePairs pairs(networks, net);
  hooks.sync_shard = [&](int s) {
    for (const auto& p : pairs.replicas[static_cast<size_t>(s)]) p.copy();
  };
  hooks.after_update = [&](std::int64_t step) {
    if (ts.use_ema) pairs.ema->ema_update(models::ema_decay(ts.ema, step), gradient_shards.pool());
    if (pairs.target) pairs.target->ema_update(in.distill.target_decay, gradient_shards.pool());
  };
  if (setup.validation) hooks.validate = distill_validate_hook(setup, result);
  hooks.save = distill_save_hook(setup);
  const TrainingLoopResult loop = setup.parallel.run_loop(
      ts,
      {"distill", "distillation", "distill.lr", in.seed, net.start,
       net.start > 0 ? in.resume_from : fs::path(), false, &gradient_shards},
      setup.optimizer, net.student->parameters(), setup.run.metrics, hooks,
      setup.run.run.path / "student.ckpt");
  result.last_loss = loop.last_loss;
  result.checkpoint = loop.checkpoint;
  result.steps = std::max(net.start, ts.steps);
}

}  // namespace

DistillResult distill_student(const DistillInputs& in) {
  const DistillSettings& ds = in.distill;
  const TrainSettings& ts = ds.optim;
  const std::int64_t K = in.policy.noise_scheduler.num_train_timesteps;
  check_distill_inputs(in);
  const DataParallel parallel{in.group, in.dist_verify};
  const std::vector<BatchShard> shards = gradient_batch_shards(parallel, ts, "distill");

  // ---- data, schedules -------------------------------------------------------------------------
  const DistillData data(in);

  // ---- teacher, student, target, EMA, optimizer ------------------------------------------------
  DistillNetworks net = distill_networks(in, data.training.shape, data.shape_json);
  torch::optim::AdamW optimizer(net.student->parameters(), adamw_options(ts));
  finish_distill_resume(net, optimizer, in);
  log_distill_plan(ds, K, data.jump_times, in.device);

  // Every rank starts from rank 0's networks (the teacher too: it makes the targets).
  parallel.broadcast({net.teacher.ptr().get(), net.student.ptr().get(), net.ema.ptr().get(),
                      net.target ? net.target.ptr().get() : nullptr});
  TrainerRun run = open_trainer_run(parallel, in.open_run, in.run, net.start);

  // The checkpoint's config records the jump times trained for (what an evaluation compares its
  // sampler's jumps with, train::untrained_jump_times), also when the config left them empty.
  const std::string stored_config = with_jump_times(in.config_yaml, data.jump_times);

  // ---- validation: the one-jump output against the teacher's own ODE endpoint (rank 0) ---------
  DistillResult result;
  result.start_step = net.start;
  result.jump_times = data.jump_times;
  std::optional<DistillValidation> validation;
  policy::ConsistencyModel& sampling_model =
      ts.use_ema ? net.ema : net.student;  // what sampling uses
  if (parallel.is_main()) {
    start_distill_validation(validation, result, run.metrics, in, data, net, sampling_model);
  }

  // ---- the teacher's trajectories (targets: trajectories), made once, the same on every rank
  // -----
  std::optional<TeacherTrajectories> trajectories;
  if (ds.targets == DistillTargets::trajectories) {
    make_distill_trajectories(trajectories, result, in, data, net);
  }

  const DistillLoopSetup setup{in,           parallel,   shards,        data,
                               net,          optimizer,  run,           stored_config,
                               trajectories, validation, sampling_model};
  run_distill_loop(setup, result);
  return result;
}

}  // namespace hcp::train
