#include "hcp/train/teacher_trainer.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "hcp/core/error.h"
#include "hcp/core/metrics_writer.h"
#include "hcp/core/runtime.h"
#include "hcp/core/seeding.h"
#include "hcp/data/dataset_file.h"
#include "hcp/data/normalizer.h"
#include "hcp/data/sequence_sampler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/models/ema.h"
#include "hcp/models/unet_layers.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/data_parallel.h"
#include "hcp/train/gradient_shards.h"
#include "hcp/train/trainer_setup.h"
#include "hcp/train/training_data.h"
#include "hcp/train/training_loop.h"

namespace fs = std::filesystem;

namespace hcp::train {
namespace {

// Diffusion Policy's training loss (Ho et al. 2020, Eq. 14): normalize, draw noise and timesteps
// t ~ U{0..K-1} from `generator`, x_t = add_noise(x0, noise, t), mean((eps_theta(x_t, t, c) -
// noise)^2). obs: the Policy contract; action [B, T, Da] unnormalized. A scalar on `device`.
// With a shard, obs and action are its rows of a batch of `batch` and the noise and timesteps
// are drawn for the whole batch, then cut to the same rows (so N ranks draw what one process does).
torch::Tensor diffusion_loss(policy::DiffusionModel& model,
                             const diffusion::DdpmScheduler& scheduler,
                             const data::Normalizer& normalizer, const policy::ObsBatch& obs,
                             const torch::Tensor& action, at::Generator& generator,
                             c10::Device device, const BatchShard& shard = {},
                             std::int64_t batch = 0) {
  policy::ObsBatch on_device;
  for (const auto& [key, x] : obs) on_device[key] = x.to(device);
  const policy::ObsBatch normalized = policy::normalize_obs(on_device, normalizer);
  const torch::Tensor x0 = normalizer.normalize(data::Normalizer::kActionKey, action.to(device));
  const std::int64_t B = shard.end == 0 ? x0.size(0) : batch;
  const torch::Tensor noise =
      shard.of(policy::cpu_randn({B, x0.size(1), x0.size(2)}, generator, device));
  const torch::Tensor t = shard.of(
      torch::randint(scheduler.num_train_timesteps(), {B}, generator, torch::kInt64).to(device));
  const torch::Tensor x_t = scheduler.add_noise(x0, noise, t);
  const torch::Tensor cond = model->encode(normalized);
  const torch::Tensor eps = model->predict_eps(x_t, t, cond);
  return torch::mse_loss(eps, noise);
}

// Refuses inputs a teacher cannot train on: no dataset path, train.betas not two values, bf16.
void check_teacher_inputs(const TeacherTrainInputs& in) {
  if (in.dataset.path.empty()) throw ConfigError("dataset.path: required for training");
  if (in.train.betas.size() != 2) {
    throw ConfigError("train.betas: expected two values [beta1, beta2]");
  }
  require_fp32_training(in.policy);
}

// Loads the model, the EMA (train.use_ema), the optimizer and the normalizer of the checkpoint
// to resume from (its kind and shape checked); returns its step.
std::int64_t resume_teacher(const TeacherTrainInputs& in, policy::DiffusionModel& model,
                            policy::DiffusionModel& ema, torch::optim::Optimizer& optimizer,
                            data::Normalizer& normalizer, const std::string& shape_json) {
  const TrainSettings& ts = in.train;
  policy::Checkpoint checkpoint = policy::Checkpoint::open(in.resume_from);
  check_resume_checkpoint(checkpoint, in.resume_from, "teacher", "teacher training",
                          "the checkpoint was trained", shape_json);
  checkpoint.load_model(*model);
  if (ts.use_ema) checkpoint.load_ema(*ema);
  checkpoint.load_optimizer(optimizer);
  normalizer = checkpoint.normalizer();
  const std::int64_t start = checkpoint.info().step;
  spdlog::info("resuming from {} at step {}", in.resume_from.string(), start);
  if (start >= ts.steps) {
    spdlog::warn("the checkpoint is at step {} >= train.steps {}: nothing to do", start, ts.steps);
  }
  return start;
}

// The teacher's log line: its parameter count, K and the beta schedule, the device.
void log_teacher_model(const TeacherTrainInputs& in, policy::DiffusionModel& model) {
  spdlog::info(
      "teacher: {} parameters, K = {} ({}), device {}",
      [&] {
        std::int64_t n = 0;
        for (const auto& p : model->parameters()) n += p.numel();
        return n;
      }(),
      in.policy.noise_scheduler.num_train_timesteps, in.policy.noise_scheduler.beta_schedule,
      in.device.str());
}

// A teacher's training once its model, EMA, optimizer and run folder are set up: what the loop
// and its hooks use (every member outlives the loop).
struct TeacherLoopSetup {
  const TeacherTrainInputs& in;
  const DataParallel& parallel;
  const std::vector<BatchShard>& shards;
  const TrainingData& training;
  const diffusion::DdpmScheduler& scheduler;
  const data::Normalizer& normalizer;
  const std::string& shape_json;
  policy::DiffusionModel& model;
  policy::DiffusionModel& ema;
  torch::optim::Optimizer& optimizer;
  TrainerRun& run;
};

// The mean validation loss of the model over train.val_batches batches of the validation
// windows (the model in eval mode for it).
double teacher_val_loss(const TeacherLoopSetup& setup) {
  const TeacherTrainInputs& in = setup.in;
  const TrainSettings& ts = in.train;
  policy::DiffusionModel& model = setup.model;
  torch::NoGradGuard no_grad;
  model->eval();
  double total = 0.0;
  for (std::int64_t b = 0; b < ts.val_batches; ++b) {
    at::Generator g = step_generator(in.seed, "train.val", b);  // the same batches every time
    const auto batch = draw_batch(*setup.training.val, ts.batch_size, g);
    total += diffusion_loss(model, setup.scheduler, setup.normalizer,
                            policy::to_policy_obs(batch.obs, setup.training.shape), batch.action, g,
                            in.device)
                 .item<double>();
  }
  model->train();
  return total / static_cast<double>(ts.val_batches);
}

// The loop's save hook: the model, the EMA (train.use_ema), the optimizer and the normalizer.
std::function<fs::path(std::int64_t)> teacher_save_hook(const TeacherLoopSetup& setup) {
  policy::CheckpointContents contents;
  contents.model = setup.model.ptr().get();
  contents.ema = setup.in.train.use_ema ? setup.ema.ptr().get() : nullptr;
  contents.optimizer = &setup.optimizer;
  contents.normalizer = &setup.normalizer;
  return [&setup, contents](std::int64_t step) {
    return save_trainer_checkpoint(
        setup.parallel, setup.run.run, contents,
        policy::CheckpointInfo{"teacher", step, setup.in.config_yaml, setup.shape_json},
        setup.in.train.keep_last);
  };
}

// A replica of the model for every gradient shard but the first, on the device, in training mode.
std::vector<policy::DiffusionModel> teacher_replicas(const TeacherTrainInputs& in,
                                                     const policy::PolicyShape& shape) {
  std::vector<policy::DiffusionModel> replicas;
  for (int s = 1; s < static_cast<int>(in.train.shards); ++s) {
    replicas.emplace_back(shape, in.policy);
    replicas.back()->to(in.device);
    replicas.back()->train();
  }
  return replicas;
}

// The gradient shards, the loop's hooks (each shard's loss on its replica, the replicas' and the
// EMA's refresh, rank 0's validation, the checkpoints) and the loop; returns the training's result.
TrainResult run_teacher_loop(const TeacherLoopSetup& setup, std::int64_t start) {
  const TeacherTrainInputs& in = setup.in;
  const TrainSettings& ts = in.train;
  policy::DiffusionModel& model = setup.model;
  // ---- gradient shards: a replica of the model for every shard but the first ------------------
  GradientShards gradient_shards(static_cast<int>(ts.shards),
                                 in.device.is_cpu() ? worker_threads() : 1);
  std::vector<policy::DiffusionModel> replicas = teacher_replicas(in, setup.training.shape);
  log_shard_layout(ts, setup.parallel, gradient_shards, in.policy, model->unet->input_dim(),
                   in.device, "windows");

  // ---- the loop --------------------------------------------------------------------------------
  TrainResult result;
  result.start_step = start;
  result.last_val_loss = std::numeric_limits<double>::quiet_NaN();
  model->train();
  TrainingLoopHooks hooks;
  hooks.loss = [&](std::int64_t, at::Generator& g, int s) {
    const BatchShard& shard = setup.shards[static_cast<size_t>(s)];
    policy::DiffusionModel& net = s == 0 ? model : replicas[static_cast<size_t>(s - 1)];
    const auto batch = draw_batch(*setup.training.train, ts.batch_size, g, shard);
    return StepLoss{diffusion_loss(net, setup.scheduler, setup.normalizer,
                                   policy::to_policy_obs(batch.obs, setup.training.shape),
                                   batch.action, g, in.device, shard, ts.batch_size),
                    {}};
  };
  hooks.shard_parameters = [&](int s) {
    return replicas[static_cast<size_t>(s - 1)]->parameters();
  };
  // The tensors matched by name once: every step refreshes the replicas and the EMA from them.
  std::vector<models::ModulePairs> replica_pairs;
  for (auto& replica : replicas) replica_pairs.emplace_back(*replica, *model);
  const models::ModulePairs ema_pairs(*setup.ema, *model);
  hooks.sync_shard = [&](int s) { replica_pairs[static_cast<size_t>(s - 1)].copy(); };
  hooks.after_update = [&](std::int64_t step) {
    if (ts.use_ema) ema_pairs.ema_update(models::ema_decay(ts.ema, step), gradient_shards.pool());
  };
  if (setup.training.val && setup.parallel.is_main()) {
    hooks.validate = [&](std::int64_t done) {
      result.last_val_loss = teacher_val_loss(setup);
      spdlog::info("step {}: validation loss {:.5f}", done, result.last_val_loss);
      return std::vector<Metric>{{"val_loss", result.last_val_loss}};
    };
  }
  hooks.save = teacher_save_hook(setup);
  const TrainingLoopResult loop =
      setup.parallel.run_loop(ts,
                              {"train", "training", "train.lr", in.seed, start,
                               start > 0 ? in.resume_from : fs::path(), false, &gradient_shards},
                              setup.optimizer, model->parameters(), setup.run.metrics, hooks,
                              setup.run.run.path / "teacher.ckpt");
  result.last_loss = loop.last_loss;
  result.checkpoint = loop.checkpoint;
  result.steps = std::max(start, ts.steps);
  return result;
}

}  // namespace

fs::path checkpoint_path(const RunDir& run, std::int64_t step) {
  char name[32];
  std::snprintf(name, sizeof name, "step_%08lld.ckpt", static_cast<long long>(step));
  return run.path / "checkpoints" / name;
}

fs::path find_checkpoint(const fs::path& run_or_checkpoint) {
  std::error_code ec;
  if (fs::is_regular_file(run_or_checkpoint, ec)) return run_or_checkpoint;
  if (fs::is_directory(run_or_checkpoint, ec)) {
    const auto files = run_checkpoints(run_or_checkpoint / "checkpoints");
    if (files.empty()) {
      throw Error("'" + run_or_checkpoint.string() +
                  "' has no checkpoints/step_*.ckpt to resume from");
    }
    return files.back();
  }
  throw Error("cannot resume from '" + run_or_checkpoint.string() +
              "': no such run folder or checkpoint");
}

TrainResult train_teacher(const TeacherTrainInputs& in) {
  const TrainSettings& ts = in.train;
  check_teacher_inputs(in);
  const DataParallel parallel{in.group, in.dist_verify};
  const std::vector<BatchShard> shards = gradient_batch_shards(parallel, ts, "train");

  // ---- data ------------------------------------------------------------------------------------
  const TrainingData training = load_training_data(in.dataset, in.policy, in.seed);
  const policy::PolicyShape& shape = training.shape;

  // ---- model, EMA, optimizer
  // ---------------------------------------------------------------------
  seed_torch(derive_seed(in.seed, "train.init"));
  policy::DiffusionModel model(shape, in.policy);
  policy::DiffusionModel ema(shape, in.policy);
  models::copy_module_state(*ema, *model);  // the EMA starts as a copy (DP: deepcopy)
  model->to(in.device);
  ema->to(in.device);
  freeze_module(*ema);
  torch::optim::AdamW optimizer(model->parameters(), adamw_options(ts));
  const diffusion::DdpmScheduler scheduler(in.policy.noise_scheduler);
  const std::string shape_json = policy::policy_shape_json(shape);

  data::Normalizer normalizer;
  std::int64_t start = 0;
  if (!in.resume_from.empty()) {
    start = resume_teacher(in, model, ema, optimizer, normalizer, shape_json);
  } else {
    normalizer = data::Normalizer::fit(training.episodes);
  }
  log_teacher_model(in, model);

  parallel.broadcast({model.ptr().get(), ema.ptr().get()});  // every rank starts from rank 0's
  TrainerRun run = open_trainer_run(parallel, in.open_run, in.run, start);
  const TeacherLoopSetup setup{in,         parallel, shards, training,  scheduler, normalizer,
                               shape_json, model,    ema,    optimizer, run};
  return run_teacher_loop(setup, start);
}

}  // namespace hcp::train
