// Training windows over demonstrations, with Diffusion Policy's SequenceSampler semantics.
//
// A window is `horizon` (T) consecutive steps of one episode. Windows may start up to
// pad_before = To - 1 steps before the episode and end up to pad_after = Ta - 1 steps after it;
// out-of-episode steps repeat the first / last frame (edge padding). For window start s
// (-pad_before <= s <= n - T + pad_after), step j reads frame clamp(s + j, 0, n - 1).
// Each sample yields the first To steps of every observation key and all T actions:
//   obs[key] [To, D...]    action [T, Da]       (batched: [B, To, D...], [B, T, Da])
// The executed actions of a prediction are action[To-1 : To-1+Ta] (docs/teacher.md, "Sampling").
#pragma once

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hcp/data/episode.h"

namespace hcp::data {

struct SequenceSettings {
  int horizon = 16;         ///< T: steps per action trajectory
  int n_obs_steps = 2;      ///< To: observation steps fed to the policy
  int n_action_steps = 8;   ///< Ta: executed steps; pad_after = Ta - 1
};

/// One window in DP's index form, relative to its episode: frames [buffer_start, buffer_end)
/// fill sample positions [sample_start, sample_end); the rest repeat the edge frames.
struct WindowIndex {
  int episode = 0;
  std::int64_t buffer_start = 0, buffer_end = 0;
  std::int64_t sample_start = 0, sample_end = 0;
};

/// Every window of the given episodes, in episode order then start order (DP's create_indices).
std::vector<WindowIndex> make_windows(const std::vector<std::int64_t>& lengths,
                                      const std::vector<int>& episodes, int horizon,
                                      int pad_before, int pad_after);

/// Train / validation split by episode.
struct EpisodeSplit {
  std::vector<int> train;  ///< sorted episode indices
  std::vector<int> val;    ///< sorted episode indices
};

/// DP's rule: n_val = min(max(1, round(n * val_ratio)), n - 1) random episodes (none when
/// val_ratio <= 0); then at most max_train_episodes (< 0: no limit) random training episodes.
/// Deterministic in `seed` (our own RNG, so the chosen episodes differ from DP's numpy ones).
EpisodeSplit split_episodes(int num_episodes, double val_ratio, int max_train_episodes,
                            std::uint64_t seed);

struct SequenceSample {
  std::map<std::string, at::Tensor> obs;  ///< [To, D...] per key (same dtype as the data)
  at::Tensor action;                      ///< [T, Da] float32
};

struct SequenceBatch {
  std::map<std::string, at::Tensor> obs;  ///< [B, To, D...] per key
  at::Tensor action;                      ///< [B, T, Da] float32
};

class SequenceSampler {
 public:
  /// Windows over `episode_ids` of `episodes` (all episodes when empty). Data is copied into
  /// one buffer per key so that batches are single gathers.
  SequenceSampler(const std::vector<Episode>& episodes, const std::vector<int>& episode_ids,
                  const SequenceSettings& settings);

  std::size_t size() const { return windows_.size(); }
  const std::vector<WindowIndex>& windows() const { return windows_; }
  const SequenceSettings& settings() const { return settings_; }

  SequenceSample get(std::size_t index) const;
  SequenceBatch batch(const std::vector<std::int64_t>& indices) const;

  /// Absolute buffer rows [size(), T] read by every window (edge padding already applied).
  const at::Tensor& rows() const { return rows_; }

 private:
  SequenceSettings settings_;
  std::vector<WindowIndex> windows_;
  at::Tensor rows_;                          ///< [W, T] int64 into the buffers
  at::Tensor actions_;                       ///< [N, Da]
  std::map<std::string, at::Tensor> obs_;    ///< [N, D...]
};

}  // namespace hcp::data
