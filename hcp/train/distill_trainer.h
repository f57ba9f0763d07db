// CTM + DSM consistency distillation (`hcp distill`; the paper's Sec. IV-B, Eqs. 6-10,
// DESIGN §6): the frozen teacher's probability-flow ODE supplies x_u and x_s from x_t, and the
// student g_phi (ConsistencyModel, initialised from the teacher's EMA weights) minimises
//   L = alpha * L_CTM + beta * L_DSM,
//   L_CTM = || f(x_s, s) - sg(f_target(x_u, u)) ||^2,   L_DSM = || f(x_t, t) - x0 ||^2.
// Validation writes the one-jump x0 error against the ground truth at several t to metrics.csv.
//
// As the teacher trainer: randomness keyed on (seed, step), atomic checkpoints, exact resume,
// NaN handling. A student checkpoint (kind "student") is self-contained: the student ("model"),
// its EMA ("ema", when distill.use_ema), the target network ("target", when target_decay > 0),
// the optimizer, the teacher's normalizer, the frozen teacher ("teacher", its EMA weights), the
// resolved config and the step; so resume and sampling need no other file.
#pragma once

#include <c10/core/Device.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "hcp/core/run_dir.h"
#include "hcp/data/dataset_settings.h"
#include "hcp/policy/policy_settings.h"
#include "hcp/train/distill_settings.h"
#include "hcp/train/teacher_trainer.h"

namespace hcp::train {

struct DistillInputs {
  data::DatasetSettings dataset;            ///< ground-truth actions and observations (x0, c)
  policy::DiffusionPolicySettings policy;   ///< must describe the teacher
  policy::SamplerSettings sampler;          ///< the experiment's sampler (t_s for the window)
  DistillSettings distill;
  c10::Device device{c10::kCPU};
  std::uint64_t seed = 0;
  RunDir run;               ///< where metrics.csv and checkpoints/ go (unless open_run is set)
  std::string config_yaml;  ///< resolved config, stored in every checkpoint
  std::filesystem::path teacher;      ///< teacher checkpoint (kind teacher); ignored on resume
  std::filesystem::path resume_from;  ///< student checkpoint to continue from; empty = fresh
  /// As TeacherTrainInputs::open_run: called once everything has loaded, before the first step.
  std::function<RunDir()> open_run;
};

struct DistillResult {
  std::int64_t start_step = 0;       ///< 0, or the step resumed from
  std::int64_t steps = 0;            ///< optimizer steps done at the end
  double last_loss = 0.0;            ///< mean total loss of the last logged interval
  std::vector<std::int64_t> val_times;       ///< grid indices of the validation
  std::vector<double> initial_val_x0_mse;    ///< one-jump x0 MSE per val time before training (fresh runs)
  std::vector<double> final_val_x0_mse;      ///< the same after the last step
  std::filesystem::path checkpoint;  ///< the final checkpoint (also published as student.ckpt)
};

DistillResult distill_student(const DistillInputs& inputs);

}  // namespace hcp::train
