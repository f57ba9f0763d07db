#include "hcp/eval/diversity.h"

#include <cmath>
#include <string>

#include "hcp/core/error.h"

namespace hcp::eval {

ModeDiversity mode_diversity(const std::vector<int>& modes, int num_modes) {
  if (num_modes < 1) throw Error("diversity: num_modes must be at least 1, got " + std::to_string(num_modes));
  ModeDiversity d;
  d.num_modes = num_modes;
  d.histogram.assign(static_cast<size_t>(num_modes), 0);
  for (int m : modes) {
    if (m == -1) {
      ++d.unlabelled;
      continue;
    }
    if (m < -1 || m >= num_modes) {
      throw Error("diversity: mode " + std::to_string(m) + " is outside -1.." +
                  std::to_string(num_modes - 1));
    }
    ++d.histogram[static_cast<size_t>(m)];
    ++d.episodes;
  }
  double nats = 0.0;
  for (int count : d.histogram) {
    if (count == 0) continue;
    ++d.distinct_modes;
    const double p = static_cast<double>(count) / d.episodes;
    nats -= p * std::log(p);
  }
  d.entropy_bits = nats / std::log(2.0);
  // D3IL (simulation/avoiding_sim.py) divides the natural-log entropy by ln 24; one mode: 0.
  d.entropy_d3il = num_modes > 1 ? nats / std::log(static_cast<double>(num_modes)) : 0.0;
  return d;
}

}  // namespace hcp::eval
