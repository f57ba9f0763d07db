// What one evaluation episode leaves behind (named fields, not positional vectors), and the whole
// run.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hcp/task/env.h"

namespace hcp::eval {

struct EpisodeRecord {
  int index = 0;           ///< 0..episodes-1
  std::uint64_t seed = 0;  ///< the env's reset seed
  bool success = false;
  bool timed_out = false;   ///< ended by the step limit, not by the env
  int steps = 0;            ///< env steps taken
  double reward = 0.0;      ///< sum over the episode
  double max_reward = 0.0;  ///< the largest step reward (0 before the first step)
  int policy_calls = 0;     ///< action sequences generated
  int nfe = 0;              ///< network evaluations over the episode
  task::ModeLabel mode;     ///< from the task's labeller (mode -1 without one)
  task::Path2 trace;        ///< the env's trace at the end (e.g. the end-effector path)
  std::vector<task::Observation> observations;  ///< before each step, and the final one
  std::vector<std::vector<float>> actions;      ///< executed, one per step
  std::vector<double> call_latency_ms;  ///< wall time of each batched policy call it took part in
  std::map<std::string, double> last_info;  ///< the env's info of the last step
  std::vector<task::Image> frames;          ///< env.render() after reset and each step (video only)
  double wall_s = 0.0;                      ///< from reset to done
};

struct RolloutResult {
  std::vector<EpisodeRecord> episodes;  ///< in index order
  std::vector<double> call_latency_ms;  ///< every batched policy call of the run
  std::vector<int> call_batch;          ///< batch size of each of those calls
  bool scored = false;                  ///< the env's reward is a score (Env::reward_is_score)
  double wall_s = 0.0;                  ///< the whole evaluation
};

}  // namespace hcp::eval
