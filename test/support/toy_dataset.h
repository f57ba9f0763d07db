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
#include "test/support/tiny_configs.h"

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

}  // namespace hcp::test
