// The sampler family (docs/method.md, "Samplers"): every way of turning noise into an action
// trajectory, chosen by `sampler.type`. A sampler type is a plan builder: from the models and
// its settings it writes a SamplerPlan (the teacher's chain steps it runs, the student's jump at
// t_s, CTM re-noisings), and one executor runs every plan, eagerly here (Sampler::sample) and as
// TorchScript in the exported archive (hcp/exporting/policy_export.cpp), so the export is the only
// twin of this loop. Each type lives in its own file under hcp/policy/samplers/ with its own
// settings section, registered by one line in samplers/builtin_samplers.cpp
// (docs/architecture.md, "How to add a sampler").
//
// The types and their NFE are listed by `hcp export --help` (from the registry's traits) and
// described in docs/method.md, "Samplers".
//
// A sampler works on normalized actions: it draws x_T ~ N(0, I) and every later noise from a CPU
// generator (so results do not depend on the device), runs without autograd, and returns the
// clean trajectory [B, T, Da]. A student jump's output is clipped to [-1, 1]; the teacher's steps
// clip x0_hat inside each step when the schedule's clip_sample is on (as Diffusion Policy does).
// The conditioning is computed once per action sequence by the caller (HybridPolicy): one vector
// for the teacher, one for the student.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddim_scheduler.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/diffusion/sigma_schedule.h"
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

/// Sets the weights' precision of the batch-1 kernels (policy.unet.weights, models/conv_impl.h)
/// in the teacher's and the student's UNets; bf16 is for inference only.
void set_weight_precision(const SamplerModels& models, models::WeightPrecision weights);

/// What a sampler runs, scalar by scalar: the one description of the loop that Sampler::sample
/// executes and the TorchScript export replays. Every call draws noise_draws() N(0, I) tensors of
/// [B, T, Da], in this order: x_T, one per teacher step (used or not), one per chain time.
struct SamplerPlan {
  std::vector<diffusion::StepCoefficients> teacher_steps;  ///< the chain steps run, in order
  std::int64_t jump_timestep = -1;        ///< grid index t_s of the student's jump; -1: none
  std::vector<std::int64_t> chain_times;  ///< hcp_chain: the re-noising grid indices tau
  std::vector<double> chain_det_scale;    ///< per tau: sqrt(1 - gamma^2) sigma_tau
  std::vector<double> chain_noise_scale;  ///< per tau: gamma sigma_tau
  bool clamp_output = false;              ///< the result is clipped to [-1, 1]
  /// sampler.relabel_to took effect: the switch time before the relabel (-1: none). The plan's
  /// jump (or hand-over) is then at the relabelled time, and its last teacher step carries the
  /// relabel (hcp/diffusion/affine_relabel.h).
  std::int64_t relabelled_from = -1;

  /// The grid indices the student jumps from, in order: the jump at t_s, then each chain time
  /// (distillation trains exactly these; empty for a teacher-only plan).
  std::vector<std::int64_t> jump_times() const {
    std::vector<std::int64_t> out;
    if (jump_timestep < 0) return out;
    out.push_back(jump_timestep);
    out.insert(out.end(), chain_times.begin(), chain_times.end());
    return out;
  }

  std::int64_t noise_draws() const {
    return 1 + static_cast<std::int64_t>(teacher_steps.size() + chain_times.size());
  }
  /// Teacher steps, and student jumps (the first one plus one per chain time).
  SamplerNfe nfe() const {
    return {static_cast<int>(teacher_steps.size()),
            jump_timestep < 0 ? 0 : 1 + static_cast<int>(chain_times.size())};
  }
};

/// Conditioning vectors of one batch, computed once per action sequence.
struct SamplerConditioning {
  torch::Tensor teacher;  ///< [B, G] from the teacher's encoder (undefined when unused)
  torch::Tensor student;  ///< [B, G] from the student's encoder (undefined when unused)
};

/// One sampler: the models and the plan its type wrote. Built by SamplerRegistry::create.
class Sampler {
 public:
  Sampler(SamplerModels models, SamplerPlan plan);
  /// Evaluations per action sequence (independent of the batch size).
  SamplerNfe nfe() const { return plan_.nfe(); }
  /// The steps and scalars of one call.
  const SamplerPlan& plan() const { return plan_; }
  /// Runs the plan: x_T, the teacher steps (diffusion::apply_step), the jump and the chain.
  /// Returns the clean normalized trajectory x0 [B, T, Da]; `batch` = B. No autograd. The
  /// noise is drawn from `generator` on the CPU: run() with draws_from(generator, batch).
  torch::Tensor sample(const SamplerConditioning& cond, std::int64_t batch,
                       at::Generator& generator) const;

