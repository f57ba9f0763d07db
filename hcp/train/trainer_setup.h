// What the teacher's trainer and the distillation set up the same way (teacher_trainer.cpp,
// distill_trainer.cpp): the fp32 check, this rank's rows of every gradient shard, AdamW's options,
// frozen networks, the checks of a checkpoint to resume from, the run folder with its metrics.csv,
// the checkpoint of a step, and the log lines of the shards' layout and the UNet's kernels.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "hcp/core/metrics_writer.h"
#include "hcp/core/run_dir.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/policy/policy_settings.h"
#include "hcp/train/data_parallel.h"
#include "hcp/train/gradient_shards.h"
#include "hcp/train/train_settings.h"
#include "hcp/train/training_data.h"

namespace hcp::train {

/// Throws ConfigError for policy.unet.weights other than fp32 (bf16 is for inference only).
void require_fp32_training(const policy::DiffusionPolicySettings& policy);

/// This rank's rows of each of the `ts.shards` gradient shards of a global batch of
/// `ts.batch_size`; `section` ("train", "distill") names <section>.batch_size and
/// <section>.shards in the error of a batch that does not divide evenly.
std::vector<BatchShard> gradient_batch_shards(const DataParallel& parallel, const TrainSettings& ts,
                                              const std::string& section);

/// AdamW's options from the settings: lr, betas, eps and weight decay.
torch::optim::AdamWOptions adamw_options(const TrainSettings& ts);

/// Evaluation mode and no gradient for every parameter: an EMA, the teacher, a target network.
void freeze_module(torch::nn::Module& module);

/// Throws Error unless `checkpoint` (opened from `path`) is of `kind` and was made for
/// `shape_json`: "<path>: a <kind> checkpoint cannot resume <cannot_resume>", or
/// "<path>: <made_on> on observations/actions <its shape> but this config and dataset give <ours>".
void check_resume_checkpoint(const policy::Checkpoint& checkpoint,
                             const std::filesystem::path& path, const std::string& kind,
                             const std::string& cannot_resume, const std::string& made_on,
                             const std::string& shape_json);

/// The run folder and its metrics.csv (written by rank 0 only).
struct TrainerRun {
  RunDir run;
  MetricsWriter metrics;
};

/// The run folder (rank 0 opens it with `open_run`, or takes `run` when that is empty) and its
/// metrics.csv, whose rows up to `start` are restored when resuming (start > 0).
TrainerRun open_trainer_run(const DataParallel& parallel, const std::function<RunDir()>& open_run,
                            const RunDir& run, std::int64_t start);

/// Writes the checkpoint of step info.step to the run's checkpoints/ on rank 0, keeping the newest
/// `keep_last`; returns its path on every rank.
std::filesystem::path save_trainer_checkpoint(const DataParallel& parallel, const RunDir& run,
                                              const policy::CheckpointContents& contents,
                                              const policy::CheckpointInfo& info,
                                              std::int64_t keep_last);

/// Logs the gradient shards (with several: how many rows of `unit` each computes, on how many
/// threads) and, on the CPU, the UNet's kernels for a shard's rows.
void log_shard_layout(const TrainSettings& ts, const DataParallel& parallel,
                      const GradientShards& gradient_shards,
                      const policy::DiffusionPolicySettings& policy, std::int64_t unet_input_dim,
                      c10::Device device, const char* unit);

}  // namespace hcp::train
