// The `distill:` section: CTM + DSM consistency distillation of the student from the frozen
// teacher (the paper's Sec. IV-B, Eqs. 6-10; DESIGN §6; docs/method.md gives the reasons for
// every default). The optimizer, schedule, EMA, logging and checkpoint keys are train:'s
// (TrainSettings), read at this level: distill.steps, distill.lr, ...
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"
#include "hcp/train/train_settings.h"

namespace hcp::train {

struct DistillSettings {
  TrainSettings optim;        ///< steps, batch_size, lr, ..., use_ema (the student EMA used for sampling), checkpoints
  double alpha = 1.0;         ///< weight of L_CTM (Eq. 10)
  double beta = 1.0;          ///< weight of L_DSM (Eq. 10)
  double target_decay = 0.0;  ///< f_target = EMA of the student with this decay; 0 = the online student under stop-gradient (CP)
  std::string ctm_target = "u";  ///< the stop-gradient branch of L_CTM: u (DESIGN §6), s (CM's direction), none (Eq. 8 as written)
  std::string solver = "ddim";   ///< the teacher's probability-flow ODE for x_t -> x_u -> x_s: ddim | heun (never ancestral)
  std::int64_t max_gap = 1;      ///< u in [t - max_gap, t - 1], s in [u - max_gap, u - 1] (grid steps, clipped at 0)
  std::string t_sampling = "uniform";  ///< the distribution of t on the grid: uniform (1..K-1) | window
  std::int64_t switch_t = -1;          ///< window centre (grid index); -1 = t_s of the experiment's hcp sampler
  std::int64_t window_half_width = 5;  ///< window: t in [switch_t - w, switch_t + w] (clipped to 1..K-1)
  double window_share = 0.8;           ///< window: share of each batch drawn from the window, the rest uniform
  std::string weighting = "cout";      ///< per-sample loss weight: cout: sd^2 / ((sigma - sigma_min)^2 + sd^2) | none (Eqs. 8-9 as written)
  double sigma_data = 0.5;             ///< sd of the cout weighting (CP's sigma_data)
  std::vector<std::int64_t> val_times; ///< grid indices of the one-jump validation; empty = K/4, K/2, 3K/4, K-1
  std::string teacher;                 ///< the teacher checkpoint (set by `hcp distill --teacher`)
};

template <class V>
void visit_fields(V& v, DistillSettings& s) {
  visit_fields(v, s.optim);  // flattened: distill.steps, distill.lr, ...
  v.field("alpha", s.alpha, Rule().min(0));
  v.field("beta", s.beta, Rule().min(0));
  v.field("target_decay", s.target_decay, Rule().min(0).max(1));
  v.field("ctm_target", s.ctm_target, Rule().one_of({"u", "s", "none"}));
  v.field("solver", s.solver, Rule().one_of({"ddim", "heun"}));
  v.field("max_gap", s.max_gap, Rule().min(1));
  v.field("t_sampling", s.t_sampling, Rule().one_of({"uniform", "window"}));
  v.field("switch_t", s.switch_t, Rule().min(-1));
  v.field("window_half_width", s.window_half_width, Rule().min(0));
  v.field("window_share", s.window_share, Rule().min(0).max(1));
  v.field("weighting", s.weighting, Rule().one_of({"none", "cout"}));
  v.field("sigma_data", s.sigma_data, Rule().min(1e-6));
  v.field("val_times", s.val_times);
  v.field("teacher", s.teacher);
}

/// Checks the settings against the teacher's K (val_times, switch_t in range, betas);
/// throws ConfigError naming the key.
void validate_distill_settings(const DistillSettings& settings, std::int64_t num_train_timesteps);

/// val_times, or the defaults K/4, K/2, 3K/4, K-1 (distinct, ascending).
std::vector<std::int64_t> resolved_val_times(const DistillSettings& settings,
                                             std::int64_t num_train_timesteps);

}  // namespace hcp::train
