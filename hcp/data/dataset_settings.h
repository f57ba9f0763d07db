// The `dataset:` section: which demonstrations a policy trains on and how they are split.
#pragma once

#include <string>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp::data {

struct DatasetSettings {
  std::string path;                   ///< HDF5 dataset (robomimic layout); required for training
  std::vector<std::string> obs_keys;  ///< observation keys the policy sees; empty = all
  double val_ratio = 0.0;             ///< share of episodes held out for validation (DP's rule)
  int max_train_episodes = -1;        ///< at most this many training episodes; -1 = all
};

template <class V>
void visit_fields(V& v, DatasetSettings& s) {
  v.field("path", s.path);
  v.field("obs_keys", s.obs_keys);
  v.field("val_ratio", s.val_ratio, Rule().min(0).max(0.99));
  v.field("max_train_episodes", s.max_train_episodes, Rule().min(-1));
}

}  // namespace hcp::data
