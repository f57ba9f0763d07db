// Training the diffusion teacher (`hcp train`): dataset + SequenceSampler + normalizer fit +
// epsilon-MSE loss + AdamW + cosine schedule with warm-up + EMA (docs/teacher.md, "Training"),
// with validation, progress, metrics.csv, atomic checkpoints, exact resume and NaN handling.
//
// Randomness is keyed on (seed, step): the batch, the noise, the timesteps and any augmentation
// of step k depend only on runtime.seed and k, so a resumed run continues with exactly the losses
// of an uninterrupted one.
#pragma once

#include <c10/core/Device.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "hcp/core/run_dir.h"
#include "hcp/data/dataset_settings.h"
#include "hcp/policy/policy_settings.h"
#include "hcp/train/train_settings.h"

namespace hcp::distributed {
class ProcessGroup;
}

namespace hcp::train {

struct TeacherTrainInputs {
  data::DatasetSettings dataset;
  policy::DiffusionPolicySettings policy;
  TrainSettings train;
  c10::Device device{c10::kCPU};
  std::uint64_t seed = 0;
  RunDir run;               ///< where metrics.csv and checkpoints/ go (unless open_run is set)
  std::string config_yaml;  ///< resolved config, stored in every checkpoint
  std::filesystem::path resume_from;  ///< checkpoint to continue from; empty = fresh
  /// Called once the data, model and any checkpoint have loaded, before the first step; returns
  /// the run folder to write into. The CLI creates (or reopens) the folder and writes config.yaml
  /// there, so bad input (a missing dataset, a refused resume) leaves no folder and changes none.
  std::function<RunDir()> open_run;
  /// Data-parallel training (hcp/train/data_parallel.h): the ranks' group, null for one process.
  std::shared_ptr<distributed::ProcessGroup> group;
  bool dist_verify = false;  ///< runtime.dist_verify
};

struct TrainResult {
  std::int64_t start_step = 0;          ///< 0, or the step resumed from
  std::int64_t steps = 0;               ///< optimizer steps done at the end
  double last_loss = 0.0;               ///< mean training loss of the last logged interval
  double last_val_loss = 0.0;           ///< last validation loss (NaN when there is no split)
  std::filesystem::path checkpoint;     ///< the final checkpoint (also copied to teacher.ckpt)
};

TrainResult train_teacher(const TeacherTrainInputs& inputs);

/// A checkpoint file as given, or the newest checkpoints/step_*.ckpt of a run folder.
std::filesystem::path find_checkpoint(const std::filesystem::path& run_or_checkpoint);

/// run/checkpoints/step_<step, 8 digits>.ckpt
std::filesystem::path checkpoint_path(const RunDir& run, std::int64_t step);

}  // namespace hcp::train
