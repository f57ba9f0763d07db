#include "hcp/switching/gaussian_mixture.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>
#include <utility>

#include "hcp/core/error.h"

namespace hcp::switching {
namespace {

constexpr double kLog2Pi = 1.83787706640934548356;  // ln(2 pi)

void require_finite(const std::vector<double>& x) {
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      std::ostringstream out;
      out << "gaussian mixture: sample " << i << " is not finite (" << x[i] << ")";
      throw hcp::Error(out.str());
    }
  }
}

void require_valid(const GmmSettings& s) {
  if (s.max_iterations < 0 || s.kmeans_iterations < 0 || !(s.tolerance >= 0.0) ||
      !std::isfinite(s.tolerance) || !(s.variance_floor_ratio >= 0.0) ||
      !std::isfinite(s.variance_floor_ratio) || !(s.variance_floor_absolute > 0.0) ||
      !std::isfinite(s.variance_floor_absolute)) {
    throw hcp::Error(
        "gaussian mixture: invalid settings (need max_iterations >= 0, kmeans_iterations >= 0, "
        "tolerance >= 0, variance_floor_ratio >= 0, variance_floor_absolute > 0)");
  }
}

double mean_of(const std::vector<double>& x) {
  if (x.empty()) return 0.0;
  double sum = 0.0;
  for (double v : x) sum += v;
  return sum / static_cast<double>(x.size());
}

// Maximum-likelihood variance (/n), two-pass.
double ml_variance(const std::vector<double>& x, double mean) {
  if (x.empty()) return 0.0;
  double sum = 0.0;
  for (double v : x) sum += (v - mean) * (v - mean);
  return sum / static_cast<double>(x.size());
}

double log_normal(double x, double mean, double variance) {
  const double d = x - mean;
  return -0.5 * (kLog2Pi + std::log(variance) + d * d / variance);
}

double bic_of(double log_likelihood, int k, std::size_t n) {
  if (n == 0) return 0.0;
  return -2.0 * log_likelihood + static_cast<double>(3 * k - 1) * std::log(static_cast<double>(n));
}

// Linear interpolation between order statistics of ascending `sorted` (numpy's default).
double sorted_quantile(const std::vector<double>& sorted, double q) {
  const double position = q * static_cast<double>(sorted.size() - 1);
  const auto lower = static_cast<std::size_t>(std::floor(position));
  const std::size_t upper = std::min(lower + 1, sorted.size() - 1);
  return sorted[lower] + (position - static_cast<double>(lower)) * (sorted[upper] - sorted[lower]);
}

// E-step: fills resp (n x k, row-major) and returns the log-likelihood.
double expectation(const std::vector<double>& x, const GaussianMixture& m,
                   std::vector<double>& resp) {
  const std::size_t k = m.means.size();
  std::vector<double> log_w(k);
  std::vector<double> log_p(k);
  for (std::size_t j = 0; j < k; ++j) {
    log_w[j] = m.weights[j] > 0.0 ? std::log(m.weights[j]) : 0.0;
  }
  double log_likelihood = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    double top = -std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < k; ++j) {
      if (m.weights[j] <= 0.0) continue;  // a dead component takes no responsibility
      log_p[j] = log_w[j] + log_normal(x[i], m.means[j], m.variances[j]);
      top = std::max(top, log_p[j]);
    }
    double sum = 0.0;
    for (std::size_t j = 0; j < k; ++j) {
      if (m.weights[j] <= 0.0) continue;
      sum += std::exp(log_p[j] - top);
    }
    for (std::size_t j = 0; j < k; ++j) {
      resp[i * k + j] = m.weights[j] > 0.0 ? std::exp(log_p[j] - top) / sum : 0.0;
    }
    log_likelihood += top + std::log(sum);
  }
  return log_likelihood;
}

// M-step. A component with no responsibility keeps its mean and variance at weight 0.
void maximization(const std::vector<double>& x, const std::vector<double>& resp, double floor,
                  GaussianMixture& m) {
  const std::size_t k = m.means.size();
  const auto n = static_cast<double>(x.size());
  for (std::size_t j = 0; j < k; ++j) {
    double nk = 0.0;
    double sx = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      nk += resp[i * k + j];
      sx += resp[i * k + j] * x[i];
    }
    if (!(nk > 0.0)) {
      m.weights[j] = 0.0;
      continue;
    }
    const double mean = sx / nk;
    double sv = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double d = x[i] - mean;
      sv += resp[i * k + j] * d * d;
    }
    m.weights[j] = nk / n;
    m.means[j] = mean;
    m.variances[j] = std::max(sv / nk, floor);
  }
}

void sort_by_mean(GaussianMixture& m) {
  std::vector<std::size_t> order(m.means.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return m.means[a] < m.means[b]; });
  GaussianMixture sorted = m;
  for (std::size_t j = 0; j < order.size(); ++j) {
    sorted.weights[j] = m.weights[order[j]];
    sorted.means[j] = m.means[order[j]];
    sorted.variances[j] = m.variances[order[j]];
  }
  m = sorted;
}

