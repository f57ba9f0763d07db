// The `distill:` section: consistency distillation of the student from the frozen teacher (the
// paper's Sec. IV-B, Eqs. 6-10; docs/method.md gives the reasons for every default and where they
// depart from the equations as printed). The optimizer, schedule, EMA, logging and checkpoint keys
// are train:'s (TrainSettings), read at this level: distill.steps, distill.lr, ...
//
// One training pair per sample: a noisy time t (where the student is asked to jump from) and a
// less noisy time u < t that the teacher's probability-flow ODE reaches from x_t. The default is
// u = 0: the target is the teacher's ODE endpoint itself, a plain regression that needs no
// bootstrap; `to_zero_share` < 1 mixes in bootstrapped segments u > 0 whose target is the
// student's own (stop-gradient or EMA) jump from the teacher-advanced point.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "hcp/core/settings_io.h"
#include "hcp/train/train_settings.h"

namespace hcp::train {

/// Which branch of L_CTM = d(f(x_t, t), f(x_u, u)) gets the gradient.
enum class CtmGradient {
  noisier,     ///< f(x_t, t) online, sg f(x_u, u) the target: CM, CTM and CP (docs/method.md)
  less_noisy,  ///< f(x_u, u) online, sg f(x_t, t) the target: this code's old default
  both,        ///< no stop-gradient: Eq. 8 as printed
};
HCP_ENUM_NAMES(CtmGradient, {CtmGradient::noisier, "noisier"},
               {CtmGradient::less_noisy, "less_noisy"}, {CtmGradient::both, "both"});
/// The teacher's probability-flow ODE solver (never an ancestral step, docs/method.md).
enum class OdeSolver { ddim, heun };
HCP_ENUM_NAMES(OdeSolver, {OdeSolver::ddim, "ddim"}, {OdeSolver::heun, "heun"});
/// Where t comes from.
enum class TimeSampling {
  windows,  ///< mostly from windows around the jump times, the rest uniform on 1..K-1
  uniform,  ///< uniform on 1..K-1
};
HCP_ENUM_NAMES(TimeSampling, {TimeSampling::windows, "windows"},
               {TimeSampling::uniform, "uniform"});
/// Which jump times a student of `hcp run` is trained for (t_sampling: windows).
enum class JumpWindows {
  experiment,  ///< every jump time of the task's methods: one student for all of them
  sampler,     ///< the method's own jump time: one student per jump time
};
HCP_ENUM_NAMES(JumpWindows, {JumpWindows::experiment, "experiment"},
               {JumpWindows::sampler, "sampler"});
/// Where the training pairs and their targets come from.
enum class DistillTargets {
  trajectories,  ///< the teacher's clipped DDIM trajectories from the samplers' own starts, made
                 ///< once (teacher_trajectories.h): exact ceiling targets
  forward,  ///< per batch: x_t from the forward process, x_u by up to ode_steps unclipped DDIM /
            ///< Heun steps (the targets before issue 30)
};
HCP_ENUM_NAMES(DistillTargets, {DistillTargets::trajectories, "trajectories"},
               {DistillTargets::forward, "forward"});
/// Per-sample weight of both losses.
enum class LossWeighting {
  none,  ///< 1 (uniform inside the windows)
  cout,  ///< sd^2 / ((sigma - sigma_min)^2 + sd^2) at the online time (EDM's c_skip)
};
HCP_ENUM_NAMES(LossWeighting, {LossWeighting::none, "none"}, {LossWeighting::cout, "cout"});
/// The distance d of both losses, per sample.
enum class LossMetric {
  mse,           ///< mean squared error over the T x Da elements
  pseudo_huber,  ///< sqrt(||a - b||^2 + c^2) - c over the elements (Song & Dhariwal 2023; CP)
};
HCP_ENUM_NAMES(LossMetric, {LossMetric::mse, "mse"}, {LossMetric::pseudo_huber, "pseudo_huber"});

struct DistillSettings {
  TrainSettings optim;  ///< steps, batch_size, lr, ..., use_ema (the student EMA used for sampling), checkpoints
  double alpha = 1.0;   ///< weight of L_CTM (Eq. 10)
  double beta = 1.0;    ///< weight of L_DSM (Eq. 10), applied only where t < dsm_below * K
  double dsm_below = 0.1;  ///< L_DSM only for t < dsm_below * K (1 = everywhere, Eq. 10 as printed): its minimiser E[x0 | x_t] averages the modes higher up
  CtmGradient ctm_gradient = CtmGradient::noisier;  ///< the branch of L_CTM with the gradient
  double target_decay = 0.0;  ///< bootstrapped targets: f_target = EMA of the student with this decay; 0 = the online student under stop-gradient (CP)
  DistillTargets targets = DistillTargets::trajectories;  ///< where the pairs come from
  std::int64_t trajectories =
      4096;  ///< targets: trajectories: how many (split evenly over the jump sources)
  std::int64_t trajectory_batch =
      256;  ///< targets: trajectories: trajectories per teacher batch while making them
  OdeSolver solver = OdeSolver::ddim;  ///< targets: forward: the teacher's PF-ODE for x_t -> x_u
  std::int64_t ode_steps = 8;   ///< at most this many solver steps per segment t -> u, spread evenly over its grid steps (one per grid step when shorter)
  double to_zero_share = 1.0;   ///< share of the pairs with u = 0 (the teacher's ODE endpoint as target); the rest have u = t - n, n ~ U{1..min(max_gap, t - 1)}
  std::int64_t max_gap = 10;    ///< bootstrapped pairs: the largest n (grid steps)
  TimeSampling t_sampling = TimeSampling::windows;  ///< the distribution of t
  std::vector<std::int64_t> jump_times;  ///< windows: their centres (grid indices); empty = the experiment's (hcp run) or the sampler section's jump time
  JumpWindows jump_windows = JumpWindows::experiment;  ///< hcp run with empty jump_times: one student for all the task's jump times, or one per method
  std::int64_t window_half_width =
      3;  ///< windows: t in [centre - w, centre + w] (targets: trajectories: [centre - w, centre],
          ///< the part of the trajectory below the jump), clipped to 1..K-1, uniform inside
  double window_share = 0.9;           ///< windows: share of each batch drawn from the windows (centres equally likely), the rest uniform
  LossWeighting weighting = LossWeighting::cout;  ///< per-sample weight
  double sigma_data = 0.5;             ///< sd of the cout weighting (CP's sigma_data)
  LossMetric metric = LossMetric::mse; ///< the distance d
  double huber_c = 0.0;                ///< pseudo_huber's c; 0 = 0.00054 sqrt(T Da) (iCT's rule)
  std::vector<std::int64_t> val_times; ///< grid indices of the one-jump validation; empty = the jump times (K/4, K/2, 3K/4, K-1 without any)
  std::string teacher;                 ///< the teacher checkpoint (set by `hcp distill --teacher`)
};

template <class V>
void visit_fields(V& v, DistillSettings& s) {
  visit_fields(v, s.optim);  // flattened: distill.steps, distill.lr, ...
  v.field("alpha", s.alpha, Rule().min(0));
  v.field("beta", s.beta, Rule().min(0));
  v.field("dsm_below", s.dsm_below, Rule().min(0).max(1));
  v.field("ctm_gradient", s.ctm_gradient);
  v.field("target_decay", s.target_decay, Rule().min(0).max(1));
  v.field("targets", s.targets);
  v.field("trajectories", s.trajectories, Rule().min(1));
  v.field("trajectory_batch", s.trajectory_batch, Rule().min(1));
  v.field("solver", s.solver);
  v.field("ode_steps", s.ode_steps, Rule().min(1));
  v.field("to_zero_share", s.to_zero_share, Rule().min(0).max(1));
  v.field("max_gap", s.max_gap, Rule().min(1));
  v.field("t_sampling", s.t_sampling);
  v.field("jump_times", s.jump_times);
  v.field("jump_windows", s.jump_windows);
  v.field("window_half_width", s.window_half_width, Rule().min(0));
  v.field("window_share", s.window_share, Rule().min(0).max(1));
  v.field("weighting", s.weighting);
  v.field("sigma_data", s.sigma_data, Rule().min(1e-6));
  v.field("metric", s.metric);
  v.field("huber_c", s.huber_c, Rule().min(0));
  v.field("val_times", s.val_times);
  v.field("teacher", s.teacher);
}

/// Checks the settings against the teacher's K (val_times, jump_times in range, weights);
/// throws ConfigError naming the key.
void validate_distill_settings(const DistillSettings& settings, std::int64_t num_train_timesteps);

/// val_times, or else the jump times, or else K/4, K/2, 3K/4, K-1 (distinct, ascending).
std::vector<std::int64_t> resolved_val_times(const DistillSettings& settings,
                                             const std::vector<std::int64_t>& jump_times,
                                             std::int64_t num_train_timesteps);

/// The jump times among `times` that a student distilled with the `distill:` section of
/// `config_yaml` (a student checkpoint's stored config, `source` its file) was not trained for:
/// outside every window [c - w, c + w] (targets: trajectories: [c - w, c]) around its jump_times
/// c. Empty when it was trained on the whole grid (t_sampling: uniform) or the config does not
/// say (no distill section, or one of another version).
std::vector<std::int64_t> untrained_jump_times(const std::string& config_yaml,
                                               const std::string& source,
                                               const std::vector<std::int64_t>& times);

}  // namespace hcp::train
