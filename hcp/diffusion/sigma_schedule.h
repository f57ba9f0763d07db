// Alignment of the DDPM teacher's discrete steps with the student's continuous (alpha, sigma)
// domain (docs/method.md, the paper's Eqs. 3-5):
//   alpha(t_k) = sqrt(ac(t_k))                              (Eq. 3)
//   sigma(t_k) = sqrt((1 - ac(t_k)) / ac(t_k))              (Eq. 4 without its eps, see below)
//   x_ve = x_vp / alpha(t): the variance-exploding variable,
//   x_ve = x0 + sigma(t) noise exactly, for x_vp = sqrt(ac) x0 + sqrt(1 - ac) noise;
//   Eq. 5, "x_{t-1} = x_t - sigma(t) eps_hat", read as the eps -> x0 conversion in that domain:
//   x0_hat = x_ve - sigma(t) * eps_hat.
// Grid index t = 0..K-1 (t = 0 the least noisy); sigma(t) is strictly increasing in t.
// Equation numbers as docs/method.md counts them (Sec. IV-A's Eqs. 2-5: alpha_cum, alpha, sigma,
// eps -> x0); the paper's LaTeX numbers all equations in sequence, which makes them (5)-(8).
//
// One sigma everywhere (docs/method.md, "One sigma everywhere"). Eq. 4 as printed adds
// eps = 1e-8 to the denominator; with that sigma and x_ve = x_vp / alpha the conversion is off by
// (sqrt((1 - ac) / ac) - sigma) noise, which at the last cosine step of K = 80 (ac ~ 3.8e-7) is
// 21 noise: a perfect eps then gave the student's jump from t = K - 1 as x0 + 21 eps, and 97% of
// its elements clipped to +-1. The schedule's sigma is therefore the one that makes the VE
// variable exact; Eq. 4's value (sigma_from_alphas_cumprod, the reference file's) is kept for
// `hcp info schedule` and the reference test. They differ by less than 1e-6 relative wherever
// ac > 0.01.
//
// Tensor contracts: samples [B, ...] (batch first; [B, T, Da] action trajectories), in any
// floating dtype and on any device; the tables are [K] float64 on the CPU.
#pragma once

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <vector>

namespace hcp::diffusion {

class DdpmScheduler;

/// Eq. 3 for one value of alphas_cumprod.
double alpha_from_alphas_cumprod(double alphas_cumprod);
/// Eq. 4 as printed for one value of alphas_cumprod, with the reference's eps = 1e-8.
double sigma_from_alphas_cumprod(double alphas_cumprod);
/// The VE sigma consistent with x_ve = x_vp / alpha: sqrt((1 - ac) / ac) (SigmaSchedule's).
double ve_sigma_from_alphas_cumprod(double alphas_cumprod);

class SigmaSchedule {
 public:
  /// The varepsilon of Eq. 4 as printed (the reference file's value; not in the schedule's sigma).
  static constexpr double kSigmaEps = 1e-8;

  /// From alphas_cumprod [K] (K >= 1, each in (0, 1]).
  explicit SigmaSchedule(const std::vector<double>& alphas_cumprod);
  explicit SigmaSchedule(const DdpmScheduler& scheduler);

  /// K.
  int64_t size() const { return static_cast<int64_t>(alpha_.size()); }
  /// [K] float64, CPU: alpha(t), Eq. 3.
  const at::Tensor& alphas() const { return alphas_; }
  /// [K] float64, CPU: sigma(t) = sqrt((1 - ac) / ac), Eq. 4 without its eps.
  const at::Tensor& sigmas() const { return sigmas_; }
  /// alpha(t), t in [0, K).
  double alpha(int64_t t) const;
  /// sigma(t), t in [0, K): x_ve = x0 + sigma(t) noise.
  double sigma(int64_t t) const;
  /// sigma(0), the smallest sigma of the grid.
  double sigma_min() const { return sigma_.front(); }
  /// sigma(K-1), the largest.
  double sigma_max() const { return sigma_.back(); }
  /// The grid index whose sigma is nearest to `sigma` in log space (sigma spans ~5 decades);
  /// values outside [sigma_min, sigma_max] give 0 or K-1; ties go to the lower index. sigma > 0.
  int64_t nearest_index(double sigma) const;

  /// x_ve = x_vp / alpha(t).
  at::Tensor to_ve(const at::Tensor& x_vp, int64_t t) const;
  /// x_vp = x_ve * alpha(t).
  at::Tensor to_vp(const at::Tensor& x_ve, int64_t t) const;
  /// Eq. 5 as the eps -> x0 conversion: x0_hat = x_ve - sigma(t) * eps. x_ve, eps same shape.
  at::Tensor x0_from_eps_ve(const at::Tensor& x_ve, const at::Tensor& eps, int64_t t) const;

  /// Per-sample forms: t [B] int64 in [0, K) (checked on the CPU), x [B, ...].
  at::Tensor to_ve(const at::Tensor& x_vp, const at::Tensor& t) const;
  at::Tensor to_vp(const at::Tensor& x_ve, const at::Tensor& t) const;
  at::Tensor x0_from_eps_ve(const at::Tensor& x_ve, const at::Tensor& eps,
                            const at::Tensor& t) const;
  /// sigma(t) per sample, broadcastable against `like` [B, ...]: [B, 1, ...] in like's dtype
  /// and on its device (e.g. the student's sigma input, or its c_skip / c_out).
  at::Tensor sigma_at(const at::Tensor& t, const at::Tensor& like) const;
  /// alpha(t) per sample, as sigma_at.
  at::Tensor alpha_at(const at::Tensor& t, const at::Tensor& like) const;

 private:
  void check_index(int64_t t) const;
  at::Tensor gather(const at::Tensor& table, const at::Tensor& t, const at::Tensor& like) const;

  std::vector<double> alpha_, sigma_;
  at::Tensor alphas_, sigmas_;  // [K] float64
};

}  // namespace hcp::diffusion
