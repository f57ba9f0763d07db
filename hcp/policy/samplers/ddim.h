// ddim: the teacher's N-step DDIM chain (Song et al. 2021, Eq. 12) with `eta`. NFE = N.
#pragma once

#include "hcp/core/settings_io.h"

namespace hcp::policy {

/// The keys ddim reads beside the common ones.
struct DdimOptions {
  double eta = 0.0;  ///< 0 = deterministic (the probability-flow ODE), 1 = DDPM-like noise
};

template <class V>
void visit_fields(V& v, DdimOptions& s) {
  v.field("eta", s.eta, Rule().min(0).max(1));
}

}  // namespace hcp::policy
