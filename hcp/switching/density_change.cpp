#include "hcp/switching/density_change.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>

#include "hcp/core/error.h"

namespace hcp::switching {
namespace {

void require_finite(const std::vector<double>& x, const char* what) {
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      std::ostringstream out;
      out << what << ": sample " << i << " is not finite (" << x[i] << ")";
      throw hcp::Error(out.str());
    }
  }
}

}  // namespace

double scott_bandwidth(const std::vector<double>& x) {
  if (x.empty()) throw hcp::Error("scott_bandwidth: no samples");
  require_finite(x, "scott_bandwidth");
  double largest = 1.0;
  for (double v : x) largest = std::max(largest, std::abs(v));
  const double floor = 1e-12 * largest;
  const std::size_t n = x.size();
  if (n < 2) return floor;
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(n);
  double ss = 0.0;
  for (double v : x) ss += (v - mean) * (v - mean);
  const double stddev = std::sqrt(ss / static_cast<double>(n - 1));
  const double h = std::pow(static_cast<double>(n), -0.2) * stddev;
  return h > floor ? h : floor;
}

std::vector<double> evaluation_grid(const std::vector<std::vector<double>>& steps, int points) {
  if (points < 2) {
    throw hcp::Error("evaluation_grid: points = " + std::to_string(points) + ", need >= 2");
  }
  bool any = false;
  double lo = 0.0;
  double hi = 0.0;
  double widest = 0.0;
  for (const auto& step : steps) {
    if (step.empty()) continue;
    widest = std::max(widest, scott_bandwidth(step));  // also checks finiteness
    const auto [mn, mx] = std::minmax_element(step.begin(), step.end());
    lo = any ? std::min(lo, *mn) : *mn;
    hi = any ? std::max(hi, *mx) : *mx;
    any = true;
  }
  if (!any) throw hcp::Error("evaluation_grid: no samples in any step");
  const double first = lo - 3.0 * widest;
  const double last = hi + 3.0 * widest;
  std::vector<double> grid(static_cast<std::size_t>(points));
  const auto intervals = static_cast<double>(points - 1);
  for (int i = 0; i < points; ++i) {
    grid[static_cast<std::size_t>(i)] =
        first + (last - first) * (static_cast<double>(i) / intervals);
  }
  grid.back() = last;
  return grid;
}

std::vector<double> kde_on_grid(const std::vector<double>& x, const std::vector<double>& grid,
                                double bandwidth) {
  if (x.empty()) throw hcp::Error("kde_on_grid: no samples");
  require_finite(x, "kde_on_grid");
  if (!(bandwidth > 0.0) || !std::isfinite(bandwidth)) {
    std::ostringstream out;
    out << "kde_on_grid: bandwidth " << bandwidth << " is not positive and finite";
    throw hcp::Error(out.str());
  }
  std::vector<double> p(grid.size(), 0.0);
  double peak = 0.0;
  for (std::size_t g = 0; g < grid.size(); ++g) {
    double sum = 0.0;
    for (double v : x) {
      const double z = (grid[g] - v) / bandwidth;
      sum += std::exp(-0.5 * z * z);
    }
    p[g] = sum;
    peak = std::max(peak, sum);
  }
  if (peak > 0.0) {
    for (double& v : p) v /= peak;
  }
  return p;
}

double density_change(const std::vector<double>& p_prev, const std::vector<double>& p,
                      const std::vector<double>& grid) {
  if (p_prev.size() != p.size() || p.size() != grid.size()) {
    std::ostringstream out;
    out << "density_change: lengths differ (p_prev " << p_prev.size() << ", p " << p.size()
        << ", grid " << grid.size() << ")";
    throw hcp::Error(out.str());
  }
  double integral = 0.0;
  for (std::size_t i = 1; i < grid.size(); ++i) {
    const double a = std::abs(p[i - 1] - p_prev[i - 1]);
    const double b = std::abs(p[i] - p_prev[i]);
    integral += 0.5 * (a + b) * (grid[i] - grid[i - 1]);
  }
  return integral;
}

}  // namespace hcp::switching
