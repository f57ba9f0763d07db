// Diversity of the behaviour of successful rollouts (docs/evaluation.md): how the episodes spread
// over the env's solution families (modes).
#pragma once

#include <vector>

namespace hcp::eval {

struct ModeDiversity {
  int num_modes = 0;           ///< the env's number of modes (Avoiding: 24)
  int episodes = 0;            ///< labelled episodes counted (mode >= 0)
  int unlabelled = 0;          ///< episodes given with mode -1, not counted anywhere else
  int distinct_modes = 0;      ///< modes with at least one episode
  double entropy_bits = 0.0;   ///< Shannon entropy of the mode distribution, log2 (<= log2 num_modes)
  double entropy_d3il = 0.0;   ///< the same with ln, divided by ln(num_modes) (D3IL's figure, in [0, 1])
  std::vector<int> histogram;  ///< episodes per mode, num_modes entries
};

/// `modes`: the mode of each successful rollout, in 0..num_modes-1 or -1 (no mode). Throws
/// hcp::Error for num_modes < 1 or a mode outside -1..num_modes-1. With no labelled episode
/// both entropies are 0.
ModeDiversity mode_diversity(const std::vector<int>& modes, int num_modes);

}  // namespace hcp::eval
