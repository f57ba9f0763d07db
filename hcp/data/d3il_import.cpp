#include "hcp/data/d3il_import.h"

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"

namespace fs = std::filesystem;

namespace hcp::data {

Episode to_episode(const D3ilDemo& demo) {
  Episode episode;
  const auto f64 = torch::TensorOptions().dtype(torch::kFloat64);
  episode.obs[kD3ilObsKey] =
      torch::from_blob(const_cast<double*>(demo.obs.data()), {demo.steps, 4}, f64)
          .to(torch::kFloat32);
  episode.actions =
      torch::from_blob(const_cast<double*>(demo.action.data()), {demo.steps, 2}, f64)
          .to(torch::kFloat32);
  episode.attrs["source_file"] = demo.source_file;
  return episode;
}

D3ilImportResult import_d3il_avoiding(const fs::path& dir, const fs::path& out) {
  std::vector<Episode> episodes;
  D3ilImportResult result;
  for (const auto& file : d3il_demo_files(dir)) {
    const D3ilDemo demo = read_d3il_demo(file);
    episodes.push_back(to_episode(demo));
    result.steps += demo.steps;
  }
  result.episodes = static_cast<int>(episodes.size());
  DatasetMeta meta;
  meta.env = "avoiding";
  meta.env_args = nlohmann::json{
      {"source", "d3il"},
      {"source_dir", fs::absolute(dir).lexically_normal().string()},
      {"obs", {{kD3ilObsKey, {"des_x", "des_y", "c_x", "c_y"}}}},
      {"action", "des_c_pos[t+1, :2] - des_c_pos[t, :2]; 0 at the last step"},
      {"episodes", result.episodes}}.dump();
  write_dataset(out, episodes, meta);
  return result;
}

}  // namespace hcp::data
