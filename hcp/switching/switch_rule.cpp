#include "hcp/switching/switch_rule.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "hcp/core/error.h"
#include "hcp/switching/density_change.h"

namespace hcp::switching {

std::vector<double> moving_average(const std::vector<double>& v, int w) {
  if (w < 1) throw hcp::Error("moving_average: window = " + std::to_string(w) + ", need >= 1");
  const auto window = static_cast<std::size_t>(w);
  std::vector<double> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::size_t first = i + 1 >= window ? i + 1 - window : 0;
    double sum = 0.0;
    for (std::size_t j = first; j <= i; ++j) sum += v[j];  // summed afresh: no drift, exact w = 1
    out[i] = sum / static_cast<double>(i - first + 1);
  }
  return out;
}

SwitchDecision apply_switch_rule(const SwitchCurves& curves, const SwitchRule& rule) {
  const std::size_t n = curves.t.size();
  if (curves.gap_smoothed.size() != n || curves.noise_share.size() != n ||
      curves.change.size() != n) {
    throw hcp::Error(
        "apply_switch_rule: the curves t, gap_smoothed, noise_share and change differ in length");
  }
  if (!(rule.gamma >= 0.0 && rule.gamma <= 1.0)) {
    std::ostringstream out;
    out << "apply_switch_rule: gamma = " << rule.gamma << ", need 0 <= gamma <= 1";
    throw hcp::Error(out.str());
  }
  SwitchDecision decision;
  if (n == 0) {
    decision.reason = "no steps";
    return decision;
  }
  const double max_change = *std::max_element(curves.change.begin(), curves.change.end());
  const double change_threshold = (1.0 - rule.gamma) * max_change;

  bool any_a = false, any_b = false, any_c = false;
  bool any_ab = false, any_ac = false, any_bc = false;
  for (std::size_t i = 0; i < n; ++i) {
    const bool a = curves.gap_smoothed[i] >= rule.tau;
    const bool b = curves.noise_share[i] <= rule.eta;
    const bool c = curves.change[i] >= change_threshold;
    if (a && b && c) {
      decision.found = true;
      decision.index = i;
      decision.t = curves.t[i];
      std::ostringstream out;
      out << "t = " << curves.t[i] << ": gap " << curves.gap_smoothed[i] << " >= " << rule.tau
          << ", 1 - alphas_cumprod " << curves.noise_share[i] << " <= " << rule.eta << ", c "
          << curves.change[i] << " >= " << change_threshold << " = (1 - " << rule.gamma
          << ") * max c";
      decision.reason = out.str();
      return decision;
    }
    any_a |= a;
    any_b |= b;
    any_c |= c;
    any_ab |= a && b;
    any_ac |= a && c;
    any_bc |= b && c;
  }

  std::ostringstream gap_s, noise_s, change_s;
  gap_s << "gap >= " << rule.tau;
  noise_s << "1 - alphas_cumprod <= " << rule.eta;
  change_s << "c >= " << change_threshold << " = (1 - " << rule.gamma << ") * max c";
  std::vector<std::string> missing;
  if (!any_a) missing.push_back("no step has " + gap_s.str());
  if (!any_b) missing.push_back("no step has " + noise_s.str());
  if (!any_c) missing.push_back("no step has " + change_s.str());
  if (missing.empty()) {
    if (!any_ab) missing.push_back("no step has " + gap_s.str() + " while " + noise_s.str());
    if (!any_ac) missing.push_back("no step has " + gap_s.str() + " while " + change_s.str());
    if (!any_bc) missing.push_back("no step has " + noise_s.str() + " while " + change_s.str());
  }
  if (missing.empty()) {
    missing.push_back("no step has " + gap_s.str() + ", " + noise_s.str() + " and " +
                      change_s.str() + " together");
  }
  std::string reason;
  for (std::size_t i = 0; i < missing.size(); ++i) reason += (i ? "; " : "") + missing[i];
  decision.reason = reason;
  return decision;
}

SwitchCurves switch_curves(const std::vector<std::vector<double>>& features_per_step,
                           const std::vector<int>& t,
                           const std::vector<double>& alphas_cumprod_at_t, int k_max, int window,
                           int grid_points, const GmmSettings& settings) {
  const std::size_t n = features_per_step.size();
  if (t.size() != n || alphas_cumprod_at_t.size() != n) {
    std::ostringstream out;
    out << "switch_curves: " << n << " steps of features, " << t.size() << " timesteps, "
        << alphas_cumprod_at_t.size() << " alphas_cumprod";
    throw hcp::Error(out.str());
  }
  if (k_max < 1)
    throw hcp::Error("switch_curves: k_max = " + std::to_string(k_max) + ", need >= 1");
  if (window < 1)
    throw hcp::Error("switch_curves: window = " + std::to_string(window) + ", need >= 1");
  if (grid_points < 2) {
    throw hcp::Error("switch_curves: grid_points = " + std::to_string(grid_points) + ", need >= 2");
  }
  for (std::size_t s = 0; s < n; ++s) {
    if (features_per_step[s].empty()) {
      throw hcp::Error("switch_curves: step " + std::to_string(s) +
                       " (t = " + std::to_string(t[s]) + ") has no samples");
    }
    if (s > 0 && !(t[s] < t[s - 1])) {
      throw hcp::Error(
          "switch_curves: the timesteps must be strictly descending (sampling order); t[" +
          std::to_string(s - 1) + "] = " + std::to_string(t[s - 1]) + ", t[" + std::to_string(s) +
          "] = " + std::to_string(t[s]));
    }
    const double ac = alphas_cumprod_at_t[s];
    if (!(ac >= 0.0 && ac <= 1.0)) {
      std::ostringstream out;
      out << "switch_curves: alphas_cumprod at t = " << t[s] << " is " << ac << ", need [0, 1]";
      throw hcp::Error(out.str());
    }
  }

  SwitchCurves curves;
  curves.t = t;
  curves.k.resize(n);
  curves.gap.resize(n);
  curves.noise_share.resize(n);
  curves.change.assign(n, 0.0);
  if (n == 0) return curves;

  for (std::size_t s = 0; s < n; ++s) {
    const MixtureSelection selection = select_mixture(features_per_step[s], k_max, settings);
    curves.k[s] = selection.k;
    curves.gap[s] = smallest_mean_gap(selection.mixture);
    curves.noise_share[s] = 1.0 - alphas_cumprod_at_t[s];
  }
  curves.gap_smoothed = moving_average(curves.gap, window);

  const std::vector<double> grid = evaluation_grid(features_per_step, grid_points);
  const double spacing = (grid.back() - grid.front()) / static_cast<double>(grid.size() - 1);
  std::vector<double> previous;
  for (std::size_t s = 0; s < n; ++s) {
    const double h = std::max(scott_bandwidth(features_per_step[s]), spacing);
    std::vector<double> p = kde_on_grid(features_per_step[s], grid, h);
    if (s > 0) curves.change[s] = density_change(previous, p, grid);
    previous.swap(p);
  }
  return curves;
}

}  // namespace hcp::switching
