// A 1-D two-mode toy task for training tests: the observation is constant and each episode's
// action stays near +0.5 or near -0.5 (alternating episodes), so a good generative policy must
// produce both modes for the same observation.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <vector>

#include "hcp/data/dataset_file.h"
#include "hcp/experiment/experiment_settings.h"

namespace hcp::test {

inline std::vector<data::Episode> two_mode_episodes(int episodes = 8, int steps = 24) {
  std::vector<data::Episode> out;
  for (int e = 0; e < episodes; ++e) {
    data::Episode episode;
    const float mode = e % 2 == 0 ? 0.5f : -0.5f;
    const auto t = torch::arange(steps, torch::kFloat32);
    episode.actions = (mode + 0.05f * torch::sin(t + static_cast<float>(e))).reshape({steps, 1});
    episode.obs["state"] = torch::zeros({steps, 1});
    out.push_back(std::move(episode));
  }
  return out;
}

inline void write_two_mode_dataset(const std::filesystem::path& path) {
  data::DatasetMeta meta;
  meta.env = "toy_two_mode";
  data::write_dataset(path, two_mode_episodes(), meta);
}

/// A tiny teacher config on `dataset` (horizon 8, UNet [16, 32], K = 20).
inline std::string tiny_teacher_yaml(const std::filesystem::path& dataset, const std::string& extra = "") {
  return "name: tiny\n"
         "runtime: {device: cpu, threads: 1, seed: 1}\n"
         "dataset: {path: '" + dataset.string() + "'}\n"
         "policy:\n"
         "  horizon: 8\n"
         "  n_obs_steps: 2\n"
         "  n_action_steps: 4\n"
         "  unet: {down_dims: [16, 32], kernel_size: 3, n_groups: 4, step_embed_dim: 16}\n"
         "  noise_scheduler: {num_train_timesteps: 20}\n"
         "train:\n"
         "  steps: 20\n"
         "  batch_size: 32\n"
         "  lr: 3.0e-3\n"
         "  warmup_steps: 5\n"
         "  log_every: 1\n"
         "  checkpoint_every: 10\n" + extra;
}

}  // namespace hcp::test
