#include "hcp/switching/principal_component.h"

#include <cmath>
#include <sstream>
#include <string>
#include <utility>

#include "hcp/core/error.h"

namespace hcp::switching {
namespace {

constexpr int kMaxPowerIterations = 5000;
constexpr double kPowerTolerance = 1e-13;  // on the change of the unit vector (2-norm)

double norm_of(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}

template <typename T>
double project_impl(const Projection& projection, const T* row, std::size_t n) {
  if (n != projection.direction.size() || n != projection.mean.size()) {
    std::ostringstream out;
    out << "project: the row has " << n << " values, the projection "
        << projection.direction.size();
    throw hcp::Error(out.str());
  }
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    s += (static_cast<double>(row[i]) - projection.mean[i]) * projection.direction[i];
  }
  return s;
}

// Refuses rows that are empty, of different lengths or with a value that is not finite.
void check_pca_rows(const std::vector<std::vector<double>>& rows) {
  if (rows.empty()) throw hcp::Error("first_principal_component: no rows");
  const std::size_t d = rows.front().size();
  if (d == 0) throw hcp::Error("first_principal_component: rows are empty");
  const std::size_t n = rows.size();
  for (std::size_t r = 0; r < n; ++r) {
    if (rows[r].size() != d) {
      std::ostringstream out;
      out << "first_principal_component: row " << r << " has " << rows[r].size()
          << " values, row 0 has " << d;
      throw hcp::Error(out.str());
    }
    for (double v : rows[r]) {
      if (!std::isfinite(v)) {
        throw hcp::Error("first_principal_component: row " + std::to_string(r) +
                         " has a value that is not finite");
      }
    }
  }
}

// The covariance (d x d, row-major) of the centred rows.
std::vector<double> pca_covariance(const std::vector<std::vector<double>>& centred, std::size_t d) {
  const std::size_t n = centred.size();
  std::vector<double> cov(d * d, 0.0);
  const double denom = n > 1 ? static_cast<double>(n - 1) : 1.0;
  for (const auto& c : centred) {
    for (std::size_t i = 0; i < d; ++i) {
      if (c[i] == 0.0) continue;
      for (std::size_t j = 0; j < d; ++j) cov[i * d + j] += c[i] * c[j];
    }
  }
  for (double& v : cov) v /= denom;
  return cov;
}

// Power iteration on `cov` (d x d) from the unit vector `v`: its dominant eigenvector, of
// either sign.
std::vector<double> pca_power_iteration(const std::vector<double>& cov, std::vector<double> v) {
  const std::size_t d = v.size();
  std::vector<double> w(d);
  for (int it = 0; it < kMaxPowerIterations; ++it) {
    for (std::size_t i = 0; i < d; ++i) {
      double s = 0.0;
      for (std::size_t j = 0; j < d; ++j) s += cov[i * d + j] * v[j];
      w[i] = s;
    }
    const double nw = norm_of(w);
    if (!(nw > 0.0)) break;  // cannot happen: C v . v >= |v|^4 / (n - 1) > 0 for v a centred row
    double change = 0.0;
    for (std::size_t i = 0; i < d; ++i) {
      w[i] /= nw;
      change += (w[i] - v[i]) * (w[i] - v[i]);
    }
    v.swap(w);
    if (std::sqrt(change) < kPowerTolerance) break;
  }
  return v;
}

}  // namespace

Projection first_principal_component(const std::vector<std::vector<double>>& rows) {
  check_pca_rows(rows);
  const std::size_t d = rows.front().size();
  const std::size_t n = rows.size();

  Projection result;
  result.mean.assign(d, 0.0);
  for (const auto& row : rows) {
    for (std::size_t i = 0; i < d; ++i) result.mean[i] += row[i];
  }
  for (double& m : result.mean) m /= static_cast<double>(n);

  // Centred rows, the start vector (largest centred norm) and the covariance (d x d, row-major).
  std::vector<std::vector<double>> centred(n, std::vector<double>(d));
  std::size_t start = 0;
  double start_norm = -1.0;
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t i = 0; i < d; ++i) centred[r][i] = rows[r][i] - result.mean[i];
    const double nr = norm_of(centred[r]);
    if (nr > start_norm) {
      start_norm = nr;
      start = r;
    }
  }
  result.direction.assign(d, 0.0);
  if (!(start_norm > 0.0)) {  // zero variance
    result.direction[0] = 1.0;
    return result;
  }
  const std::vector<double> cov = pca_covariance(centred, d);

  std::vector<double> v = centred[start];
  for (double& x : v) x /= start_norm;
  v = pca_power_iteration(cov, std::move(v));

  std::size_t largest = 0;
  for (std::size_t i = 1; i < d; ++i) {
    if (std::abs(v[i]) > std::abs(v[largest])) largest = i;
  }
  if (v[largest] < 0.0) {
    for (double& x : v) x = -x;
  }
  result.direction = v;
  return result;
}

double project(const Projection& projection, const float* row, std::size_t n) {
  return project_impl(projection, row, n);
}

double project(const Projection& projection, const std::vector<double>& row) {
  return project_impl(projection, row.data(), row.size());
}

}  // namespace hcp::switching