  /// The k-th N(0, I) draw of one call (k = 0 .. plan().noise_draws() - 1, asked for in that
  /// order), noise_shape(B) on the models' device.
  using NoiseSource = std::function<torch::Tensor(std::int64_t k)>;
  /// Called with the state x before teacher step i (i = 0 .. teacher_steps.size() - 1) and once
  /// more after the last one (i = teacher_steps.size(): what the jump starts from).
  using StepObserver = std::function<void(std::size_t i, const torch::Tensor& x)>;
  /// The plan's loop with its noise from `noise`: what sample() and the CUDA-graph replay
  /// (cuda_graph_sampler.h, whose draws are slices of a static buffer) both run. `observe`, when
  /// set, sees every state of the teacher's steps (the distillation's trajectories record them).
  torch::Tensor run(const SamplerConditioning& cond, std::int64_t batch, const NoiseSource& noise,
                    const StepObserver& observe = {}) const;
  /// [B, T, Da]: the shape of x_T and of every noise draw.
  std::vector<std::int64_t> noise_shape(std::int64_t batch) const;
  /// The noise source of sample(): each draw cpu_randn(noise_shape(batch), generator, device).
  NoiseSource draws_from(at::Generator& generator, std::int64_t batch) const;
  const SamplerModels& models() const { return models_; }

 private:
  SamplerModels models_;
  SamplerPlan plan_;
};

/// What a sampler type's plan builder has to hand: the models, the common settings, the
/// teacher's schedulers and the checked chain length N.
class SamplerContext {
 public:
  /// ConfigError "sampler.num_inference_steps: ..." for N > K.
  SamplerContext(const SamplerModels& models, const SamplerSettings& settings);

  const SamplerModels& models() const { return models_; }
  const SamplerSettings& settings() const { return settings_; }
  const diffusion::DdpmScheduler& ddpm() const { return ddpm_; }
  const diffusion::SigmaSchedule& sigmas() const { return sigmas_; }  ///< the teacher's grid
  std::int64_t train_timesteps() const { return ddpm_.num_train_timesteps(); }  ///< K
  std::int64_t chain_length() const { return chain_length_; }                   ///< N

  /// The scalars of steps [first, first + count) of the N-step chain: DDPM ancestral steps, or
  /// DDIM steps with `eta` when `ddim`.
  std::vector<diffusion::StepCoefficients> chain_steps(std::int64_t first, std::int64_t count,
                                                       bool ddim = false, double eta = 0.0) const;
  /// N_s (sampler.prefix_steps; ConfigError for `auto`, which only `hcp run` resolves).
  std::int64_t prefix() const { return settings_.prefix_steps.resolved("sampler"); }
  /// switch_timestep() of these settings.
  std::int64_t switch_timestep() const;
  /// x0_hat at grid index t as a chain step: x_prev = 1 * x0_hat + 0 * eps, no noise.
  diffusion::StepCoefficients denoise_step(std::int64_t t) const;
  /// Where `plan` (whose teacher_steps are the prefix so far) leaves the ancestral chain: the
  /// switch time t_s, or, when sampler.relabel_to = t_c >= 0 and t_s > t_c, t_c after the affine
  /// relabel, folded into the prefix's last step (or added as one teacher step at t_s when there
  /// is no prefix) and recorded in plan.relabelled_from. -1: the prefix is the whole chain.
  std::int64_t hand_over(SamplerPlan& plan) const;
  /// The teacher's clipped DDIM (eta = 0) over every grid step from t down to 0: the
  /// probability-flow ODE that hcp_ode and the distillation targets follow after a relabel.
  std::vector<diffusion::StepCoefficients> ode_to_zero(std::int64_t t) const {
    return ddim_.ode_steps_to_zero(t);
  }
  /// ConfigError "sampler.type: 'x' needs a consistency student ..." when there is none.
  void require_student() const;
  /// ConfigError "sampler.<key>: <message>".
  ConfigError error(const std::string& key, const std::string& message) const;

