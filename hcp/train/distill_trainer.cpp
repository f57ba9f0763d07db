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
#include "hcp/policy/consistency_model.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/checkpoint.h"
#include "hcp/train/consistency_loss.h"
#include "hcp/train/data_parallel.h"
#include "hcp/train/distill_validation.h"
#include "hcp/train/gradient_shards.h"
#include "hcp/train/policy_loader.h"
#include "hcp/train/teacher_trajectories.h"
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

}  // namespace

DistillResult distill_student(const DistillInputs& in) {
  const DistillSettings& ds = in.distill;
  const TrainSettings& ts = ds.optim;
  const std::int64_t K = in.policy.noise_scheduler.num_train_timesteps;
  validate_distill_settings(ds, K);
  if (in.policy.unet.weights != models::WeightPrecision::fp32) {
    throw ConfigError(
        "policy.unet.weights: bf16 is for inference (hcp eval, bench, export); training needs "
        "fp32");
  }
  if (in.resume_from.empty() && in.teacher.empty()) {
    throw UsageError("distillation needs the teacher checkpoint (--teacher CKPT)");
  }
  const DataParallel parallel{in.group, in.dist_verify};
  const int n_shards = static_cast<int>(ts.shards);
  std::vector<BatchShard> shards;
  for (int s = 0; s < n_shards; ++s) {
    shards.push_back(
        parallel.shard(ts.batch_size, "distill.batch_size", s, n_shards, "distill.shards"));
  }

  // ---- data, schedules -------------------------------------------------------------------------
  const TrainingData training = load_training_data(in.dataset, in.policy, in.seed);
  const policy::PolicyShape& shape = training.shape;
  const data::SequenceSampler* val_windows =
      training.val ? training.val.get() : training.train.get();
  const diffusion::DdpmScheduler ddpm(in.policy.noise_scheduler);
  const diffusion::DdimScheduler ddim(in.policy.noise_scheduler);
  const diffusion::SigmaSchedule sigmas(ddpm);
  const std::string shape_json = policy::policy_shape_json(shape);

  const std::vector<policy::SamplerSettings> jump_samplers =
      in.jump_samplers.empty() ? std::vector<policy::SamplerSettings>{in.sampler}
                               : in.jump_samplers;
  const std::vector<std::int64_t> jump_times = resolved_jump_times(ds, jump_samplers, in.policy);

  // ---- teacher, student, target, EMA, optimizer ------------------------------------------------
  seed_torch(derive_seed(in.seed, "distill.init"));
  policy::DiffusionModel teacher(nullptr);
  policy::ConsistencyModel student(shape, in.policy);
  policy::ConsistencyModel ema(shape, in.policy);
  policy::ConsistencyModel target(nullptr);
  if (ds.target_decay > 0) target = policy::ConsistencyModel(shape, in.policy);

  data::Normalizer normalizer;
  std::int64_t start = 0;
  std::unique_ptr<Checkpoint> resumed;
  if (!in.resume_from.empty()) {
    resumed = std::make_unique<Checkpoint>(Checkpoint::open(in.resume_from));
    if (resumed->info().kind != "student") {
      throw Error(in.resume_from.string() + ": a " + resumed->info().kind +
                  " checkpoint cannot resume distillation (give a student checkpoint)");
    }
    if (resumed->info().shape_json != shape_json) {
      throw Error(in.resume_from.string() + ": the student was distilled on observations/actions " +
                  resumed->info().shape_json + " but this config and dataset give " + shape_json);
    }
    teacher = policy::DiffusionModel(shape, in.policy);
    resumed->load_module("teacher", *teacher);
    resumed->load_model(*student);
    normalizer = resumed->normalizer();
    start = resumed->info().step;
  } else {
    Checkpoint teacher_file = Checkpoint::open(in.teacher);
    teacher = load_teacher_model(teacher_file, shape, in.policy);
    student->init_from_teacher(teacher);  // phi <- the teacher's EMA weights (docs/method.md)
    normalizer = teacher_file.normalizer();
  }
  teacher->eval();
  for (auto& p : teacher->parameters()) p.set_requires_grad(false);
  models::copy_module_state(*ema, *student);
  if (target) models::copy_module_state(*target, *student);
  if (resumed && ts.use_ema) resumed->load_ema(*ema);
  if (resumed && target) resumed->load_module("target", *target);
  teacher->to(in.device);
  student->to(in.device);
  ema->to(in.device);
  for (policy::ConsistencyModel* m : {&ema, &target}) {
    if (!*m) continue;
    (*m)->to(in.device);
    (*m)->eval();
    for (auto& p : (*m)->parameters()) p.set_requires_grad(false);
  }
  torch::optim::AdamW optimizer(student->parameters(), torch::optim::AdamWOptions(ts.lr)
                                                           .betas({ts.betas[0], ts.betas[1]})
                                                           .eps(ts.adam_eps)
                                                           .weight_decay(ts.weight_decay));
  if (resumed) {
    resumed->load_optimizer(optimizer);
    spdlog::info("resuming distillation from {} at step {}", in.resume_from.string(), start);
    if (start >= ts.steps) {
      spdlog::warn("the checkpoint is at step {} >= distill.steps {}: nothing to do", start,
                   ts.steps);
    }
  }
  resumed.reset();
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
      enum_name(ds.metric), in.device.str());

  // Every rank starts from rank 0's networks (the teacher too: it makes the targets).
  parallel.broadcast({teacher.ptr().get(), student.ptr().get(), ema.ptr().get(),
                      target ? target.ptr().get() : nullptr});
  const RunDir run = parallel.open_run([&] { return in.open_run ? in.open_run() : in.run; });
  MetricsWriter metrics(parallel.is_main() ? run.metrics() : fs::path());
  if (start > 0) metrics.restore("step", static_cast<double>(start));

  // The checkpoint's config records the jump times trained for (what an evaluation compares its
  // sampler's jumps with, train::untrained_jump_times), also when the config left them empty.
  const std::string stored_config = with_jump_times(in.config_yaml, jump_times);
  const auto save = [&](std::int64_t step) {
    const fs::path path = checkpoint_path(run, step);
    if (!parallel.is_main()) return path;  // only rank 0 writes
    CheckpointContents contents;
    contents.model = student.ptr().get();
    contents.ema = ts.use_ema ? ema.ptr().get() : nullptr;
    contents.optimizer = &optimizer;
    contents.normalizer = &normalizer;
    contents.modules.push_back({"teacher", teacher.ptr().get()});
    if (target) contents.modules.push_back({"target", target.ptr().get()});
    save_checkpoint(path, contents, CheckpointInfo{"student", step, stored_config, shape_json});
    prune_checkpoints(path.parent_path(), ts.keep_last);
    return path;
  };

  // ---- validation: the one-jump output against the teacher's own ODE endpoint (rank 0) ---------
  DistillResult result;
  result.start_step = start;
  result.jump_times = jump_times;
  std::optional<DistillValidation> validation;
  policy::ConsistencyModel& sampling_model = ts.use_ema ? ema : student;  // what sampling uses
  if (parallel.is_main()) {
    validation.emplace(DistillValidationSpec{resolved_val_times(ds, jump_times, K), ts.val_batches,
                                             ts.batch_size, in.seed, in.device,
                                             ds.targets == DistillTargets::forward ? &ds : nullptr},
                       *val_windows, shape, in.policy, normalizer, teacher);
    result.val_times = validation->times();
    result.denoiser_ode_mse = validation->denoiser_ode_mse();
    if (start == 0) {
      const DistillScores scores = validation->score(sampling_model);
      result.initial_val_ode_mse = scores.ode;
      std::vector<Metric> row = validation->row(scores, /*with_denoiser=*/true);
      row.insert(row.begin(), {"step", 0.0});
      metrics.append(row);
    }
  }

  // ---- the teacher's trajectories (targets: trajectories), made once, the same on every rank
  // -----
  std::optional<TeacherTrajectories> trajectories;
  if (ds.targets == DistillTargets::trajectories) {
    std::vector<std::int64_t> centres = jump_times;
    if (centres.empty())
      centres.push_back(K - 1);  // t_sampling: uniform, no jump time: the whole grid
    trajectories.emplace(
        TrajectoryCacheSpec{ds.trajectories, ds.trajectory_batch, in.seed, in.device},
        *training.train, shape, in.policy, normalizer, teacher,
        trajectory_sources(jump_samplers, centres, in.policy));
    result.trajectories = trajectories->size();
    result.trajectory_seconds = trajectories->seconds();
  }

  // ---- gradient shards: every shard but the first computes on replicas of the networks -------
  struct Networks {
    policy::ConsistencyModel student{nullptr};
    policy::DiffusionModel teacher{nullptr};
    policy::ConsistencyModel target{nullptr};
    std::unique_ptr<ConsistencyLoss> loss;
  };
  GradientShards gradient_shards(n_shards, in.device.is_cpu() ? worker_threads() : 1);
  std::vector<Networks> networks(static_cast<size_t>(n_shards));
  networks[0] = {student, teacher, target,
                 std::make_unique<ConsistencyLoss>(ds, teacher, ddim, sigmas)};
  for (int s = 1; s < n_shards; ++s) {
    Networks& n = networks[static_cast<size_t>(s)];
    n.student = policy::ConsistencyModel(shape, in.policy);
    n.student->to(in.device);
    n.student->train();
    n.teacher = policy::DiffusionModel(shape, in.policy);  // the teacher, copied once
    models::copy_module_state(*n.teacher, *teacher);
    n.teacher->to(in.device);
    n.teacher->eval();
    for (auto& p : n.teacher->parameters()) p.set_requires_grad(false);
    if (target) {
      n.target = policy::ConsistencyModel(shape, in.policy);
      n.target->to(in.device);
      n.target->eval();
      for (auto& p : n.target->parameters()) p.set_requires_grad(false);
    }
    n.loss = std::make_unique<ConsistencyLoss>(ds, n.teacher, ddim, sigmas);
  }
  if (n_shards > 1) {
    spdlog::info("{} gradient shards of {} pairs on {} thread(s), {} intra-op thread(s) each",
                 n_shards, ts.batch_size / n_shards / parallel.world_size(),
                 gradient_shards.workers(), gradient_shards.intra_op_threads());
  }
  if (in.device.is_cpu()) {
    spdlog::info("kernels: {}",
                 models::describe_unet_kernels(
                     in.policy.unet, student->net->unet->input_dim(), in.policy.horizon,
                     ts.batch_size / n_shards / parallel.world_size(), true));
  }

  // ---- the loop
  // ----------------------------------------------------------------------------------
  student->train();
  TrainingLoopHooks hooks;
  hooks.loss = [&](std::int64_t, at::Generator& g, int s) {
    const BatchShard& shard = shards[static_cast<size_t>(s)];
    Networks& n = networks[static_cast<size_t>(s)];
    policy::ConsistencyModel* tgt = n.target ? &n.target : nullptr;
    if (trajectories) {
      const TrajectoryPairs pairs = trajectories->draw(ds, ts.batch_size, g, shard);
      const policy::ObsBatch obs = policy::prepare_obs(
          policy::to_policy_obs(training.train->batch(pairs.windows).obs, shape), shape, in.policy,
          normalizer, in.device);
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
      return StepLoss{terms.total,
                      {{"loss_ctm", terms.ctm.detach()}, {"loss_dsm", terms.dsm.detach()}}};
    }
    const auto batch = draw_batch(*training.train, ts.batch_size, g, shard);
    const policy::ObsBatch obs = policy::prepare_obs(policy::to_policy_obs(batch.obs, shape), shape,
                                                     in.policy, normalizer, in.device);
    ConsistencyBatch b;
    b.x0 = normalizer.normalize(data::Normalizer::kActionKey, batch.action.to(in.device));
    // Drawn for the whole batch, then cut to this shard's rows (as one process draws them).
    const TimePairs times = sample_time_pairs(ds, K, jump_times, ts.batch_size, g);
    b.times = {shard.of(times.t), shard.of(times.u)};
    b.noise =
        shard.of(policy::cpu_randn({ts.batch_size, b.x0.size(1), b.x0.size(2)}, g, in.device));
    {
      torch::NoGradGuard no_grad;
      b.teacher_cond = n.teacher->encode(obs);
      if (tgt) b.target_cond = (*tgt)->encode(obs);
    }
    b.student_cond = n.student->encode(obs);
    const ConsistencyLossTerms terms = (*n.loss)(n.student, tgt, b);
    return StepLoss{terms.total,
                    {{"loss_ctm", terms.ctm.detach()}, {"loss_dsm", terms.dsm.detach()}}};
  };
  hooks.shard_parameters = [&](int s) {
    return networks[static_cast<size_t>(s)].student->parameters();
  };
  // The tensors matched by name once: every step refreshes the replicas, the EMA and the target
  // network from them.
  std::vector<std::vector<models::ModulePairs>> replica_pairs(networks.size());
  for (size_t s = 1; s < networks.size(); ++s) {
    replica_pairs[s].emplace_back(*networks[s].student, *student);
    if (networks[s].target) replica_pairs[s].emplace_back(*networks[s].target, *target);
  }
  const models::ModulePairs ema_pairs(*ema, *student);
  std::optional<models::ModulePairs> target_pairs;
  if (target) target_pairs.emplace(*target, *student);
  hooks.sync_shard = [&](int s) {
    for (const auto& pairs : replica_pairs[static_cast<size_t>(s)]) pairs.copy();
  };
  hooks.after_update = [&](std::int64_t step) {
    if (ts.use_ema) ema_pairs.ema_update(models::ema_decay(ts.ema, step), gradient_shards.pool());
    if (target_pairs) target_pairs->ema_update(ds.target_decay, gradient_shards.pool());
  };
  if (validation) {
    hooks.validate = [&](std::int64_t done) {
      const DistillScores scores = validation->score(sampling_model);
      result.final_val_ode_mse = scores.ode;
      spdlog::info(
          "step {}: one-jump MSE to the teacher's ODE endpoint at t = {}: {:.5f} (denoiser {:.5f})",
          done, validation->times().back(), scores.ode.back(),
          validation->denoiser_ode_mse().back());
      return validation->row(scores, /*with_denoiser=*/false);
    };
  }
  hooks.save = save;
  const TrainingLoopResult loop = parallel.run_loop(
      ts,
      {"distill", "distillation", "distill.lr", in.seed, start,
       start > 0 ? in.resume_from : fs::path(), false, &gradient_shards},
      optimizer, student->parameters(), metrics, hooks, run.path / "student.ckpt");
  result.last_loss = loop.last_loss;
  result.checkpoint = loop.checkpoint;
  result.steps = std::max(start, ts.steps);
  return result;
}

}  // namespace hcp::train
