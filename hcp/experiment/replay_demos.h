// Open-loop replay of a dataset's demonstrations in its env (`hcp replay`): each episode's actions
// are applied from the state of its first observation, and each episode is reported with how it
// ended, the mode of the replayed path and the mode of the recorded one. The env settings are those
// stored by `hcp collect` (env_args.settings), else the env's defaults; overrides apply on top.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "hcp/eval/diversity.h"
#include "hcp/task/env.h"

namespace hcp::experiment {

/// The env a replay runs in, known before the first episode.
struct ReplayStart {
  std::size_t episodes = 0;      ///< episodes in the dataset
  std::string env_type;          ///< env.type, e.g. "avoiding"
  bool stored_settings = false;  ///< env settings from the dataset's env_args, else the defaults
};

/// How the replay of one episode ended.
enum class ReplayOutcome { kSuccess, kCollision, kStepLimit, kActionsRanOut };

/// One replayed episode.
struct ReplayedEpisode {
  std::string name;           ///< the demo group, e.g. "demo_3"
  std::string source_file;    ///< its attribute source_file; empty when it has none
  std::int64_t rows = 0;      ///< recorded steps n
  std::int64_t replayed = 0;  ///< actions applied until the env ended the episode (at most n)
  ReplayOutcome outcome = ReplayOutcome::kActionsRanOut;
  task::ModeLabel label;   ///< the mode of the replayed path
  int recorded_mode = -1;  ///< the mode of the recorded observations
};

/// What to replay. The callbacks let a caller report each line as it happens.
struct ReplayRequest {
  std::filesystem::path dataset;       ///< HDF5 dataset (hcp collect, hcp import)
  std::vector<std::string> overrides;  ///< env settings as key.path=value; "env." is optional
  bool draw_figure = false;            ///< render the replayed paths into ReplayResult::figure
  std::function<void(const ReplayStart&)> on_start;        ///< optional: before the first episode
  std::function<void(const ReplayedEpisode&)> on_episode;  ///< optional: after each episode
};

/// One error the env compares replayed and recorded states by (Env::state_error), after `steps`
/// actions, over the episodes long enough for it.
struct ReplayStateError {
  int steps = 0;     ///< actions applied (1, 10, 50)
  std::string name;  ///< e.g. block_position_px
  int episodes = 0;
  double median = 0.0, p90 = 0.0;
};

/// A fact of the recorded states (Env::state_info), per episode at its last row and at its
/// maximum, over all episodes.
struct RecordedStateInfo {
  std::string name;           ///< e.g. coverage, reward
  double final_median = 0.0;  ///< median over episodes of the value at the last recorded row
  double max_mean = 0.0;      ///< mean over episodes of the episode's maximum (reward: DP's score)
  int max_at_least_one = 0;   ///< episodes whose maximum reaches 1 (reward: the success threshold)
};

/// The totals of a replay.
struct ReplayResult {
  int episodes = 0;  ///< episodes replayed (all of the dataset's)
  int successes = 0;
  int collisions = 0;
  int step_limits = 0;        ///< ended by the env's step limit
  int actions_ran_out = 0;    ///< the recorded actions ended before the env ended the episode
  int same_mode = 0;          ///< episodes whose replayed mode is the recorded one
  std::size_t lag_steps = 0;  ///< steps with an info "lag" (where the env reports it)
  double lag_mean = 0.0, lag_p95 = 0.0;  ///< controller lag |des - c| over those steps (m)
  eval::ModeDiversity diversity;         ///< of the successes' modes
  /// Replayed against recorded states after 1, 10 and 50 actions (envs with state_error).
  std::vector<ReplayStateError> state_errors;
  /// The recorded states' own facts (envs with state_info), e.g. Push-T's coverage and score.
  std::vector<RecordedStateInfo> recorded_info;
  /// When draw_figure: the replayed paths, 768 px, successes in their mode's colour, others grey.
  task::Image figure;
};

/// Replays every episode of request.dataset in order. Throws hcp::Error for a dataset that names
/// no env (and as DatasetFile::open, the env settings and the env do), UsageError for a
/// malformed override.
ReplayResult replay_demonstrations(const ReplayRequest& request);

}  // namespace hcp::experiment