// Quantile means refined by 1-D Lloyd iterations (nearest mean, ties to the lower index).
std::vector<double> initial_means(const std::vector<double>& x, int k, int kmeans_iterations) {
  std::vector<double> sorted = x;
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> means(static_cast<std::size_t>(k));
  for (int j = 0; j < k; ++j) {
    means[static_cast<std::size_t>(j)] =
        sorted_quantile(sorted, (static_cast<double>(j) + 0.5) / static_cast<double>(k));
  }
  if (k == 1) return means;
  std::vector<double> sum(means.size());
  std::vector<std::size_t> count(means.size());
  for (int it = 0; it < kmeans_iterations; ++it) {
    std::fill(sum.begin(), sum.end(), 0.0);
    std::fill(count.begin(), count.end(), std::size_t{0});
    for (double v : sorted) {
      std::size_t best = 0;
      for (std::size_t j = 1; j < means.size(); ++j) {
        if (std::abs(v - means[j]) < std::abs(v - means[best])) best = j;
      }
      sum[best] += v;
      ++count[best];
    }
    bool changed = false;
    for (std::size_t j = 0; j < means.size(); ++j) {
      if (count[j] == 0) continue;  // an empty cluster keeps its mean
      const double updated = sum[j] / static_cast<double>(count[j]);
      if (updated != means[j]) changed = true;
      means[j] = updated;
    }
    if (!changed) break;
  }
  return means;
}

GaussianMixture single_component(const std::vector<double>& x, double floor) {
  GaussianMixture m;
  const double mean = mean_of(x);
  m.weights = {1.0};
  m.means = {mean};
  m.variances = {std::max(ml_variance(x, mean), floor)};
  for (double v : x) m.log_likelihood += log_normal(v, mean, m.variances[0]);
  m.bic = bic_of(m.log_likelihood, 1, x.size());
  m.iterations = 0;
  m.converged = true;
  return m;
}

std::size_t distinct_values(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  return static_cast<std::size_t>(std::unique(x.begin(), x.end()) - x.begin());
}

}  // namespace

GaussianMixture fit_gaussian_mixture(const std::vector<double>& x, int k,
                                     const GmmSettings& settings) {
  require_valid(settings);
  if (k < 1) throw hcp::Error("gaussian mixture: k = " + std::to_string(k) + ", need k >= 1");
  require_finite(x);

  const double mean = mean_of(x);
  const double variance = ml_variance(x, mean);
  const double floor = settings.variance_floor_ratio * variance + settings.variance_floor_absolute;
  // Degenerate: nothing to separate. Also k = 1, whose ML fit is closed-form.
  if (x.size() < 2 || variance <= 0.0 || k == 1) return single_component(x, floor);

  GaussianMixture m;
  m.means = initial_means(x, k, settings.kmeans_iterations);
  m.weights.assign(static_cast<std::size_t>(k), 1.0 / static_cast<double>(k));
  m.variances.assign(static_cast<std::size_t>(k),
                     std::max(variance / static_cast<double>(k), floor));

  std::vector<double> resp(x.size() * static_cast<std::size_t>(k));
  double log_likelihood = expectation(x, m, resp);
  for (int it = 1; it <= settings.max_iterations; ++it) {
    maximization(x, resp, floor, m);
    const double updated = expectation(x, m, resp);
    m.iterations = it;
    const bool done =
        std::abs(updated - log_likelihood) <= settings.tolerance * (1.0 + std::abs(updated));
    log_likelihood = updated;
    if (done) {
      m.converged = true;
      break;
    }
  }
  m.log_likelihood = log_likelihood;  // always at the returned parameters
  m.bic = bic_of(log_likelihood, k, x.size());
  sort_by_mean(m);
  return m;
}

MixtureSelection select_mixture(const std::vector<double>& x, int k_max,
                                const GmmSettings& settings) {
  if (k_max < 1) {
    throw hcp::Error("gaussian mixture: k_max = " + std::to_string(k_max) + ", need k_max >= 1");
  }
  require_valid(settings);
  require_finite(x);

  MixtureSelection selection;
  selection.bic.assign(static_cast<std::size_t>(k_max), std::numeric_limits<double>::infinity());
  selection.k = 1;
  selection.mixture = fit_gaussian_mixture(x, 1, settings);
  selection.bic[0] = selection.mixture.bic;
  if (x.size() < 2) return selection;  // fit_gaussian_mixture handles zero variance the same way

  const std::size_t distinct = distinct_values(x);
  for (int k = 2; k <= k_max; ++k) {
    if (static_cast<std::size_t>(k) > distinct) break;  // skipped: bic stays +infinity
    GaussianMixture fit = fit_gaussian_mixture(x, k, settings);
    selection.bic[static_cast<std::size_t>(k - 1)] = fit.bic;
    if (fit.bic < selection.mixture.bic) {  // strict: the smallest k wins ties
      selection.k = k;
      selection.mixture = std::move(fit);
    }
  }
  return selection;
}

double smallest_mean_gap(const GaussianMixture& mixture) {
  if (mixture.means.size() < 2) return 0.0;
  std::vector<double> means = mixture.means;
  std::sort(means.begin(), means.end());
  double gap = std::numeric_limits<double>::infinity();
  for (std::size_t j = 1; j < means.size(); ++j) gap = std::min(gap, means[j] - means[j - 1]);
  return gap;
}

}  // namespace hcp::switching
