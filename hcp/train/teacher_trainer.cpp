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
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/checkpoint.h"
#include "hcp/train/data_parallel.h"
#include "hcp/train/gradient_shards.h"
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
  if (in.dataset.path.empty()) throw ConfigError("dataset.path: required for training");
  if (ts.betas.size() != 2) throw ConfigError("train.betas: expected two values [beta1, beta2]");
  if (in.policy.unet.weights != models::WeightPrecision::fp32) {
    throw ConfigError(
        "policy.unet.weights: bf16 is for inference (hcp eval, bench, export); training needs "
        "fp32");
  }
  const DataParallel parallel{in.group, in.dist_verify};
  const int n_shards = static_cast<int>(ts.shards);
  std::vector<BatchShard> shards;
  for (int s = 0; s < n_shards; ++s) {
    shards.push_back(
        parallel.shard(ts.batch_size, "train.batch_size", s, n_shards, "train.shards"));
  }

  // ---- data ------------------------------------------------------------------------------------
  const TrainingData training = load_training_data(in.dataset, in.policy, in.seed);
  const policy::PolicyShape& shape = training.shape;
  const data::SequenceSampler& train_windows = *training.train;
  const data::SequenceSampler* val_windows = training.val.get();

  // ---- model, EMA, optimizer
  // ---------------------------------------------------------------------
  seed_torch(derive_seed(in.seed, "train.init"));
  policy::DiffusionModel model(shape, in.policy);
  policy::DiffusionModel ema(shape, in.policy);
  models::copy_module_state(*ema, *model);  // the EMA starts as a copy (DP: deepcopy)
  model->to(in.device);
  ema->to(in.device);
  ema->eval();
  for (auto& p : ema->parameters()) p.set_requires_grad(false);
  torch::optim::AdamW optimizer(model->parameters(), torch::optim::AdamWOptions(ts.lr)
                                                         .betas({ts.betas[0], ts.betas[1]})
                                                         .eps(ts.adam_eps)
                                                         .weight_decay(ts.weight_decay));
  const diffusion::DdpmScheduler scheduler(in.policy.noise_scheduler);
  const std::string shape_json = policy::policy_shape_json(shape);

  data::Normalizer normalizer;
  std::int64_t start = 0;
  if (!in.resume_from.empty()) {
    Checkpoint checkpoint = Checkpoint::open(in.resume_from);
    if (checkpoint.info().kind != "teacher") {
      throw Error(in.resume_from.string() + ": a " + checkpoint.info().kind +
                  " checkpoint cannot resume teacher training");
    }
    if (checkpoint.info().shape_json != shape_json) {
      throw Error(in.resume_from.string() +
                  ": the checkpoint was trained on observations/actions " +
                  checkpoint.info().shape_json + " but this config and dataset give " + shape_json);
    }
    checkpoint.load_model(*model);
    if (ts.use_ema) checkpoint.load_ema(*ema);
    checkpoint.load_optimizer(optimizer);
    normalizer = checkpoint.normalizer();
    start = checkpoint.info().step;
    spdlog::info("resuming from {} at step {}", in.resume_from.string(), start);
    if (start >= ts.steps) {
      spdlog::warn("the checkpoint is at step {} >= train.steps {}: nothing to do", start,
                   ts.steps);
    }
  } else {
    normalizer = data::Normalizer::fit(training.episodes);
  }
  spdlog::info(
      "teacher: {} parameters, K = {} ({}), device {}",
      [&] {
        std::int64_t n = 0;
        for (const auto& p : model->parameters()) n += p.numel();
        return n;
      }(),
      in.policy.noise_scheduler.num_train_timesteps, in.policy.noise_scheduler.beta_schedule,
      in.device.str());

  parallel.broadcast({model.ptr().get(), ema.ptr().get()});  // every rank starts from rank 0's
  const RunDir run = parallel.open_run([&] { return in.open_run ? in.open_run() : in.run; });
  MetricsWriter metrics(parallel.is_main() ? run.metrics() : fs::path());
  if (start > 0) metrics.restore("step", static_cast<double>(start));

  const auto save = [&](std::int64_t step) {
    const fs::path path = checkpoint_path(run, step);
    if (!parallel.is_main()) return path;  // only rank 0 writes
    CheckpointContents contents;
    contents.model = model.ptr().get();
    contents.ema = ts.use_ema ? ema.ptr().get() : nullptr;
    contents.optimizer = &optimizer;
    contents.normalizer = &normalizer;
    save_checkpoint(path, contents, CheckpointInfo{"teacher", step, in.config_yaml, shape_json});
    prune_checkpoints(path.parent_path(), ts.keep_last);
    return path;
  };

  const auto validate = [&]() {
    torch::NoGradGuard no_grad;
    model->eval();
    double total = 0.0;
    for (std::int64_t b = 0; b < ts.val_batches; ++b) {
      at::Generator g = step_generator(in.seed, "train.val", b);  // the same batches every time
      const auto batch = draw_batch(*val_windows, ts.batch_size, g);
      total += diffusion_loss(model, scheduler, normalizer, policy::to_policy_obs(batch.obs, shape),
                              batch.action, g, in.device)
                   .item<double>();
    }
    model->train();
    return total / static_cast<double>(ts.val_batches);
  };

  // ---- gradient shards: a replica of the model for every shard but the first ------------------
  GradientShards gradient_shards(n_shards, in.device.is_cpu() ? worker_threads() : 1);
  std::vector<policy::DiffusionModel> replicas;
  for (int s = 1; s < n_shards; ++s) {
    replicas.emplace_back(shape, in.policy);
    replicas.back()->to(in.device);
    replicas.back()->train();
  }
  if (n_shards > 1) {
    spdlog::info("{} gradient shards of {} windows on {} thread(s), {} intra-op thread(s) each",
                 n_shards, ts.batch_size / n_shards / parallel.world_size(),
                 gradient_shards.workers(), gradient_shards.intra_op_threads());
  }
  if (in.device.is_cpu()) {
    spdlog::info("kernels: {}", models::describe_unet_kernels(
                                    in.policy.unet, model->unet->input_dim(), in.policy.horizon,
                                    ts.batch_size / n_shards / parallel.world_size(), true));
  }

  // ---- the loop --------------------------------------------------------------------------------
  TrainResult result;
  result.start_step = start;
  result.last_val_loss = std::numeric_limits<double>::quiet_NaN();
  model->train();
  TrainingLoopHooks hooks;
  hooks.loss = [&](std::int64_t, at::Generator& g, int s) {
    const BatchShard& shard = shards[static_cast<size_t>(s)];
    policy::DiffusionModel& net = s == 0 ? model : replicas[static_cast<size_t>(s - 1)];
    const auto batch = draw_batch(train_windows, ts.batch_size, g, shard);
    return StepLoss{
        diffusion_loss(net, scheduler, normalizer, policy::to_policy_obs(batch.obs, shape),
                       batch.action, g, in.device, shard, ts.batch_size),
        {}};
  };
  hooks.shard_parameters = [&](int s) {
    return replicas[static_cast<size_t>(s - 1)]->parameters();
  };
  // The tensors matched by name once: every step refreshes the replicas and the EMA from them.
  std::vector<models::ModulePairs> replica_pairs;
  for (auto& replica : replicas) replica_pairs.emplace_back(*replica, *model);
  const models::ModulePairs ema_pairs(*ema, *model);
  hooks.sync_shard = [&](int s) { replica_pairs[static_cast<size_t>(s - 1)].copy(); };
  hooks.after_update = [&](std::int64_t step) {
    if (ts.use_ema) ema_pairs.ema_update(models::ema_decay(ts.ema, step), gradient_shards.pool());
  };
  if (val_windows && parallel.is_main()) {
    hooks.validate = [&](std::int64_t done) {
      result.last_val_loss = validate();
      spdlog::info("step {}: validation loss {:.5f}", done, result.last_val_loss);
      return std::vector<Metric>{{"val_loss", result.last_val_loss}};
    };
  }
  hooks.save = save;
  const TrainingLoopResult loop =
      parallel.run_loop(ts,
                        {"train", "training", "train.lr", in.seed, start,
                         start > 0 ? in.resume_from : fs::path(), false, &gradient_shards},
                        optimizer, model->parameters(), metrics, hooks, run.path / "teacher.ckpt");
  result.last_loss = loop.last_loss;
  result.checkpoint = loop.checkpoint;
  result.steps = std::max(start, ts.steps);
  return result;
}

}  // namespace hcp::train
