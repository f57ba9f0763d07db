// The sampler registry, the plan executor and the shared definitions of sampler.h. The sampler
// types themselves live under hcp/policy/samplers/.
#include "hcp/policy/sampler.h"

#include <algorithm>
#include <cmath>

#include "hcp/core/text.h"
#include "hcp/diffusion/affine_relabel.h"
#include "hcp/diffusion/apply_step.h"

namespace hcp::policy {

torch::Tensor cpu_randn(at::IntArrayRef shape, at::Generator& generator, c10::Device device) {
  return torch::randn(shape, generator, torch::kFloat32).to(device);
}

std::int64_t resolved_inference_steps(const SamplerSettings& sampler,
                                      const diffusion::NoiseScheduleSettings& schedule) {
  return sampler.num_inference_steps > 0 ? sampler.num_inference_steps
                                         : schedule.num_train_timesteps;
}

std::int64_t switch_timestep(const SamplerSettings& s,
                             const diffusion::NoiseScheduleSettings& schedule) {
  const std::int64_t K = schedule.num_train_timesteps;
  const SwitchPoint point = sampler_registry().traits(s.type).switch_point;
  if (point == SwitchPoint::top) return K - 1;  // t = T: the top of the training grid
  if (point == SwitchPoint::none) return -1;
  const std::int64_t N = resolved_inference_steps(s, schedule);
  const std::int64_t prefix = s.prefix_steps.resolved("sampler");
  if (prefix > N) {
    throw ConfigError("sampler.prefix_steps: " + std::to_string(prefix) + " exceeds the " +
                      std::to_string(N) + " steps of the teacher's chain");
  }
  if (prefix == 0) return K - 1;
  if (prefix == N) return -1;
  return diffusion::DdpmScheduler(schedule).inference_timesteps(N)[static_cast<size_t>(prefix)];
}

// ---- the plan executor ------------------------------------------------------------------------
Sampler::Sampler(SamplerModels models, SamplerPlan plan)
    : models_(std::move(models)), plan_(std::move(plan)) {
  HCP_CHECK(models_.teacher, "a sampler needs the teacher model");
  HCP_CHECK(plan_.jump_timestep < 0 || models_.student, "a plan that jumps needs the student");
  HCP_CHECK(plan_.chain_times.size() == plan_.chain_det_scale.size() &&
                plan_.chain_times.size() == plan_.chain_noise_scale.size(),
            "a sampler plan needs one det and one noise scale per chain time");
}

std::vector<std::int64_t> Sampler::noise_shape(std::int64_t batch) const {
  return {batch, models_.policy.horizon, models_.teacher->shape().action_dim};
}

Sampler::NoiseSource Sampler::draws_from(at::Generator& g, std::int64_t batch) const {
  return [&g, shape = noise_shape(batch), device = models_.device](std::int64_t) {
    return cpu_randn(shape, g, device);
  };
}

torch::Tensor Sampler::sample(const SamplerConditioning& cond, std::int64_t batch,
                              at::Generator& g) const {
  return run(cond, batch, draws_from(g, batch));
}

// x_T; each teacher step eps = eps_theta(x_t, t, c), x = apply_step(...); then, when the plan
// jumps, x0 = g(x_{t_s}, t_s, c) (Eq. 1) and for each chain time tau CTM's gamma-sampling (Kim et
// al. 2024, Alg. 2, with the student's x0 as the jump to 0), in the VE domain:
//   x_tau = x0 + sqrt(1 - gamma^2) sigma_tau eps_det + gamma sigma_tau z,
//   eps_det = (x_prev - x0) / sigma_prev,  then x0 = g(x_tau, tau, c).
// The noise draws follow SamplerPlan's order; the export's sample() runs the same loop.
torch::Tensor Sampler::run(const SamplerConditioning& cond, std::int64_t batch,
                           const NoiseSource& noise, const StepObserver& observe) const {
  torch::NoGradGuard no_grad;
  DiffusionModel teacher = models_.teacher;  // handles: the networks' forward is not const
  ConsistencyModel student = models_.student;
  const auto index_options = torch::TensorOptions().dtype(torch::kInt64).device(models_.device);
  std::int64_t draw = 0;
  torch::Tensor x = noise(draw++);
  for (size_t i = 0; i < plan_.teacher_steps.size(); ++i) {
    const diffusion::StepCoefficients& c = plan_.teacher_steps[i];
    if (observe) observe(i, x);
    const torch::Tensor timestep = torch::full({batch}, c.timestep, index_options);
    const torch::Tensor eps = teacher->predict_eps(x, timestep, cond.teacher);
    x = diffusion::apply_step(c, x, eps, noise(draw++));
  }
  if (observe) observe(plan_.teacher_steps.size(), x);
  if (plan_.jump_timestep < 0) return plan_.clamp_output ? x.clamp(-1.0, 1.0) : x;

  const diffusion::SigmaSchedule& sigmas = student->sigmas();
  const std::int64_t t_s = plan_.jump_timestep;
  torch::Tensor x0 = student->jump_from_vp(x, t_s, cond.student).clamp(-1.0, 1.0);
  torch::Tensor x_ve = sigmas.to_ve(x, t_s);
  std::int64_t previous = t_s;
  for (size_t j = 0; j < plan_.chain_times.size(); ++j) {
    const std::int64_t tau = plan_.chain_times[j];
    const torch::Tensor eps_det = (x_ve - x0) / sigmas.sigma(previous);
    x_ve = x0 + plan_.chain_det_scale[j] * eps_det + plan_.chain_noise_scale[j] * noise(draw++);
    x0 = student->forward_at(x_ve, tau, cond.student).clamp(-1.0, 1.0);
    previous = tau;
  }
  return x0;
}

// ---- what a plan builder has to hand
// -------------------------------------------------------------
SamplerContext::SamplerContext(const SamplerModels& models, const SamplerSettings& settings)
    : models_(models),
      settings_(settings),
      ddpm_(models.policy.noise_scheduler),
      ddim_(models.policy.noise_scheduler),
      sigmas_(ddpm_) {
  const std::int64_t K = train_timesteps();
  chain_length_ = resolved_inference_steps(settings_, models_.policy.noise_scheduler);
  if (chain_length_ > K) {
    throw error("num_inference_steps", std::to_string(chain_length_) + " exceeds the " +
                                           std::to_string(K) +
                                           " training steps of the noise scheduler");
  }
  if (settings_.relabel_to < -1 || settings_.relabel_to > K - 2) {
    throw error("relabel_to", std::to_string(settings_.relabel_to) +
                                  " is not -1 (off) or a grid index in [0, " +
                                  std::to_string(K - 2) +
                                  "] below the top of the K = " + std::to_string(K) + " grid");
  }
}

std::vector<diffusion::StepCoefficients> SamplerContext::chain_steps(std::int64_t first,
                                                                     std::int64_t count, bool ddim,
                                                                     double eta) const {
  const std::vector<std::int64_t> timesteps = ddpm_.inference_timesteps(chain_length_);
  const std::int64_t last =
      std::min<std::int64_t>(first + count, static_cast<std::int64_t>(timesteps.size()));
  std::vector<diffusion::StepCoefficients> out;
  for (std::int64_t i = first; i < last; ++i) {
    const std::int64_t t = timesteps[static_cast<size_t>(i)];
    out.push_back(ddim ? ddim_.step_coefficients(t, chain_length_, eta)
                       : ddpm_.step_coefficients(t, chain_length_));
  }
  return out;
}

std::int64_t SamplerContext::switch_timestep() const {
  return policy::switch_timestep(settings_, models_.policy.noise_scheduler);
}

diffusion::StepCoefficients SamplerContext::denoise_step(std::int64_t t) const {
  const double ac = ddpm_.alpha_cumprod(t);
  diffusion::StepCoefficients c;
  c.timestep = t;
  c.eps_scale = std::sqrt(1.0 - ac);
  c.x0_divisor = std::sqrt(ac);
  c.clip = ddpm_.settings().clip_sample;
  c.x0_weight = 1.0;
  c.carry_weight = 0.0;
  c.carry_eps = true;
  c.add_noise = false;
  return c;
}

std::int64_t SamplerContext::hand_over(SamplerPlan& plan) const {
  const std::int64_t t_s = switch_timestep();
  const std::int64_t t_c = settings_.relabel_to;
  if (t_s < 0 || t_c < 0 || t_s <= t_c) return t_s;
  const diffusion::AffineRelabel relabel = diffusion::affine_relabel(ddpm_, t_s, t_c);
  if (plan.teacher_steps.empty()) {
    plan.teacher_steps.push_back(diffusion::relabel_step(ddpm_, relabel));
  } else {
    plan.teacher_steps.back() = diffusion::then_relabel(plan.teacher_steps.back(), relabel);
  }
  plan.relabelled_from = t_s;
  return t_c;
}

void SamplerContext::require_student() const {
  check_student_given(settings_.type, static_cast<bool>(models_.student));
}

ConfigError SamplerContext::error(const std::string& key, const std::string& message) const {
  return ConfigError("sampler." + key + ": " + message);
}

// ---- the registry ------------------------------------------------------------------------------
void SamplerRegistry::add_entry(const std::string& type, Entry entry,
                                const std::function<void(SectionTypes&)>& add_section) {
  HCP_CHECK(!entries_.count(type), "sampler type '" << type << "' registered twice");
  entries_[type] = std::move(entry);
  add_section(sections_);
}

const SamplerRegistry::Entry& SamplerRegistry::entry(const std::string& type) const {
  const auto it = entries_.find(type);
  if (it == entries_.end()) {
    throw ConfigError("sampler.type: unknown sampler '" + type +
                      "' (known: " + join(types(), ", ") + ")");
  }
  return it->second;
}

std::unique_ptr<Sampler> SamplerRegistry::create(const SamplerModels& models,
                                                 const SamplerSettings& settings) const {
  const Entry& e = entry(settings.type);
  const SamplerContext context(models, settings);
  if (e.traits.needs_student) context.require_student();
  return std::make_unique<Sampler>(models, e.build(context, settings.sections));
}

SamplerPlan SamplerRegistry::plan(const SamplerModels& models,
                                  const SamplerSettings& settings) const {
  const Entry& e = entry(settings.type);
  return e.build(SamplerContext(models, settings), settings.sections);
}

SamplerPlan sampler_plan(const SamplerSettings& sampler, const DiffusionPolicySettings& policy) {
  SamplerModels models;
  models.policy = policy;
  return sampler_registry().plan(models, sampler);
}

std::vector<std::string> SamplerRegistry::types() const {
  std::vector<std::string> out;
  for (const auto& [type, e] : entries_) out.push_back(type);
  return out;
}

std::string SamplerRegistry::help() const {
  std::size_t width = 0;
  for (const auto& [type, e] : entries_) width = std::max(width, type.size());
  std::string out;
  for (const auto& [type, e] : entries_) {
    out += "  " + type + std::string(width + 2 - type.size(), ' ') + e.traits.summary + "\n";
  }
  return out;
}

SamplerRegistry& sampler_registry() {
  static SamplerRegistry registry = [] {
    SamplerRegistry r;
    register_builtin_samplers(r);
    return r;
  }();
  return registry;
}

void visit_sampler_sections(SettingsReader& reader, SamplerSettings& settings) {
  const SamplerRegistry& registry = sampler_registry();
  if (!registry.has(settings.type)) {
    reader.fail("type", "unknown sampler '" + settings.type +
                            "' (known: " + join(registry.types(), ", ") + ")");
  }
  registry.sections().read(reader, settings.sections, settings.type);
}

void visit_sampler_sections(SettingsWriter& writer, SamplerSettings& settings) {
  sampler_registry().sections().write(writer, settings.sections);
}

std::string sampler_key_yaml(const SamplerSettings& sampler) {
  SamplerSettings copy = sampler;  // the writer takes its values by reference
  SettingsWriter writer;
  visit_common_fields(writer, copy);
  sampler_registry().sections().write_fields(writer, copy.type, copy.sections);
  return yaml_text(writer.node());
}

void check_student_given(const std::string& type, bool student_given) {
  if (student_given || !sampler_registry().needs_student(type)) return;
  throw ConfigError("sampler.type: '" + type +
                    "' needs a consistency student: give a student checkpoint (hcp distill's "
                    "student.ckpt; --student on the command line)");
}

void set_weight_precision(const SamplerModels& models, models::WeightPrecision weights) {
  DiffusionModel teacher = models.teacher;  // handles: the same modules, writable
  ConsistencyModel student = models.student;
  if (teacher) teacher->unet->set_weight_precision(weights);
  if (student) student->net->unet->set_weight_precision(weights);
}

}  // namespace hcp::policy
