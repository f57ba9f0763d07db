// The distillation's validation (docs/method.md, "Validation"): the student's one jump against the
// teacher's own answer. For each validation time k, fixed batches of windows are noised to x_k
// once; their reference is the ceiling's map from x_k, the teacher's clipped DDIM over every grid
// step down to 0, clamped (teacher_ode_endpoint: what hcp_ode returns from x_k, the target the
// distillation trains on), and the floor is the teacher's one-step clipped x0_hat.
//
// Tensor contracts: the cached x_k, x0 and endpoints are [B, T, Da] on the training device.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/core/metric.h"
#include "hcp/data/normalizer.h"
#include "hcp/data/sequence_sampler.h"
#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/sigma_schedule.h"
#include "hcp/policy/consistency_model.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/policy_settings.h"
#include "hcp/train/distill_settings.h"

namespace hcp::train {

/// Where the validation batches come from and how many.
struct DistillValidationSpec {
  std::vector<std::int64_t> times;  ///< grid indices k
  std::int64_t batches = 4;         ///< fixed batches (generators seeded by (seed, "distill.val", b))
  std::int64_t batch_size = 64;
  std::uint64_t seed = 0;
  c10::Device device{c10::kCPU};
  /// targets: forward: the teacher's ODE of the forward targets (solver, at most ode_steps steps),
  /// whose u = 0 target from x_k is scored against the ceiling's map (target_ode_mse_t<k>).
  /// Unset (targets: trajectories): the targets are the ceiling's map itself.
  const DistillSettings* forward_targets = nullptr;
};

/// Per validation time, means over the batches.
struct DistillScores {
  std::vector<double> ode;  ///< MSE(clip(g(x_k, k)), the teacher's clipped ODE endpoint)
  std::vector<double> x0;   ///< MSE(clip(g(x_k, k)), x0): information only (minimised by E[x0 | x_k])
};

class DistillValidation {
 public:
  /// Draws the batches and computes the endpoints and the denoiser's scores once (no autograd).
  DistillValidation(const DistillValidationSpec& spec, const data::SequenceSampler& windows,
                    const policy::PolicyShape& shape, const policy::DiffusionPolicySettings& policy,
                    const data::Normalizer& normalizer, policy::DiffusionModel teacher);

  /// The scores of `student` (put in eval mode for the call, its mode restored after).
  DistillScores score(policy::ConsistencyModel& student) const;
  /// The teacher's one-step x0_hat against the same endpoints, per time: the floor.
  const std::vector<double>& denoiser_ode_mse() const { return denoiser_; }
  /// targets: forward: the MSE of the clamped training target from x_k to the ceiling's endpoint
  /// (empty with targets: trajectories, where they are the same map, tested).
  const std::vector<double>& target_ode_mse() const { return target_; }
  const std::vector<std::int64_t>& times() const { return spec_.times; }
  /// metrics.csv columns val_ode_mse_t<k>, val_x0_mse_t<k> (and denoiser_ode_mse_t<k>).
  std::vector<Metric> row(const DistillScores& scores, bool with_denoiser) const;

 private:
  struct Case {
    policy::ObsBatch obs;
    torch::Tensor x0, x_t, endpoint;
    size_t time = 0;  // index into spec_.times
  };
  DistillValidationSpec spec_;
  diffusion::SigmaSchedule sigmas_;
  std::vector<Case> cases_;
  std::vector<double> denoiser_;
  std::vector<double> target_;
};

}  // namespace hcp::train
