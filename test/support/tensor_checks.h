// Small tensor helpers shared by numerical tests.
#pragma once

#include <torch/torch.h>

#include <cmath>

namespace hcp::test {

/// max |a - b| in float64.
inline double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

/// The DDPM forward process x_t = sqrt(ac) x0 + sqrt(1 - ac) eps.
inline torch::Tensor noised(double ac, const torch::Tensor& x0, const torch::Tensor& eps) {
  return std::sqrt(ac) * x0 + std::sqrt(1.0 - ac) * eps;
}

}  // namespace hcp::test
