// The sampler family (DESIGN §5-6): one interface, chosen by `sampler.type` through a registry
// keyed by that string and filled by an explicit register_builtin_samplers() (STYLE.md §3).
//
//   ddpm         N <= K ancestral teacher steps                                  NFE = N
//   ddim         N teacher steps with eta                                        NFE = N
//   hcp          N_s ancestral steps to t_s, then one student jump (Eq. 1)       NFE = N_s + 1
//   consistency  one student jump from t = T (the Consistency-Policy baseline)   NFE = 1
//   hcp_chain    hcp, then for each of `chain_times` a CTM gamma re-noising and
//                another jump                                                    NFE = N_s + 1 + m
//   hcp_ode      hcp's N_s ancestral steps, then the teacher's own deterministic
//                DDIM (eta = 0) from t_s down to 0: what a perfect student
//                returns (the ceiling)                                           NFE = N
//   hcp_denoise  hcp's N_s ancestral steps, then the teacher's x0_hat (Tweedie)
//                at t_s: what a pure denoiser returns (the floor)                NFE = N_s + 1
//
// A sampler works on normalized actions: it draws x_T ~ N(0, I) and every later noise from a CPU
// generator (so results do not depend on the device), runs without autograd, and returns the
// clean trajectory [B, T, Da]: a student jump's output is clipped to [-1, 1] (DESIGN §6); the
// teacher's chains clip x0_hat inside each step when the schedule's clip_sample is on (DP). The conditioning is computed once per action
// sequence by the caller (HybridPolicy): one vector for the teacher, one for the student.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/policy/consistency_model.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::policy {

/// Network evaluations of one action sequence, split by network.
struct SamplerNfe {
  int teacher = 0;  ///< teacher UNet evaluations
  int student = 0;  ///< student evaluations (jumps)
  int total() const { return teacher + student; }
};

/// The networks a sampler may use; `student` is null for the teacher-only samplers.
struct SamplerModels {
  DiffusionModel teacher{nullptr};     ///< the frozen eps-network (eval mode)
  ConsistencyModel student{nullptr};   ///< the consistency student (eval mode), optional
  DiffusionPolicySettings policy;      ///< horizon, action shape, noise schedule
  c10::Device device{c10::kCPU};       ///< where the networks live
};

/// What a sampler runs, scalar by scalar, for the TorchScript export that replays it
/// (hcp/export/). Every call draws noise_draws() N(0, I) tensors of [B, T, Da], in this order:
/// x_T, one per teacher step (used or not, as DiffusionPolicy draws them), one per chain time.
struct SamplerPlan {
  std::vector<diffusion::StepCoefficients> teacher_steps;  ///< the chain steps run, in order
  std::int64_t jump_timestep = -1;        ///< grid index t_s of the student's jump; -1: none
  std::vector<std::int64_t> chain_times;  ///< hcp_chain: the re-noising grid indices tau
  std::vector<double> chain_det_scale;    ///< per tau: sqrt(1 - gamma^2) sigma_tau
  std::vector<double> chain_noise_scale;  ///< per tau: gamma sigma_tau
  bool clamp_output = false;              ///< the result is clipped to [-1, 1]
  std::int64_t noise_draws() const {
    return 1 + static_cast<std::int64_t>(teacher_steps.size() + chain_times.size());
  }
};

/// Conditioning vectors of one batch, computed once per action sequence.
struct SamplerConditioning {
  torch::Tensor teacher;  ///< [B, G] from the teacher's encoder (undefined when unused)
  torch::Tensor student;  ///< [B, G] from the student's encoder (undefined when unused)
};

class Sampler {
 public:
  virtual ~Sampler() = default;
  /// Evaluations per action sequence (independent of the batch size).
  virtual SamplerNfe nfe() const = 0;
  /// The steps and scalars of one call (see SamplerPlan).
  virtual SamplerPlan plan() const = 0;
  /// The clean normalized trajectory x0 [B, T, Da]; `batch` = B. No autograd.
  virtual torch::Tensor sample(const SamplerConditioning& cond, std::int64_t batch,
                               at::Generator& generator) = 0;
};

