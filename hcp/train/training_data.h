// What the teacher and distillation trainers share: the dataset windows they train on, the
// step-keyed randomness that makes resume exact, and the checkpoint files of a run folder.
#pragma once

#include <ATen/core/Generator.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "hcp/core/worker_pool.h"
#include "hcp/data/dataset_settings.h"
#include "hcp/data/episode.h"
#include "hcp/data/sequence_sampler.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::train {

/// The episodes (only the keys the policy sees) and their training / validation windows.
struct TrainingData {
  policy::PolicyShape shape;
  std::vector<data::Episode> episodes;
  std::unique_ptr<data::SequenceSampler> train;  ///< always set
  std::unique_ptr<data::SequenceSampler> val;    ///< null without a validation split
};

/// Opens dataset.path, resolves the policy shape, splits episodes (DP's rule, seeded) and builds
/// the windows. Throws ConfigError when dataset.path is empty, hcp::Error for a bad file.
TrainingData load_training_data(const data::DatasetSettings& dataset,
                                const policy::DiffusionPolicySettings& policy, std::uint64_t seed);

/// Step k's randomness: a CPU generator and the global torch seed (for augmentations inside
/// modules, e.g. random crops), both derived from (seed, tag, k) and nothing carried across steps.
at::Generator step_generator(std::uint64_t seed, const std::string& tag, std::int64_t k);

/// The rows [begin, end) of a global batch that one rank of a data-parallel run computes.
struct BatchShard {
  std::int64_t begin = 0;
  std::int64_t end = 0;  ///< 0: the whole batch
  /// These rows of a tensor drawn for the whole batch (dimension 0).
  torch::Tensor of(const torch::Tensor& whole) const {
    return end == 0 ? whole : whole.narrow(0, begin, end - begin);
  }
};

/// `batch` windows drawn uniformly (with replacement) from `windows` with `generator`; with a
/// shard, the same draw but only the shard's windows are assembled.
data::SequenceBatch draw_batch(const data::SequenceSampler& windows, std::int64_t batch,
                               at::Generator& generator, const BatchShard& shard = {});

/// The error of a training step whose loss is not finite: "<what> stopped at step N: the loss is
/// nan (diverged; try a lower <lr_key>). The last good checkpoint is ...".
[[noreturn]] void throw_diverged(const std::string& what, std::int64_t step, double loss,
                                 const std::string& lr_key, const std::filesystem::path& last_good);

/// Replaces tensors by their mean over the ranks of a data-parallel run (empty: one process).
using AverageOverRanks = std::function<void(const std::vector<torch::Tensor>&)>;

/// One optimizer update from the gradients in `parameters`: averaged over the ranks (when
/// `average` is set), gradient-norm clipping when grad_clip > 0, step.
/// An AdamW step runs on `pool`'s threads when one is given (adamw_step.h: the same bits).
void optimizer_update(torch::optim::Optimizer& optimizer,
                      const std::vector<torch::Tensor>& parameters, double grad_clip,
                      const AverageOverRanks& average = {}, WorkerPool* pool = nullptr);

/// folder/step_*.ckpt, oldest first.
std::vector<std::filesystem::path> run_checkpoints(const std::filesystem::path& folder);

/// Removes the oldest step_*.ckpt of `folder` until `keep_last` remain.
void prune_checkpoints(const std::filesystem::path& folder, std::int64_t keep_last);

/// Publishes `checkpoint` under a stable name (e.g. RUN/teacher.ckpt): a hard link (or a copy)
/// renamed into place atomically.
void publish_checkpoint(const std::filesystem::path& checkpoint,
                        const std::filesystem::path& stable);

}  // namespace hcp::train
