// One episode of a scripted expert in its env, with the actions exactly as the expert gave them
// (no clipping: the expert tests check its actions' range), for the expert tests of every task.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "hcp/task/env.h"

namespace hcp::test {

struct ExpertEpisode {
  task::StepResult last;
  std::vector<task::Observation> obs;        ///< before each step, and the final one
  std::vector<std::vector<float>> actions;  ///< as the expert gave them
};

inline ExpertEpisode run_expert_episode(task::Env& env, task::Expert& expert, std::uint64_t seed,
                                        std::optional<int> mode) {
  ExpertEpisode e;
  e.obs.push_back(env.reset(seed));
  expert.reset(seed, mode);
  do {
    e.actions.push_back(expert.act(e.obs.back()));
    e.last = env.step(e.actions.back());
    e.obs.push_back(e.last.obs);
  } while (!e.last.done);
  return e;
}

}  // namespace hcp::test