/// Builds a sampler; throws ConfigError ("sampler.<key>: ...") for settings it cannot honour.
using SamplerFactory =
    std::function<std::unique_ptr<Sampler>(const SamplerModels&, const SamplerSettings&)>;

/// What other code needs to know of a sampler type without building it.
struct SamplerTraits {
  bool needs_student = false;  ///< it runs the consistency student
  bool has_switch = false;     ///< it leaves the teacher's chain at a t_s (switch_timestep())
};

class SamplerRegistry {
 public:
  /// Registers `type`; a second registration of the same type is a bug (hcp::Error).
  void add(const std::string& type, SamplerFactory factory, SamplerTraits traits);
  /// Throws ConfigError "sampler.type: unknown sampler 'x' (known: ...)".
  std::unique_ptr<Sampler> create(const SamplerModels& models, const SamplerSettings& settings) const;
  bool has(const std::string& type) const { return entries_.count(type) > 0; }
  /// Whether `type` needs a student checkpoint (ConfigError for an unknown type).
  bool needs_student(const std::string& type) const { return traits(type).needs_student; }
  /// The type's traits (ConfigError for an unknown type).
  const SamplerTraits& traits(const std::string& type) const { return entry(type).traits; }
  std::vector<std::string> types() const;

 private:
  struct Entry {
    SamplerFactory factory;
    SamplerTraits traits;
  };
  const Entry& entry(const std::string& type) const;
  std::map<std::string, Entry> entries_;
};

/// Adds ddpm, ddim, hcp, consistency, hcp_chain, hcp_ode and hcp_denoise.
void register_builtin_samplers(SamplerRegistry& registry);

/// The process-wide registry, filled with the builtin samplers on first use.
SamplerRegistry& sampler_registry();

/// The teacher's N-step inference chain shared by the samplers and DiffusionPolicy: runs chain
/// steps [first, first + count) of the N-step schedule (noise_scheduler.timestep_spacing) on x_t
/// [B, T, Da], each a DDPM ancestral step (or a DDIM step with `eta` when `ddim`), drawing one
/// N(0, I) per step from `generator` as DiffusionPolicy always has. Returns x at the timestep
/// after the last step run. No autograd.
struct TeacherChain {
  DiffusionModel teacher{nullptr};
  const diffusion::DdpmScheduler* ddpm = nullptr;
  const diffusion::DdimScheduler* ddim = nullptr;  ///< needed only with use_ddim
  std::int64_t num_inference_steps = 0;            ///< N (resolved, >= 1)
  bool use_ddim = false;
  double eta = 0.0;

  torch::Tensor run(torch::Tensor x, const torch::Tensor& cond, std::int64_t first,
                    std::int64_t count, at::Generator& generator);
  /// The scheduler's scalars of chain steps [first, first + count), as run() applies them.
  std::vector<diffusion::StepCoefficients> coefficients(std::int64_t first, std::int64_t count) const;
  /// The grid timestep x is at after `steps` chain steps (t_s of the hybrid sampler); -1 once
  /// the whole chain has run.
  std::int64_t timestep_after(std::int64_t steps) const;
};

/// N of a sampler: num_inference_steps, or K when it is 0.
std::int64_t resolved_inference_steps(const SamplerSettings& sampler,
                                      const diffusion::NoiseScheduleSettings& schedule);

/// t_s, the grid index where a sampler leaves the teacher's ancestral chain: the student's jump
/// (hcp, hcp_chain; consistency: K - 1) or the hand-over to the teacher's ODE / denoiser
/// (hcp_ode, hcp_denoise). N_s = 0 gives K - 1 (x_T is drawn there), N_s = N gives -1 (the
/// whole chain ran: no switch), and otherwise the chain's (N_s + 1)-th timestep. -1 for a type
/// without a switch (ddpm, ddim). The one definition for the samplers, distillation and the
/// pipeline. ConfigError ("sampler.prefix_steps: ...") for `auto` or a prefix longer than N.
std::int64_t switch_timestep(const SamplerSettings& sampler,
                             const diffusion::NoiseScheduleSettings& schedule);

/// N(0, I) of `shape` drawn on the CPU from `generator`, then moved to `device` (float32).
torch::Tensor cpu_randn(at::IntArrayRef shape, at::Generator& generator, c10::Device device);

}  // namespace hcp::policy
