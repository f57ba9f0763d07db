// The pieces of the distillation loss (the paper's Eqs. 6-10 as docs/method.md reads them), each
// testable alone: the (t, u) pairs, the teacher's multi-step probability-flow ODE, the per-sample
// weight and distance, and the loss of one batch.
//
//   L = alpha L_CTM + beta L_DSM
//   L_CTM = E lambda d(f(x_t, t), sg f_target(x_u, u)),  x_u = teacher PF-ODE(x_t, t -> u)
//   L_DSM = E [t < dsm_below K] lambda d(f(x_t, t), x0)
//
// with f(x, tau) = g_phi(x_ve, sigma(tau), c) (Eq. 7). At u = 0 the target is the ODE endpoint
// itself (g(x, sigma_min) = x exactly), so no network is evaluated for it. ctm_gradient moves the
// gradient to the other branch (the old default) or to both (Eq. 8 as printed), for ablations.
//
// Tensor contracts: x0, x_t [B, T, Da] normalized actions (VP domain for x_t), times [B] int64
// grid indices on the CPU, cond [B, G].
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/sigma_schedule.h"
#include "hcp/policy/consistency_model.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/train/distill_settings.h"

namespace hcp::train {

/// The times of one batch: 0 <= u < t <= K - 1 per sample, [B] int64 on the CPU.
struct TimePairs {
  torch::Tensor t, u;
};

/// t from the configured distribution (windows around `jump_times`, equally likely, with a
/// `1 - window_share` uniform remainder; or uniform on 1..K-1); u = 0 with probability
/// to_zero_share, else t - n with n ~ U{1..min(max_gap, t - 1)} (u >= 1; u = 0 when t = 1).
/// Every draw from `g`. `jump_times` may be empty only with t_sampling: uniform.
TimePairs sample_time_pairs(const DistillSettings& settings, std::int64_t num_train_timesteps,
                            const std::vector<std::int64_t>& jump_times, std::int64_t batch,
                            at::Generator& g);

/// The grid indices a solve from t to u visits with at most `max_steps` solver steps: [M + 1, B]
/// int64, row 0 = t, row M = u, non-increasing per sample, M = min(max_steps, max(t - u)); row i
/// is t - round((t - u) i / M), so a segment shorter than M takes one step per grid step (and
/// repeats its end, a no-op step).
torch::Tensor ode_schedule(const torch::Tensor& t, const torch::Tensor& u, std::int64_t max_steps);

/// The teacher's probability-flow ODE x_vp(t) -> x_vp(u) per sample over ode_schedule(t, u,
/// max_steps): DDIM (eta = 0; Song et al. Eq. 12, exact when eps is constant along a step) or
/// Heun in sigma (Karras et al. Alg. 1, dx_ve/dsigma = eps). No autograd, never ancestral.
torch::Tensor solve_teacher_ode(policy::DiffusionModel& teacher, const diffusion::DdimScheduler& ddim,
                                const diffusion::SigmaSchedule& sigmas, OdeSolver solver,
                                const torch::Tensor& x_vp, const torch::Tensor& t,
                                const torch::Tensor& u, std::int64_t max_steps,
                                const torch::Tensor& cond);

/// Per-sample weight lambda [B] at grid indices `index` [B]: 1, or sd^2 / ((sigma - sigma_min)^2 + sd^2).
torch::Tensor loss_weight(const DistillSettings& settings, const diffusion::SigmaSchedule& sigmas,
                          const torch::Tensor& index, const torch::Tensor& like);

/// Per-sample distance d(a, b) [B] of a, b [B, ...] (mse or pseudo-Huber).
torch::Tensor sample_distance(const DistillSettings& settings, const torch::Tensor& a,
                              const torch::Tensor& b);

/// The loss of one batch, with its parts for the log.
struct ConsistencyLossTerms {
  torch::Tensor total;  ///< alpha L_CTM + beta L_DSM, scalar, with autograd to the student
  torch::Tensor ctm;    ///< L_CTM (scalar)
  torch::Tensor dsm;    ///< L_DSM (scalar)
};

/// One batch's inputs: the clean actions, their noise and times, and both networks' conditioning.
/// With targets: trajectories, x_t, x_u and endpoint come from the teacher's trajectories and x0,
/// noise are undefined (no L_DSM: there is no ground truth).
struct ConsistencyBatch {
  torch::Tensor x0;            ///< [B, T, Da] normalized ground-truth actions
  torch::Tensor noise;         ///< [B, T, Da] N(0, I): x_t = sqrt(ac_t) x0 + sqrt(1 - ac_t) noise
  torch::Tensor x_t;           ///< [B, T, Da] VP, given: a state on a teacher trajectory at t
  torch::Tensor x_u;           ///< [B, T, Da] VP, given: the same trajectory's state at u
  torch::Tensor endpoint;  ///< [B, T, Da] given: the trajectory's clamped end (the u = 0 target)
  TimePairs times;             ///< [B] each
  torch::Tensor teacher_cond;  ///< [B, G] the teacher's encoding (no autograd)
  torch::Tensor student_cond;  ///< [B, G] the student's encoding (with autograd)
  torch::Tensor target_cond;   ///< [B, G] the target network's, when there is one
};

class ConsistencyLoss {
 public:
  /// The teacher is frozen (eval, no gradients); `target` may be null (then the stop-gradient
  /// student is the bootstrap target).
  ConsistencyLoss(const DistillSettings& settings, policy::DiffusionModel teacher,
                  const diffusion::DdimScheduler& ddim, const diffusion::SigmaSchedule& sigmas);

  ConsistencyLossTerms operator()(policy::ConsistencyModel& student, policy::ConsistencyModel* target,
                                  const ConsistencyBatch& batch) const;

 private:
  const DistillSettings& settings_;
  policy::DiffusionModel teacher_;
  const diffusion::DdimScheduler& ddim_;
  const diffusion::SigmaSchedule& sigmas_;
};

}  // namespace hcp::train
