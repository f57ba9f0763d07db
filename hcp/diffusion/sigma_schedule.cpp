#include "hcp/diffusion/sigma_schedule.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddpm_scheduler.h"

namespace hcp::diffusion {
namespace {

at::Tensor float64_tensor(const std::vector<double>& values) {
  return torch::tensor(values, torch::TensorOptions().dtype(torch::kFloat64));
}

std::vector<double> transformed(const std::vector<double>& values, double (*f)(double)) {
  std::vector<double> out(values.size());
  std::transform(values.begin(), values.end(), out.begin(), f);
  return out;
}

const std::vector<double>& checked(const std::vector<double>& alphas_cumprod) {
  HCP_CHECK(!alphas_cumprod.empty(), "a sigma schedule needs at least one timestep");
  for (double ac : alphas_cumprod) {
    HCP_CHECK(ac > 0.0 && ac <= 1.0, "alphas_cumprod " << ac << " outside (0, 1]");
  }
  return alphas_cumprod;
}

}  // namespace

double alpha_from_alphas_cumprod(double alphas_cumprod) { return std::sqrt(alphas_cumprod); }

double sigma_from_alphas_cumprod(double alphas_cumprod) {
  return std::sqrt((1.0 - alphas_cumprod) / (alphas_cumprod + SigmaSchedule::kSigmaEps));
}

double ve_sigma_from_alphas_cumprod(double alphas_cumprod) {
  return std::sqrt((1.0 - alphas_cumprod) / alphas_cumprod);
}

SigmaSchedule::SigmaSchedule(const std::vector<double>& alphas_cumprod)
    : alpha_(transformed(checked(alphas_cumprod), &alpha_from_alphas_cumprod)),
      sigma_(transformed(alphas_cumprod, &ve_sigma_from_alphas_cumprod)),
      alphas_(float64_tensor(alpha_)),
      sigmas_(float64_tensor(sigma_)) {}

SigmaSchedule::SigmaSchedule(const DdpmScheduler& scheduler)
    : SigmaSchedule(scheduler.tables().alphas_cumprod) {}

void SigmaSchedule::check_index(int64_t t) const {
  HCP_CHECK(t >= 0 && t < size(), "timestep " << t << " outside [0, " << size() << ")");
}

double SigmaSchedule::alpha(int64_t t) const {
  check_index(t);
  return alpha_[static_cast<size_t>(t)];
}

double SigmaSchedule::sigma(int64_t t) const {
  check_index(t);
  return sigma_[static_cast<size_t>(t)];
}

int64_t SigmaSchedule::nearest_index(double sigma) const {
  HCP_CHECK(sigma > 0.0, "nearest_index: sigma = " << sigma << " must be > 0");
  // sigma_ is strictly increasing: the first grid sigma >= sigma and its lower neighbour are the
  // only candidates.
  const auto upper = std::lower_bound(sigma_.begin(), sigma_.end(), sigma);
  if (upper == sigma_.begin()) return 0;
  if (upper == sigma_.end()) return size() - 1;
  const auto hi = static_cast<int64_t>(upper - sigma_.begin());
  const double log_sigma = std::log(sigma);
  const double below = log_sigma - std::log(sigma_[static_cast<size_t>(hi - 1)]);
  const double above = std::log(*upper) - log_sigma;
  return above < below ? hi : hi - 1;
}

at::Tensor SigmaSchedule::to_ve(const at::Tensor& x_vp, int64_t t) const { return x_vp / alpha(t); }

at::Tensor SigmaSchedule::to_vp(const at::Tensor& x_ve, int64_t t) const { return x_ve * alpha(t); }

at::Tensor SigmaSchedule::x0_from_eps_ve(const at::Tensor& x_ve, const at::Tensor& eps,
                                         int64_t t) const {
  HCP_CHECK(x_ve.sizes() == eps.sizes(),
            "x0_from_eps_ve: x_ve " << x_ve.sizes() << " and eps " << eps.sizes() << " differ");
  return x_ve - sigma(t) * eps;
}

at::Tensor SigmaSchedule::gather(const at::Tensor& table, const at::Tensor& t,
                                 const at::Tensor& like) const {
  HCP_CHECK(like.dim() >= 1 && t.dim() == 1 && t.size(0) == like.size(0),
            "per-sample timesteps must be [B] with B = " << (like.dim() >= 1 ? like.size(0) : 0)
                                                         << ", got " << t.sizes());
  const at::Tensor index = t.to(like.device(), torch::kLong);
  if (index.device().is_cpu() && index.numel() > 0) {  // on CUDA, index_select asserts
    const int64_t lo = index.min().item<int64_t>();
    const int64_t hi = index.max().item<int64_t>();
    HCP_CHECK(lo >= 0 && hi < size(),
              "timesteps in [" << lo << ", " << hi << "] outside [0, " << size() << ")");
  }
  std::vector<int64_t> shape(static_cast<size_t>(like.dim()), 1);
  shape[0] = like.size(0);
  return table.to(like.device()).index_select(0, index).to(like.scalar_type()).view(shape);
}

at::Tensor SigmaSchedule::sigma_at(const at::Tensor& t, const at::Tensor& like) const {
  return gather(sigmas_, t, like);
}

at::Tensor SigmaSchedule::alpha_at(const at::Tensor& t, const at::Tensor& like) const {
  return gather(alphas_, t, like);
}

at::Tensor SigmaSchedule::to_ve(const at::Tensor& x_vp, const at::Tensor& t) const {
  return x_vp / alpha_at(t, x_vp);
}

at::Tensor SigmaSchedule::to_vp(const at::Tensor& x_ve, const at::Tensor& t) const {
  return x_ve * alpha_at(t, x_ve);
}

at::Tensor SigmaSchedule::x0_from_eps_ve(const at::Tensor& x_ve, const at::Tensor& eps,
                                         const at::Tensor& t) const {
  HCP_CHECK(x_ve.sizes() == eps.sizes(),
            "x0_from_eps_ve: x_ve " << x_ve.sizes() << " and eps " << eps.sizes() << " differ");
  return x_ve - sigma_at(t, x_ve) * eps;
}

}  // namespace hcp::diffusion
