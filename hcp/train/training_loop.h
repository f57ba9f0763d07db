// The optimizer loop shared by the teacher's trainer and the distillation: the learning-rate
// schedule, step k's randomness keyed on (seed, tag, k) (so resume is exact), the NaN stop with the
// last good checkpoint, the update, the EMA hook, metrics.csv rows every log_every steps (interval
// means of the loss and its parts), validation every val_every steps, checkpoints every
// checkpoint_every steps and at the end, and the progress line. With several gradient shards
// (gradient_shards.h) each step's loss and gradient are computed shard by shard, on all cores.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "hcp/core/metric.h"
#include "hcp/core/metrics_writer.h"
#include "hcp/train/gradient_shards.h"
#include "hcp/train/train_settings.h"

namespace hcp::train {

/// One step's loss: the scalar to minimise and named parts to log (scalars, no autograd needed).
struct StepLoss {
  torch::Tensor loss;
  std::vector<std::pair<std::string, torch::Tensor>> parts;
};

struct TrainingLoopHooks {
  /// The loss of shard `shard` of step k's batch (0 with one shard), drawing every random number
  /// from `g`. Called concurrently for different shards: each shard uses its own networks.
  std::function<StepLoss(std::int64_t step, at::Generator& g, int shard)> loss;
  /// Several shards: the parameters that shard s >= 1 differentiates (its replica's, in the
  /// order of the optimizer's), and the copy of the optimizer's networks into that replica
  /// before each step (both called from the shard's own thread).
  std::function<std::vector<torch::Tensor>(int shard)> shard_parameters;
  std::function<void(int shard)> sync_shard;
  /// After each optimizer update (EMA, target network); may be empty.
  std::function<void(std::int64_t step)> after_update;
  /// The validation row after `done` steps (appended to that step's metrics row); may be empty.
  std::function<std::vector<Metric>(std::int64_t done)> validate;
  /// Writes the checkpoint after `done` steps and returns its path.
  std::function<std::filesystem::path(std::int64_t done)> save;
  /// Data-parallel runs: averages the step's loss values and the gradients over the ranks, so
  /// every rank logs, checks and applies the same numbers (empty: one process).
  std::function<void(const std::vector<torch::Tensor>&)> average;
  /// Data-parallel runs: after each update (and after_update), checks that the ranks agree.
  std::function<void(std::int64_t step)> check_in_sync;
};

struct TrainingLoopSpec {
  std::string name;  ///< "train" / "distill": the progress label and the generator tag <name>.step
  std::string what;  ///< "training" / "distillation", for the divergence error
  std::string lr_key;               ///< "train.lr" / "distill.lr", for the divergence error
  std::uint64_t seed = 0;           ///< runtime.seed
  std::int64_t start = 0;           ///< the step resumed from (0 for a fresh run)
  std::filesystem::path last_good;  ///< the checkpoint resumed from, if any
  bool quiet = false;  ///< no progress line (the ranks other than 0 of a data-parallel run)
  GradientShards* shards = nullptr;  ///< null: one shard, on the calling thread
};

struct TrainingLoopResult {
  double last_loss = 0.0;            ///< mean loss of the last logged interval
  std::filesystem::path checkpoint;  ///< the last checkpoint written (empty if none)
};

/// Runs steps spec.start .. settings.steps - 1 on `optimizer` over `parameters`.
TrainingLoopResult run_training_loop(const TrainSettings& settings, const TrainingLoopSpec& spec,
                                     torch::optim::Optimizer& optimizer,
                                     const std::vector<torch::Tensor>& parameters,
                                     MetricsWriter& metrics, const TrainingLoopHooks& hooks);

}  // namespace hcp::train
