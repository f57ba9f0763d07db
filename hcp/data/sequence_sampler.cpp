#include "hcp/data/sequence_sampler.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "hcp/core/error.h"
#include "hcp/core/seeding.h"

namespace hcp::data {

std::vector<WindowIndex> make_windows(const std::vector<std::int64_t>& lengths,
                                      const std::vector<int>& episodes, int horizon,
                                      int pad_before, int pad_after) {
  HCP_CHECK(horizon >= 1 && pad_before >= 0 && pad_after >= 0,
            "horizon " << horizon << ", pads " << pad_before << "/" << pad_after);
  std::vector<WindowIndex> windows;
  for (int e : episodes) {
    const std::int64_t n = lengths.at(static_cast<size_t>(e));
    for (std::int64_t s = -pad_before; s <= n - horizon + pad_after; ++s) {
      WindowIndex w;
      w.episode = e;
      w.buffer_start = std::max<std::int64_t>(s, 0);
      w.buffer_end = std::min<std::int64_t>(s + horizon, n);
      w.sample_start = w.buffer_start - s;
      w.sample_end = horizon - (s + horizon - w.buffer_end);
      windows.push_back(w);
    }
  }
  return windows;
}

EpisodeSplit split_episodes(int num_episodes, double val_ratio, int max_train_episodes,
                            std::uint64_t seed) {
  HCP_CHECK(num_episodes >= 0, "num_episodes " << num_episodes);
  std::vector<int> order(static_cast<size_t>(num_episodes));
  std::iota(order.begin(), order.end(), 0);
  std::vector<bool> is_val(order.size(), false);
  if (val_ratio > 0 && num_episodes > 1) {
    const int n_val = std::min(std::max(1, static_cast<int>(std::lround(num_episodes * val_ratio))),
                               num_episodes - 1);
    auto rng = make_rng(seed, "dataset.val_split");
    std::vector<int> shuffled = order;
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    for (int i = 0; i < n_val; ++i) is_val[static_cast<size_t>(shuffled[static_cast<size_t>(i)])] = true;
  }
  EpisodeSplit split;
  for (int e : order) (is_val[static_cast<size_t>(e)] ? split.val : split.train).push_back(e);
  if (max_train_episodes >= 0 && static_cast<int>(split.train.size()) > max_train_episodes) {
    auto rng = make_rng(seed, "dataset.max_train_episodes");
    std::shuffle(split.train.begin(), split.train.end(), rng);
    split.train.resize(static_cast<size_t>(max_train_episodes));
    std::sort(split.train.begin(), split.train.end());
  }
  return split;
}

SequenceSampler::SequenceSampler(const std::vector<Episode>& episodes,
                                 const std::vector<int>& episode_ids,
                                 const SequenceSettings& settings)
    : settings_(settings) {
  if (settings.horizon < 1 || settings.n_obs_steps < 1 || settings.n_action_steps < 1 ||
      settings.n_obs_steps > settings.horizon ||
      settings.n_obs_steps - 1 + settings.n_action_steps > settings.horizon) {
    throw Error("invalid sequence settings: need 1 <= To <= T and To - 1 + Ta <= T (T = " +
                std::to_string(settings.horizon) + ", To = " +
                std::to_string(settings.n_obs_steps) + ", Ta = " +
                std::to_string(settings.n_action_steps) + ")");
  }
  std::vector<int> ids = episode_ids;
  if (ids.empty()) {
    ids.resize(episodes.size());
    std::iota(ids.begin(), ids.end(), 0);
  }
  if (ids.empty()) throw Error("the sequence sampler needs at least one episode");

  // One buffer per key over the selected episodes, in `ids` order.
  std::vector<std::int64_t> lengths(episodes.size(), 0), starts(episodes.size(), 0);
  std::vector<at::Tensor> action_parts;
  std::map<std::string, std::vector<at::Tensor>> obs_parts;
  std::int64_t offset = 0;
  for (int e : ids) {
    HCP_CHECK(e >= 0 && e < static_cast<int>(episodes.size()), "episode id " << e);
    const Episode& episode = episodes[static_cast<size_t>(e)];
    lengths[static_cast<size_t>(e)] = episode.length();
    starts[static_cast<size_t>(e)] = offset;
    offset += episode.length();
    action_parts.push_back(episode.actions);
    for (const auto& [key, value] : episodes[static_cast<size_t>(ids.front())].obs) {
      const auto it = episode.obs.find(key);
      if (it == episode.obs.end()) {
        throw Error("episode " + std::to_string(e) + " has no observation key '" + key + "'");
      }
      obs_parts[key].push_back(it->second);
    }
  }
  actions_ = torch::cat(action_parts, 0).contiguous();
  for (auto& [key, parts] : obs_parts) obs_[key] = torch::cat(parts, 0).contiguous();

  const int pad_before = settings.n_obs_steps - 1;
  const int pad_after = settings.n_action_steps - 1;
  windows_ = make_windows(lengths, ids, settings.horizon, pad_before, pad_after);

  // rows_[w][j] = start of episode + clamp(s + j, 0, n - 1): the edge padding of DP's sampler.
  const std::int64_t T = settings.horizon;
  rows_ = torch::empty({static_cast<std::int64_t>(windows_.size()), T}, torch::kInt64);
  auto rows = rows_.accessor<std::int64_t, 2>();
  for (size_t w = 0; w < windows_.size(); ++w) {
    const WindowIndex& win = windows_[w];
    const std::int64_t base = starts[static_cast<size_t>(win.episode)];
    for (std::int64_t j = 0; j < T; ++j) {
      const std::int64_t frame = j < win.sample_start ? win.buffer_start
                                 : j >= win.sample_end
                                     ? win.buffer_end - 1
                                     : win.buffer_start + (j - win.sample_start);
      rows[static_cast<std::int64_t>(w)][j] = base + frame;
    }
  }
}

SequenceBatch SequenceSampler::batch(const std::vector<std::int64_t>& indices) const {
  const std::int64_t B = static_cast<std::int64_t>(indices.size());
  const std::int64_t T = settings_.horizon, To = settings_.n_obs_steps;
  for (std::int64_t i : indices) {
    if (i < 0 || i >= static_cast<std::int64_t>(windows_.size())) {
      throw Error("window index " + std::to_string(i) + " out of range (" +
                  std::to_string(windows_.size()) + " windows)");
    }
  }
  const at::Tensor picked = rows_.index_select(0, torch::tensor(indices, torch::kInt64));  // [B, T]
  SequenceBatch batch;
  std::vector<std::int64_t> action_shape{B, T, actions_.size(1)};
  batch.action = actions_.index_select(0, picked.reshape({-1})).reshape(action_shape);
  const at::Tensor obs_rows = picked.slice(1, 0, To).reshape({-1});  // [B * To]
  for (const auto& [key, buffer] : obs_) {
    std::vector<std::int64_t> shape{B, To};
    for (std::int64_t d = 1; d < buffer.dim(); ++d) shape.push_back(buffer.size(d));
    batch.obs[key] = buffer.index_select(0, obs_rows).reshape(shape);
  }
  return batch;
}

SequenceSample SequenceSampler::get(std::size_t index) const {
  SequenceBatch one = batch({static_cast<std::int64_t>(index)});
  SequenceSample sample;
  sample.action = one.action[0];
  for (auto& [key, value] : one.obs) sample.obs[key] = value[0];
  return sample;
}

}  // namespace hcp::data
