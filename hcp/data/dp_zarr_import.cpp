#include "hcp/data/dp_zarr_import.h"

#include <torch/torch.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"
#include "hcp/data/zarr_array.h"

namespace fs = std::filesystem;

namespace hcp::data {
namespace {

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

torch::ScalarType torch_type(ZarrDtype dtype) {
  switch (dtype) {
    case ZarrDtype::kFloat64:
      return torch::kFloat64;
    case ZarrDtype::kInt32:
      return torch::kInt32;
    case ZarrDtype::kInt64:
      return torch::kInt64;
    case ZarrDtype::kUint8:
      return torch::kUInt8;
    case ZarrDtype::kFloat32:
      break;
  }
  return torch::kFloat32;
}

// The array as a tensor of its shape and element type (a copy of the decoded bytes).
torch::Tensor to_tensor(const ZarrArray& a) {
  void* data = const_cast<std::uint8_t*>(a.bytes.data());
  return torch::from_blob(data, a.meta.shape,
                          torch::TensorOptions().dtype(torch_type(a.meta.dtype)))
      .clone();
}

void require_shape(const ZarrArray& a, const fs::path& dir, std::vector<std::int64_t> rest) {
  std::vector<std::int64_t> want{a.meta.shape[0]};
  want.insert(want.end(), rest.begin(), rest.end());
  if (a.meta.shape != want) {
    throw Error(dir.string() + ": shape " + shape_text(a.meta.shape) + ", expected " +
                shape_text(want));
  }
}

// meta/episode_ends as int64 values; refuses any shape but [E] with E >= 1.
std::vector<std::int64_t> read_dp_episode_ends(const fs::path& ends_dir) {
  const ZarrArray ends_array = read_zarr_array(ends_dir);
  if (ends_array.meta.shape.size() != 1 || ends_array.meta.shape[0] < 1) {
    throw Error(ends_dir.string() + ": shape " + shape_text(ends_array.meta.shape) +
                ", expected [E] with E >= 1");
  }
  const torch::Tensor ends_t = to_tensor(ends_array).to(torch::kInt64);
  const std::int64_t num_episodes = ends_t.size(0);
  return std::vector<std::int64_t>(ends_t.data_ptr<std::int64_t>(),
                                   ends_t.data_ptr<std::int64_t>() + num_episodes);
}

// The arrays of data/ by name and their common length N (rows).
struct DpDataArrays {
  std::map<std::string, ZarrArray> arrays;
  std::int64_t n = -1;
};

// Every array of data/ (img only with options.images), all of the same length N; refuses a
// buffer without data/action and data/state.
DpDataArrays read_dp_data_arrays(const fs::path& dir, const DpZarrImportOptions& options) {
  const std::vector<std::string> names = zarr_group_arrays(dir / "data");
  DpDataArrays data;
  std::int64_t& n = data.n;
  std::string n_from;
  for (const std::string& name : names) {
    if (name == "img" && !options.images) continue;
    const fs::path path = dir / "data" / name;
    ZarrArray a = read_zarr_array(path);
    if (a.meta.shape.size() < 2) {
      throw Error(path.string() + ": shape " + shape_text(a.meta.shape) +
                  ", expected [N, ...] with at least 2 dimensions");
    }
    if (n >= 0 && a.meta.shape[0] != n) {
      throw Error(path.string() + ": " + std::to_string(a.meta.shape[0]) + " rows, but " + n_from +
                  " has " + std::to_string(n));
    }
    n = a.meta.shape[0];
    n_from = "data/" + name;
    data.arrays.emplace(name, std::move(a));
  }
  for (const char* required : {"action", "state"}) {
    if (!data.arrays.count(required)) {
      throw Error((dir / "data" / required).string() +
                  ": missing (a Push-T ReplayBuffer has "
                  "data/action and data/state)");
    }
  }
  return data;
}

// Refuses episode ends that do not increase or whose last is not the arrays' length n.
void check_dp_episode_ends(const fs::path& ends_dir, const std::vector<std::int64_t>& ends,
                           std::int64_t n) {
  const std::int64_t num_episodes = static_cast<std::int64_t>(ends.size());
  std::int64_t previous = 0;
  for (std::int64_t e = 0; e < num_episodes; ++e) {
    if (ends[e] <= previous) {
      throw Error(ends_dir.string() + ": episode_ends[" + std::to_string(e) +
                  "] = " + std::to_string(ends[e]) + " is not above the previous end " +
                  std::to_string(previous) + " (ends must increase)");
    }
    previous = ends[e];
  }
  if (previous != n) {
    throw Error(ends_dir.string() + ": the last episode ends at " + std::to_string(previous) +
                ", but the arrays have " + std::to_string(n) + " rows");
  }
}

// Adds the observations of the arrays other than action and state to `obs`: keypoints (with the
// agent's position), image and agent_pos, or any other array as float32 [N, D].
void add_dp_observations(const fs::path& dir, const std::map<std::string, ZarrArray>& arrays,
                         std::int64_t n, const torch::Tensor& agent,
                         std::map<std::string, torch::Tensor>& obs) {
  for (auto& [name, a] : arrays) {
    const fs::path path = dir / "data" / name;
    if (name == "action" || name == "state") continue;
    if (name == "keypoint") {
      require_shape(a, path, {9, 2});
      obs["keypoints"] = torch::cat(
          {to_tensor(a).to(torch::kFloat32).reshape({n, 18}), agent.to(torch::kFloat32)}, 1);
    } else if (name == "img") {
      if (a.meta.shape.size() != 4 || a.meta.shape[3] != 3) {
        throw Error(path.string() + ": shape " + shape_text(a.meta.shape) +
                    ", expected [N, H, W, 3]");
      }
      const torch::Tensor img = to_tensor(a).to(torch::kFloat32);
      const double lo = img.min().item<double>(), hi = img.max().item<double>();
      if (!(lo >= 0.0 && hi <= 255.0)) {
        throw Error(path.string() + ": values in [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "], expected RGB in 0..255");
      }
      obs["image"] = img.round().to(torch::kUInt8);
      obs["agent_pos"] = agent.to(torch::kFloat32);
    } else {
      obs[name] = to_tensor(a).to(torch::kFloat32).reshape({n, -1});
    }
  }
}

// The rows of every episode, cut at the episode ends.
std::vector<Episode> split_dp_episodes(const torch::Tensor& actions,
                                       const std::map<std::string, torch::Tensor>& obs,
                                       const std::vector<std::int64_t>& ends) {
  const std::int64_t num_episodes = static_cast<std::int64_t>(ends.size());
  std::vector<Episode> episodes;
  episodes.reserve(static_cast<std::size_t>(num_episodes));
  std::int64_t start = 0;
  for (std::int64_t e = 0; e < num_episodes; ++e) {
    Episode episode;
    episode.actions = actions.slice(0, start, ends[e]).contiguous();
    for (const auto& [key, t] : obs) episode.obs[key] = t.slice(0, start, ends[e]).contiguous();
    episode.attrs["source_episode"] = std::to_string(e);
    episodes.push_back(std::move(episode));
    start = ends[e];
  }
  return episodes;
}

// The dataset's metadata: env pusht, and env_args saying where the data came from and what the
// arrays hold.
DatasetMeta dp_dataset_meta(const fs::path& dir, const std::map<std::string, torch::Tensor>& obs,
                            std::int64_t num_episodes) {
  nlohmann::json described = nlohmann::json::object();
  described["state"] = {"agent_x", "agent_y",         "block_x",
                        "block_y", "cos_block_angle", "sin_block_angle"};
  if (obs.count("keypoints"))
    described["keypoints"] = "9 block keypoints (x, y), then agent x, y (px)";
  if (obs.count("image")) {
    described["image"] = "RGB, uint8 [H, W, 3]";
    described["agent_pos"] = {"agent_x", "agent_y"};
  }
  DatasetMeta meta;
  meta.env = "pusht";
  meta.env_args = nlohmann::json{
      {"source", "diffusion_policy replay buffer (zarr)"},
      {"source_dir", fs::absolute(dir).lexically_normal().string()},
      {"obs", described},
      {"state", "DP's data/state [agent x, y, block x, y, angle] with the angle as cos, sin"},
      {"action", "the target of the agent's PD controller (px), as DP recorded it"},
      {"episodes",
       num_episodes}}.dump();
  return meta;
}

}  // namespace

DpZarrImportResult import_dp_zarr(const fs::path& dir, const fs::path& out,
                                  const DpZarrImportOptions& options) {
  check_zarr_group(dir);
  check_zarr_group(dir / "data");
  check_zarr_group(dir / "meta");

  // meta/episode_ends: strictly increasing, > 0, the last = N.
  const fs::path ends_dir = dir / "meta" / "episode_ends";
  const std::vector<std::int64_t> ends = read_dp_episode_ends(ends_dir);
  const std::int64_t num_episodes = static_cast<std::int64_t>(ends.size());

  // Every array of data/, all of the same length N.
  DpDataArrays data = read_dp_data_arrays(dir, options);
  std::map<std::string, ZarrArray>& arrays = data.arrays;
  const std::int64_t n = data.n;
  check_dp_episode_ends(ends_dir, ends, n);

  require_shape(arrays.at("action"), dir / "data" / "action", {2});
  require_shape(arrays.at("state"), dir / "data" / "state", {5});
  const torch::Tensor actions = to_tensor(arrays.at("action")).to(torch::kFloat32);
  const torch::Tensor dp_state = to_tensor(arrays.at("state")).to(torch::kFloat64);
  const torch::Tensor agent = dp_state.slice(1, 0, 2);
  const torch::Tensor angle = dp_state.select(1, 4);
  // Our env's layout (envs/pusht/pusht_state_obs.h): the angle as (cos, sin).
  const torch::Tensor state =
      torch::cat({dp_state.slice(1, 0, 4), angle.cos().unsqueeze(1), angle.sin().unsqueeze(1)}, 1)
          .to(torch::kFloat32);

  std::map<std::string, torch::Tensor> obs;
  obs["state"] = state;
  add_dp_observations(dir, arrays, n, agent, obs);
  arrays.clear();  // the decoded bytes (the images are ~2.8 GB as float32)

  const std::vector<Episode> episodes = split_dp_episodes(actions, obs, ends);
  write_dataset(out, episodes, dp_dataset_meta(dir, obs, num_episodes));

  DpZarrImportResult result;
  result.episodes = static_cast<int>(num_episodes);
  result.steps = n;
  result.images = obs.count("image") > 0;
  return result;
}

}  // namespace hcp::data
