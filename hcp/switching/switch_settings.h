// The `switch:` section: how t_s* is selected from the teacher's reverse chain
// (docs/switch_time.md, the paper's Sec. IV-C). Torch-free.
//
// The paper gives no values for tau, eta and gamma; the defaults here are ours and are reported
// with the curves they were checked on (docs/switch_time.md, "Measured").
#pragma once

#include <cstdint>
#include <string>

#include "hcp/core/settings_io.h"

namespace hcp::switching {

struct SwitchTimeSettings {
  int samples = 256;               ///< N: chains drawn per observation
  int observations = 8;            ///< how many observations the curves are averaged over
  std::string source = "dataset";  ///< dataset: the first To steps of evenly spaced episodes;
                                   ///< env: the first observation of env resets
  std::string feature = "pc1";     ///< pc1: projection on the first principal component of the
                                   ///< final samples' flattened action chunk; element: `element`
  int element = 0;                 ///< with feature: element, the index into the flattened
                                   ///< [horizon x action_dim] chunk (step-major)
  int k_max = 4;                   ///< largest mixture tried by BIC
  int window = 3;                  ///< w: moving average of the gap over w steps (Eq. gap)
  double tau = 0.5;                ///< least smoothed inter-mode gap (normalized action units)
  double eta = 0.9;                ///< largest noise share 1 - alphas_cumprod(t)
  double gamma = 0.8;              ///< c(t) >= (1 - gamma) max c
  int grid_points = 512;           ///< KDE evaluation grid
  int fallback_prefix = 25;        ///< prefix steps used when no step meets the rule
  std::uint64_t seed = 0;          ///< noise of the chains (seed index 0; the others derive from it)
  int seeds = 3;                   ///< selections with different chain noise; the median N_s is used
};

template <class V>
void visit_fields(V& v, SwitchTimeSettings& s) {
  v.field("samples", s.samples, Rule().min(8).max(100000));
  v.field("observations", s.observations, Rule().min(1).max(10000));
  v.field("source", s.source, Rule().one_of({"dataset", "env"}));
  v.field("feature", s.feature, Rule().one_of({"pc1", "element"}));
  v.field("element", s.element, Rule().min(0));
  v.field("k_max", s.k_max, Rule().min(1).max(10));
  v.field("window", s.window, Rule().min(1).max(100));
  v.field("tau", s.tau, Rule().min(0));
  v.field("eta", s.eta, Rule().min(0).max(1));
  v.field("gamma", s.gamma, Rule().min(0).max(1));
  v.field("grid_points", s.grid_points, Rule().min(16).max(100000));
  v.field("fallback_prefix", s.fallback_prefix, Rule().min(0));
  v.field("seed", s.seed);
  v.field("seeds", s.seeds, Rule().min(1).max(100));
}

}  // namespace hcp::switching
