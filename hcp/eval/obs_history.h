// The observation history a policy conditions on: the last To observations of one env, oldest
// first. At the start of an episode the first observation fills every slot (DP's
// MultiStepWrapper does the same), so the first decision already sees To "steps".
#pragma once

#include <cstddef>
#include <deque>
#include <stdexcept>

#include "hcp/task/env.h"

namespace hcp::eval {

class ObsHistory {
 public:
  explicit ObsHistory(int n_obs_steps = 1) : n_(n_obs_steps < 1 ? 1 : n_obs_steps) {}

  /// Starts an episode: every slot holds `first`.
  void reset(const task::Observation& first) {
    steps_.assign(static_cast<std::size_t>(n_), first);
  }
  /// Appends the newest observation and drops the oldest.
  void push(const task::Observation& obs) {
    steps_.push_back(obs);
    steps_.pop_front();
  }
  /// k = 0 is the oldest, size() - 1 the newest.
  const task::Observation& at(std::size_t k) const { return steps_.at(k); }
  std::size_t size() const { return steps_.size(); }

 private:
  int n_;
  std::deque<task::Observation> steps_;
};

}  // namespace hcp::eval
