// The distillation's targets, made once: the teacher's clipped DDIM trajectories (docs/method.md,
// "Targets: the teacher's trajectories"). Each trajectory starts where a sampler that uses the
// student starts its jump -- x_T, that sampler's own teacher steps (its DDPM prefix, and the
// affine relabel when it has one), drawn in the sampler's noise order -- and then follows the
// teacher's clipped DDIM over every grid step from the jump time t_j down to 0, clamped: exactly
// the hcp_ode ceiling of that sampler (with N = K). Every state x_t on the DDIM part has the
// trajectory's endpoint as its exact u = 0 target (the ceiling's map from x_t) and its later
// states x_u as exact inputs of bootstrapped (u > 0) pairs, so one trajectory of K NFE serves
// t_j + 1 training pairs instead of one pair per up to 8 NFE (Luhman & Luhman 2021 train on fixed
// (noise, DDIM output) pairs).
//
// Tensor contracts: states [N, L, T, Da] VP (L = the largest t_j + 1; row t holds x_t for
// t <= top[n]), endpoints [N, T, Da] clean and clamped, windows [N] int64 indices into the
// SequenceSampler the conditions were drawn from (the student re-encodes them with autograd).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/data/normalizer.h"
#include "hcp/data/sequence_sampler.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/policy_settings.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/distill_settings.h"
#include "hcp/train/training_data.h"

namespace hcp::train {

/// The plan of the hcp_ode twin of `jumping`: its teacher steps (prefix, relabel), then the
/// teacher's clipped DDIM over every grid step from its jump time to 0, clamped. Its jump time
/// must be >= 0 (hcp::Error otherwise).
policy::SamplerPlan ode_twin(const policy::SamplerPlan& jumping,
                             const diffusion::NoiseScheduleSettings& schedule);

/// One batch of trajectories of `twin` (an ode_twin) with conditioning `cond`: every state of the
/// DDIM part by grid index ([B, t_j + 1, T, Da], row t = x_t) and the clamped endpoint. The noise
/// comes from `noise` in the plan's order, so with draws_from(g) it is exactly what the
/// sampler's run from the same generator computes.
struct TrajectoryBatch {
  torch::Tensor states;    ///< [B, t_j + 1, T, Da]
  torch::Tensor endpoint;  ///< [B, T, Da]
};
TrajectoryBatch run_trajectories(const policy::Sampler& twin, std::int64_t jump_time,
                                 const torch::Tensor& cond, std::int64_t batch,
                                 const policy::Sampler::NoiseSource& noise);

/// The teacher's clipped DDIM over every grid step from x_t (VP, at grid index t for every sample)
/// to 0, clamped: the ceiling's map, the target of a jump from x_t. No autograd.
torch::Tensor teacher_ode_endpoint(const policy::DiffusionModel& teacher,
                                   const policy::DiffusionPolicySettings& policy,
                                   const torch::Tensor& x_t, std::int64_t t,
                                   const torch::Tensor& cond);

/// Where the cache's trajectories start: the plan of a sampler that jumps (its jump times are
/// trained), under a label for the log.
struct TrajectorySource {
  policy::SamplerPlan plan;
  std::string label;
};

struct TrajectoryCacheSpec {
  std::int64_t trajectories = 0;  ///< in all, split evenly over the sources (each >= 1)
  std::int64_t batch = 256;       ///< trajectories per generation batch
  std::uint64_t seed = 0;         ///< runtime.seed: the draws are keyed on (seed, chunk)
  c10::Device device{c10::kCPU};
};

/// Training pairs of one step, all [B, ...] on the device (times on the CPU).
struct TrajectoryPairs {
  std::vector<std::int64_t> windows;  ///< the conditions' window indices
  torch::Tensor t, u;                 ///< [B] int64 grid indices, u < t
  torch::Tensor x_t, x_u;             ///< [B, T, Da] VP states on the trajectory (x_u at u)
  torch::Tensor endpoint;             ///< [B, T, Da] the trajectory's clamped endpoint
};

class TeacherTrajectories {
 public:
  /// Runs spec.trajectories trajectories of the teacher (eval, frozen), conditions drawn from
  /// `windows`. Logs the time it took.
  TeacherTrajectories(const TrajectoryCacheSpec& spec, const data::SequenceSampler& windows,
                      const policy::PolicyShape& shape,
                      const policy::DiffusionPolicySettings& policy,
                      const data::Normalizer& normalizer, const policy::DiffusionModel& teacher,
                      const std::vector<TrajectorySource>& sources);

  /// `batch` pairs: a trajectory uniformly, then with probability window_share t in
  /// [tau - w, tau] for one of its source's jump times tau (equally likely; w =
  /// window_half_width), else t uniform on 1..t_j; u = 0 with probability to_zero_share, else
  /// t - n, n ~ U{1..min(max_gap, t - 1)}. Every draw from `g`; `shard` keeps this rank's rows.
  TrajectoryPairs draw(const DistillSettings& settings, std::int64_t batch, at::Generator& g,
                       const BatchShard& shard = {}) const;

  std::int64_t size() const { return static_cast<std::int64_t>(windows_.size()); }
  /// Seconds the trajectories took, and the teacher evaluations per trajectory (mean).
  double seconds() const { return seconds_; }
  double nfe_per_trajectory() const { return nfe_per_trajectory_; }

 private:
  torch::Tensor states_;                                 ///< [N, L, T, Da]
  torch::Tensor endpoints_;                              ///< [N, T, Da]
  std::vector<std::int64_t> windows_;                    ///< [N]
  std::vector<int> source_of_;                           ///< [N]
  std::vector<std::int64_t> top_;                        ///< [N] t_j of the trajectory's source
  std::vector<std::vector<std::int64_t>> source_jumps_;  ///< per source: its jump times
  double seconds_ = 0;
  double nfe_per_trajectory_ = 0;
};

}  // namespace hcp::train
