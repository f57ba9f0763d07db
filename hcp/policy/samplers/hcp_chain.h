// hcp_chain: hcp, then for each chain time tau a CTM gamma re-noising and another jump (Kim et
// al. 2024, Alg. 2). NFE = N_s + 1 + m.
#pragma once

#include <cstdint>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp::policy {

/// The keys hcp_chain reads beside the common ones.
struct HcpChainOptions {
  std::vector<std::int64_t> chain_times;  ///< grid timesteps below t_s, descending
  double gamma =
      1.0;  ///< share of fresh noise per re-noising (1 = CM multistep, 0 = deterministic)
};

template <class V>
void visit_fields(V& v, HcpChainOptions& s) {
  v.field("chain_times", s.chain_times);
  v.field("gamma", s.gamma, Rule().min(0).max(1));
}

}  // namespace hcp::policy
