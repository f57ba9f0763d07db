// Consistency distillation (`hcp distill`; the paper's Sec. IV-B, Eqs. 6-10 as docs/method.md
// reads them): the student g_phi (ConsistencyModel, initialised from the teacher's EMA
// weights) learns to jump from x_t at the times it will be used from (windows around the
// experiment's jump times) to the end of the frozen teacher's probability-flow ODE from the same
// x_t, which is the ceiling's map (hcp_ode from x_t); the pairs come from the teacher's
// trajectories, made once from the samplers' own starts (teacher_trajectories.h), and the loss
// is ConsistencyLoss (consistency_loss.h): L = alpha L_CTM + beta L_DSM.
// Validation writes the one-jump error against that ODE endpoint (the teacher's own answer) at
// several t to metrics.csv, beside the teacher's one-step denoiser's error (the floor).
//
// As the teacher trainer (the same loop, training_loop.h): randomness keyed on (seed, step),
// atomic checkpoints, exact resume, NaN handling. A student checkpoint (kind "student") is
// self-contained: the student ("model"), its EMA ("ema", when distill.use_ema), the target
// network ("target", when target_decay > 0), the optimizer, the teacher's normalizer, the frozen
// teacher ("teacher", its EMA weights), the resolved config and the step; so resume and sampling
// need no other file.
#pragma once

#include <c10/core/Device.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hcp/core/run_dir.h"
#include "hcp/data/dataset_settings.h"
#include "hcp/policy/policy_settings.h"
#include "hcp/train/distill_settings.h"
#include "hcp/train/teacher_trainer.h"

namespace hcp::distributed {
class ProcessGroup;
}

namespace hcp::train {

struct DistillInputs {
  data::DatasetSettings dataset;            ///< ground-truth actions and observations (x0, c)
  policy::DiffusionPolicySettings policy;   ///< must describe the teacher
  policy::SamplerSettings sampler;  ///< the experiment's sampler (its jumps when jump_samplers and
                                    ///< distill.jump_times are empty)
  /// The samplers the student serves (hcp run: every student row of the task, `auto` resolved):
  /// their plans' jump times are the windows' centres when distill.jump_times is empty, and
  /// their plans' starts are where the teacher's trajectories begin (targets: trajectories).
  /// Empty: {sampler}.
  std::vector<policy::SamplerSettings> jump_samplers;
  DistillSettings distill;
  c10::Device device{c10::kCPU};
  std::uint64_t seed = 0;
  RunDir run;               ///< where metrics.csv and checkpoints/ go (unless open_run is set)
  std::string config_yaml;  ///< resolved config, stored in every checkpoint
  std::filesystem::path teacher;      ///< teacher checkpoint (kind teacher); ignored on resume
  std::filesystem::path resume_from;  ///< student checkpoint to continue from; empty = fresh
  /// As TeacherTrainInputs::open_run: called once everything has loaded, before the first step.
  std::function<RunDir()> open_run;
  /// Data-parallel training (hcp/train/data_parallel.h): the ranks' group, null for one process.
  std::shared_ptr<distributed::ProcessGroup> group;
  bool dist_verify = false;  ///< runtime.dist_verify
};

struct DistillResult {
  std::int64_t start_step = 0;       ///< 0, or the step resumed from
  std::int64_t steps = 0;            ///< optimizer steps done at the end
  double last_loss = 0.0;            ///< mean total loss of the last logged interval
  std::vector<std::int64_t> jump_times;      ///< the window centres trained for (t_sampling: windows)
  std::vector<std::int64_t> val_times;       ///< grid indices of the validation
  /// Per val time: MSE of the clipped one-jump output against the clipped endpoint of the
  /// teacher's DDIM ODE from the same x_t over every grid step (the teacher's own answer).
  std::vector<double> initial_val_ode_mse;   ///< before training (fresh runs)
  std::vector<double> final_val_ode_mse;     ///< after the last step
  std::vector<double> denoiser_ode_mse;      ///< the teacher's x0_hat (Tweedie) against the same endpoint: the floor
  std::int64_t trajectories = 0;             ///< targets: trajectories: how many were made
  double trajectory_seconds = 0;             ///< and the time they took
  std::filesystem::path checkpoint;  ///< the final checkpoint (also published as student.ckpt)
};

DistillResult distill_student(const DistillInputs& inputs);

/// The window centres of a distillation: distill.jump_times, or else every jump time the
/// samplers' plans declare (SamplerPlan::jump_times: the jump, after a relabel, and each chain
/// time); ConfigError when none jumps and t_sampling is windows; empty for t_sampling: uniform with
/// no jump_times. Sorted, distinct.
std::vector<std::int64_t> resolved_jump_times(const DistillSettings& distill,
                                              const std::vector<policy::SamplerSettings>& samplers,
                                              const policy::DiffusionPolicySettings& policy);

}  // namespace hcp::train