 private:
  const SamplerModels& models_;
  const SamplerSettings& settings_;
  diffusion::DdpmScheduler ddpm_;
  diffusion::DdimScheduler ddim_;
  diffusion::SigmaSchedule sigmas_;
  std::int64_t chain_length_ = 0;
};

/// Where a type leaves the teacher's ancestral chain (see switch_timestep()).
enum class SwitchPoint {
  none,          ///< it runs a whole teacher chain (ddpm, ddim)
  after_prefix,  ///< after sampler.prefix_steps steps (hcp, hcp_chain, hcp_ode, hcp_denoise)
  top,           ///< at t = T, before any step (consistency)
};

/// What other code needs to know of a sampler type without building it.
struct SamplerTraits {
  std::string summary;         ///< one line for help texts: what it runs and its NFE
  bool needs_student = false;  ///< it runs the consistency student
  SwitchPoint switch_point = SwitchPoint::none;
  bool has_switch() const { return switch_point != SwitchPoint::none; }
};

/// The settings a sampler type reads beside the common keys, for types that read none.
struct NoSamplerOptions {};
template <class V>
void visit_fields(V&, NoSamplerOptions&) {}

/// A type's plan builder: throws ConfigError ("sampler.<key>: ...") for settings it cannot honour.
template <class Options>
using PlanBuilder = std::function<SamplerPlan(const SamplerContext&, const Options&)>;

class SamplerRegistry {
 public:
  /// Registers `type` with its own settings struct `Options` (a visit_fields struct, read from
  /// the section sampler.<type> beside type, num_inference_steps and prefix_steps). A second
  /// registration of the same type is a bug (hcp::Error).
  template <class Options>
  void add(const std::string& type, SamplerTraits traits, PlanBuilder<Options> build) {
    Entry e;
    e.traits = std::move(traits);
    e.build = [type, build = std::move(build)](const SamplerContext& c, const TypedSections& s) {
      return build(c, s.get<Options>(type));
    };
    add_entry(type, std::move(e), [&type](SectionTypes& sections) { sections.add<Options>(type); });
  }

  /// Throws ConfigError "sampler.type: unknown sampler 'x' (known: ...)", or the type's own.
  std::unique_ptr<Sampler> create(const SamplerModels& models, const SamplerSettings& settings) const;
  /// The plan `settings` would run, without networks (models.policy is all it reads): what
  /// the pipeline and distillation ask for the jump times. The same errors as create().
  SamplerPlan plan(const SamplerModels& models, const SamplerSettings& settings) const;
  bool has(const std::string& type) const { return entries_.count(type) > 0; }
  /// Whether `type` needs a student checkpoint (ConfigError for an unknown type).
  bool needs_student(const std::string& type) const { return traits(type).needs_student; }
  /// The type's traits (ConfigError for an unknown type).
  const SamplerTraits& traits(const std::string& type) const { return entry(type).traits; }
  std::vector<std::string> types() const;
  /// "  ddpm         N <= K ancestral teacher steps ...": one line per type, for help texts.
  std::string help() const;

  /// The section structs of the registered types (hcp/core/typed_sections.h).
  const SectionTypes& sections() const { return sections_; }

 private:
  struct Entry {
    SamplerTraits traits;
    std::function<SamplerPlan(const SamplerContext&, const TypedSections&)> build;
  };
  void add_entry(const std::string& type, Entry entry,
                 const std::function<void(SectionTypes&)>& add_section);
  const Entry& entry(const std::string& type) const;
  std::map<std::string, Entry> entries_;
  SectionTypes sections_;
};

/// Adds every sampler under hcp/policy/samplers/ (one line each, samplers/builtin_samplers.cpp).
void register_builtin_samplers(SamplerRegistry& registry);

/// The process-wide registry, filled with the builtin samplers on first use. Tests may add types.
SamplerRegistry& sampler_registry();

/// The plan of `sampler` under `policy`'s schedule and shapes, without networks
/// (SamplerRegistry::plan): its jump times, teacher steps and relabel.
SamplerPlan sampler_plan(const SamplerSettings& sampler, const DiffusionPolicySettings& policy);

/// ConfigError "sampler.type: 'hcp' needs a consistency student ..." when `type` needs one
/// (SamplerTraits::needs_student) and none is given: the one check of the samplers and of
/// load_policy (policy_loader.h), before any checkpoint is read.
void check_student_given(const std::string& type, bool student_given);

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
