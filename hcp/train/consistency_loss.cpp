#include "hcp/train/consistency_loss.h"

#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"

namespace hcp::train {
namespace {

const auto kInt64 = torch::TensorOptions().dtype(torch::kInt64);

// f(x, tau) = g_phi(x_ve, sigma(tau), c) (Eq. 7) from the VP state.
torch::Tensor jump(policy::ConsistencyModel& model, const diffusion::SigmaSchedule& sigmas,
                   const torch::Tensor& x_vp, const torch::Tensor& index, const torch::Tensor& cond) {
  return model->forward(sigmas.to_ve(x_vp, index), index, cond);
}

}  // namespace

TimePairs sample_time_pairs(const DistillSettings& d, std::int64_t K,
                            const std::vector<std::int64_t>& jump_times, std::int64_t B,
                            at::Generator& g) {
  HCP_CHECK(K >= 2, "distillation needs K >= 2");
  // Every draw is made whatever the settings, so that a setting changes only what it is about.
  TimePairs out;
  out.t = torch::randint(1, K, {B}, g, kInt64);
  const torch::Tensor centre_pick = torch::randint(0, std::max<std::int64_t>(1, jump_times.size()), {B}, g, kInt64);
  const torch::Tensor offset = torch::randint(-d.window_half_width, d.window_half_width + 1, {B}, g, kInt64);
  const torch::Tensor in_window = torch::rand({B}, g, torch::kFloat64) < d.window_share;
  const torch::Tensor to_zero = torch::rand({B}, g, torch::kFloat64) < d.to_zero_share;
  const torch::Tensor gap_draw = torch::rand({B}, g, torch::kFloat64);
  if (d.t_sampling == TimeSampling::windows) {
    HCP_CHECK(!jump_times.empty(), "t_sampling: windows needs at least one jump time");
    const torch::Tensor centres = torch::tensor(jump_times, kInt64).index_select(0, centre_pick);
    const torch::Tensor windowed = torch::clamp(centres + offset, 1, K - 1);
    out.t = torch::where(in_window, windowed, out.t);
  }
  // n ~ U{1..min(max_gap, t - 1)}: 1 + floor(U[0, 1) span), span >= 1 except at t = 1 (then u = 0).
  const torch::Tensor span = torch::clamp(out.t - 1, 0, d.max_gap).to(torch::kFloat64);
  const torch::Tensor n = 1 + (gap_draw * span).floor().to(torch::kInt64);
  const torch::Tensor bootstrapped = torch::clamp_min(out.t - n, 0);
  out.u = torch::where(to_zero, torch::zeros_like(out.t), bootstrapped);
  return out;
}

torch::Tensor ode_schedule(const torch::Tensor& t, const torch::Tensor& u, std::int64_t max_steps) {
  HCP_CHECK(max_steps >= 1, "ode_schedule: max_steps = " << max_steps << " must be >= 1");
  HCP_CHECK(t.dim() == 1 && u.sizes() == t.sizes(), "ode_schedule: t and u must be [B]");
  const torch::Tensor gap = (t - u).to(torch::kInt64);
  HCP_CHECK(t.numel() == 0 || gap.min().item<std::int64_t>() >= 0, "ode_schedule: u > t");
  const std::int64_t longest = t.numel() == 0 ? 0 : gap.max().item<std::int64_t>();
  const std::int64_t M = std::max<std::int64_t>(1, std::min(max_steps, longest));
  const torch::Tensor i = torch::arange(M + 1, torch::TensorOptions().dtype(torch::kFloat64)).unsqueeze(1);
  const torch::Tensor done = (gap.to(torch::kFloat64).unsqueeze(0) * i / static_cast<double>(M)).round();
  return t.to(torch::kInt64).unsqueeze(0) - done.to(torch::kInt64);  // [M + 1, B]
}

torch::Tensor solve_teacher_ode(policy::DiffusionModel& teacher, const diffusion::DdimScheduler& ddim,
                                const diffusion::SigmaSchedule& sigmas, OdeSolver solver,
                                const torch::Tensor& x_vp, const torch::Tensor& t,
                                const torch::Tensor& u, std::int64_t max_steps,
                                const torch::Tensor& cond) {
  torch::NoGradGuard no_grad;
  const torch::Tensor grid = ode_schedule(t, u, max_steps);
  const c10::Device device = x_vp.device();
  torch::Tensor x = x_vp;
  for (std::int64_t i = 0; i + 1 < grid.size(0); ++i) {
    const torch::Tensor from = grid[i], to = grid[i + 1];
    if (torch::equal(from, to)) continue;  // every segment of the batch has ended
    const torch::Tensor eps = teacher->predict_eps(x, from.to(device), cond);
    if (solver == OdeSolver::ddim) {
      x = ddim.ddim_step_between(eps, from, to, x);
      continue;
    }
    // Heun in sigma on the VE variable: dx_ve / dsigma = eps.
    const torch::Tensor x_ve = sigmas.to_ve(x, from);
    const torch::Tensor dsigma = sigmas.sigma_at(to, x) - sigmas.sigma_at(from, x);
    const torch::Tensor euler = x_ve + dsigma * eps;
    const torch::Tensor eps_end = teacher->predict_eps(sigmas.to_vp(euler, to), to.to(device), cond);
    x = sigmas.to_vp(x_ve + dsigma * 0.5 * (eps + eps_end), to);
  }
  return x;
}

torch::Tensor loss_weight(const DistillSettings& d, const diffusion::SigmaSchedule& sigmas,
                          const torch::Tensor& index, const torch::Tensor& like) {
  if (d.weighting == LossWeighting::none) return torch::ones({like.size(0)}, like.options());
  const torch::Tensor c_out = sigmas.sigma_at(index, like).flatten() - sigmas.sigma_min();
  const double sd2 = d.sigma_data * d.sigma_data;
  return sd2 / (c_out * c_out + sd2);
}

torch::Tensor sample_distance(const DistillSettings& d, const torch::Tensor& a, const torch::Tensor& b) {
  const torch::Tensor sq = (a - b).pow(2).flatten(1);
  if (d.metric == LossMetric::mse) return sq.mean(1);
  const double c = d.huber_c > 0 ? d.huber_c : 0.00054 * std::sqrt(static_cast<double>(sq.size(1)));
  return (sq.sum(1) + c * c).sqrt() - c;
}

ConsistencyLoss::ConsistencyLoss(const DistillSettings& settings, policy::DiffusionModel teacher,
                                 const diffusion::DdimScheduler& ddim,
                                 const diffusion::SigmaSchedule& sigmas)
    : settings_(settings), teacher_(std::move(teacher)), ddim_(ddim), sigmas_(sigmas) {}

ConsistencyLossTerms ConsistencyLoss::operator()(policy::ConsistencyModel& student,
                                                 policy::ConsistencyModel* target,
                                                 const ConsistencyBatch& b) const {
  const DistillSettings& d = settings_;
  const torch::Tensor& t = b.times.t;
  const torch::Tensor& u = b.times.u;
  const bool given = b.x_t.defined();  // a teacher trajectory's states (targets: trajectories)
  const torch::Tensor x_t =
      given ? b.x_t : ddim_.schedule().add_noise(b.x0, b.noise, t);  // q(x_t | x0)
  const bool need_pair = d.alpha > 0;
  policy::DiffusionModel teacher = teacher_;  // a handle to the same frozen module
  torch::Tensor x_u;
  if (given) {
    x_u = b.x_u;
  } else if (need_pair) {
    x_u = solve_teacher_ode(teacher, ddim_, sigmas_, d.solver, x_t, t, u, d.ode_steps,
                            b.teacher_cond);
  }
  // The bootstrap target network: the EMA copy, or the online student under stop-gradient.
  const auto target_jump = [&](const torch::Tensor& x_vp, const torch::Tensor& index) {
    torch::NoGradGuard no_grad;
    if (target) return jump(*target, sigmas_, x_vp, index, b.target_cond);
    return jump(student, sigmas_, x_vp, index, b.student_cond.detach());
  };
  const bool all_at_zero = need_pair && (u == 0).all().item<bool>();

  ConsistencyLossTerms out;
  const auto options = x_t.options();
  out.ctm = torch::zeros({}, options);
  torch::Tensor jump_t;  // f(x_t, t) with autograd, when computed
  if (need_pair) {
    switch (d.ctm_gradient) {
      case CtmGradient::noisier: {
        jump_t = jump(student, sigmas_, x_t, t, b.student_cond);
        // At u = 0, f(x, sigma_min) = x exactly: the target is the ODE endpoint itself (a given
        // trajectory's clamped clean end; the forward ODE's state at grid index 0, clamped as
        // every jump is).
        const torch::Tensor at_zero = given ? b.endpoint : sigmas_.to_ve(x_u, u).clamp(-1.0, 1.0);
        torch::Tensor reference = at_zero;
        if (!all_at_zero) {
          const torch::Tensor zero = (u == 0).to(x_t.device()).view({-1, 1, 1});
          reference = torch::where(zero, at_zero, target_jump(x_u, u.clamp_min(1)));
        }
        out.ctm = (loss_weight(d, sigmas_, t, x_t) * sample_distance(d, jump_t, reference)).mean();
        break;
      }
      case CtmGradient::less_noisy: {
        const torch::Tensor online = jump(student, sigmas_, x_u, u, b.student_cond);
        const torch::Tensor reference = target_jump(x_t, t);
        out.ctm = (loss_weight(d, sigmas_, u, x_t) * sample_distance(d, online, reference)).mean();
        break;
      }
      case CtmGradient::both: {
        jump_t = jump(student, sigmas_, x_t, t, b.student_cond);
        const torch::Tensor other = jump(student, sigmas_, x_u, u, b.student_cond);
        out.ctm = (loss_weight(d, sigmas_, t, x_t) * sample_distance(d, jump_t, other)).mean();
        break;
      }
    }
  }
  // L_DSM only at low noise (t < dsm_below K), where E[x0 | x_t] is one mode.
  out.dsm = torch::zeros({}, options);
  const double dsm_limit = d.dsm_below * static_cast<double>(sigmas_.size());
  const torch::Tensor dsm_mask =
      (t.to(torch::kFloat64) < dsm_limit).to(x_t.scalar_type()).to(x_t.device());
  if (d.beta > 0 && b.x0.defined() && dsm_mask.sum().item<double>() > 0) {
    if (!jump_t.defined()) jump_t = jump(student, sigmas_, x_t, t, b.student_cond);
    out.dsm =
        (dsm_mask * loss_weight(d, sigmas_, t, x_t) * sample_distance(d, jump_t, b.x0)).mean();
  }
  out.total = d.alpha * out.ctm + d.beta * out.dsm;  // Eq. 10
  return out;
}

}  // namespace hcp::train
