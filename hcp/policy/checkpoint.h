// Checkpoints (docs/teacher.md, "Training"): model, EMA model, optimizer, normalizer, resolved
// config, policy shape, step — one LibTorch archive, written atomically. Loading is strict: every
// parameter and buffer must be present with the model's shape, or the checkpoint is refused with
// what differs.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "hcp/data/normalizer.h"

namespace hcp::policy {

struct CheckpointInfo {
  std::string kind = "teacher";  ///< what wrote it: teacher | student
  std::int64_t step = 0;         ///< optimizer steps done
  std::string config_yaml;       ///< the resolved config of the run
  std::string shape_json;        ///< the policy shape (hcp::policy::policy_shape_json)
};

struct CheckpointContents {
  const torch::nn::Module* model = nullptr;            ///< required
  const torch::nn::Module* ema = nullptr;              ///< optional
  const torch::optim::Optimizer* optimizer = nullptr;  ///< optional
  const data::Normalizer* normalizer = nullptr;        ///< required
  /// Further named modules, e.g. a student's frozen "teacher" and its "target" network; each
  /// is stored under its name (not model, ema, optimizer, normalizer or hcp).
  std::vector<std::pair<std::string, const torch::nn::Module*>> modules;
};

void save_checkpoint(const std::filesystem::path& path, const CheckpointContents& contents,
                     const CheckpointInfo& info);

/// An opened checkpoint; read the parts you need.
class Checkpoint {
 public:
  /// Throws hcp::Error naming the file when it is missing, not an archive, or not ours.
  static Checkpoint open(const std::filesystem::path& path);

  const CheckpointInfo& info() const { return info_; }
  const data::Normalizer& normalizer() const { return normalizer_; }
  bool has_ema() const { return has_ema_; }
  bool has_optimizer() const { return has_optimizer_; }

  /// Loads "model" (or "ema") into `module`; refuses mismatched names or shapes, listing them.
  void load_model(torch::nn::Module& module);
  void load_ema(torch::nn::Module& module);
  void load_optimizer(torch::optim::Optimizer& optimizer);
  /// A module saved in CheckpointContents::modules.
  bool has_module(const std::string& name);
  void load_module(const std::string& name, torch::nn::Module& module);

  const std::filesystem::path& path() const { return path_; }

  /// Digest (core/digest.h) of every stored parameter and buffer of the model, the EMA model and
  /// the named modules, by name, dtype, shape and bytes; not of the optimizer or the metadata.
  /// Equal exactly when two trainings gave the same weights bit for bit.
  std::string weights_digest();

 private:
  void load_state(const std::string& prefix, torch::nn::Module& module);

  std::filesystem::path path_;
  torch::serialize::InputArchive archive_;
  CheckpointInfo info_;
  data::Normalizer normalizer_;
  bool has_ema_ = false;
  bool has_optimizer_ = false;
};

}  // namespace hcp::policy
