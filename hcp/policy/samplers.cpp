// All samplers of the family, their registry (sampler.h) and HybridPolicy (hybrid_policy.h); one
// translation unit on purpose (compile time).
#include <algorithm>
#include <cmath>

#include "hcp/core/error.h"
#include "hcp/core/text.h"
#include "hcp/policy/diffusion_policy.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/sampler.h"

namespace hcp::policy {

torch::Tensor cpu_randn(at::IntArrayRef shape, at::Generator& generator, c10::Device device) {
  return torch::randn(shape, generator, torch::kFloat32).to(device);
}

std::int64_t resolved_inference_steps(const SamplerSettings& sampler,
                                      const diffusion::NoiseScheduleSettings& schedule) {
  return sampler.num_inference_steps > 0 ? sampler.num_inference_steps
                                         : schedule.num_train_timesteps;
}

torch::Tensor TeacherChain::run(torch::Tensor x, const torch::Tensor& cond, std::int64_t first,
                                std::int64_t count, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const std::vector<std::int64_t> timesteps = ddpm->inference_timesteps(num_inference_steps);
  const std::int64_t B = x.size(0);
  const std::int64_t last = std::min<std::int64_t>(first + count, static_cast<std::int64_t>(timesteps.size()));
  for (std::int64_t i = first; i < last; ++i) {
    const std::int64_t t = timesteps[static_cast<size_t>(i)];
    const torch::Tensor timestep =
        torch::full({B}, t, torch::TensorOptions().dtype(torch::kInt64).device(x.device()));
    const torch::Tensor eps = teacher->predict_eps(x, timestep, cond);
    const torch::Tensor noise = cpu_randn(x.sizes(), generator, x.device());
    x = use_ddim ? ddim->step(eps, t, x, num_inference_steps, eta, noise)
                 : ddpm->step(eps, t, x, num_inference_steps, noise);
  }
  return x;
}

std::vector<diffusion::StepCoefficients> TeacherChain::coefficients(std::int64_t first,
                                                                   std::int64_t count) const {
  const std::vector<std::int64_t> timesteps = ddpm->inference_timesteps(num_inference_steps);
  const std::int64_t last = std::min<std::int64_t>(first + count, static_cast<std::int64_t>(timesteps.size()));
  std::vector<diffusion::StepCoefficients> out;
  for (std::int64_t i = first; i < last; ++i) {
    const std::int64_t t = timesteps[static_cast<size_t>(i)];
    out.push_back(use_ddim ? ddim->step_coefficients(t, num_inference_steps, eta)
                           : ddpm->step_coefficients(t, num_inference_steps));
  }
  return out;
}

std::int64_t TeacherChain::timestep_after(std::int64_t steps) const {
  const std::vector<std::int64_t> timesteps = ddpm->inference_timesteps(num_inference_steps);
  return steps < static_cast<std::int64_t>(timesteps.size()) ? timesteps[static_cast<size_t>(steps)]
                                                             : -1;
}

namespace {

ConfigError sampler_error(const std::string& key, const std::string& message) {
  return ConfigError("sampler." + key + ": " + message);
}

}  // namespace

std::int64_t switch_timestep(const SamplerSettings& s,
                             const diffusion::NoiseScheduleSettings& schedule) {
  const std::int64_t K = schedule.num_train_timesteps;
  if (s.type == "consistency") return K - 1;  // t = T: the top of the training grid
  if (!sampler_registry().traits(s.type).has_switch) return -1;
  const std::int64_t N = resolved_inference_steps(s, schedule);
  const std::int64_t prefix = s.prefix_steps.resolved("sampler");
  if (prefix > N) {
    throw sampler_error("prefix_steps", std::to_string(prefix) + " exceeds the " +
                                            std::to_string(N) + " steps of the teacher's chain");
  }
  if (prefix == 0) return K - 1;
  if (prefix == N) return -1;
  return diffusion::DdpmScheduler(schedule).inference_timesteps(N)[static_cast<size_t>(prefix)];
}

namespace {

// The teacher's chain from the settings (N checked against K).
TeacherChain make_chain(const SamplerModels& m, const diffusion::DdpmScheduler& ddpm,
                        const diffusion::DdimScheduler& ddim, const SamplerSettings& s, bool use_ddim) {
  const std::int64_t K = m.policy.noise_scheduler.num_train_timesteps;
  const std::int64_t N = resolved_inference_steps(s, m.policy.noise_scheduler);
  if (N > K) {
    throw sampler_error("num_inference_steps", std::to_string(N) + " exceeds the " +
                                                   std::to_string(K) +
                                                   " training steps of the noise scheduler");
  }
  TeacherChain chain;
  chain.teacher = m.teacher;
  chain.ddpm = &ddpm;
  chain.ddim = &ddim;
  chain.num_inference_steps = N;
  chain.use_ddim = use_ddim;
  chain.eta = s.eta;
  return chain;
}

// Shared state: the models, the schedules and the trajectory shape.
class SamplerBase : public Sampler {
 protected:
  explicit SamplerBase(const SamplerModels& m)
      : models_(m), ddpm_(m.policy.noise_scheduler), ddim_(m.policy.noise_scheduler) {
    HCP_CHECK(models_.teacher, "a sampler needs the teacher model");
  }
  torch::Tensor initial_noise(std::int64_t batch, at::Generator& g) const {
    return cpu_randn({batch, models_.policy.horizon, models_.teacher->shape().action_dim}, g,
                     models_.device);
  }
  /// x_T, then the first `steps` steps of `chain`: x at t_s (Eq. 1's prefix).
  torch::Tensor run_prefix(TeacherChain& chain, std::int64_t steps, const SamplerConditioning& cond,
                           std::int64_t batch, at::Generator& g) const {
    const torch::Tensor x = initial_noise(batch, g);
    return steps > 0 ? chain.run(x, cond.teacher, 0, steps, g) : x;
  }
  void require_student(const std::string& type) const {
    if (!models_.student) {
      throw ConfigError("sampler.type: '" + type +
                        "' needs a consistency student (give a student checkpoint, e.g. --student)");
    }
  }
  SamplerModels models_;
  diffusion::DdpmScheduler ddpm_;
  diffusion::DdimScheduler ddim_;
};

// ddpm / ddim: the teacher's whole chain.
class TeacherSampler final : public SamplerBase {
 public:
  TeacherSampler(const SamplerModels& m, const SamplerSettings& s, bool ddim)
      : SamplerBase(m), chain_(make_chain(m, ddpm_, ddim_, s, ddim)) {}
  SamplerNfe nfe() const override { return {static_cast<int>(chain_.num_inference_steps), 0}; }
  SamplerPlan plan() const override {
    SamplerPlan p;
    p.teacher_steps = chain_.coefficients(0, chain_.num_inference_steps);
    return p;
  }
  torch::Tensor sample(const SamplerConditioning& cond, std::int64_t batch,
                       at::Generator& g) override {
    const torch::Tensor x = initial_noise(batch, g);
    return chain_.run(x, cond.teacher, 0, chain_.num_inference_steps, g);
  }

 private:
  TeacherChain chain_;
};

// hcp / consistency / hcp_chain: N_s ancestral teacher steps down to t_s, one student jump
// x0 = g(x_{t_s}, t_s, c) (Eq. 1), then for each chain time tau (CTM's gamma-sampling, Kim et al.
// 2024, Alg. 2, with the student's x0 as the jump to 0):
//   x_tau = x0 + sqrt(1 - gamma^2) sigma_tau eps_det + gamma sigma_tau z,
//   eps_det = (x_prev - x0) / sigma_prev,  then x0 = g(x_tau, tau, c)      (in the VE domain)
// gamma = 1 is CM's multistep sampling (fresh noise), gamma = 0 the deterministic DDIM-like move.
class JumpSampler final : public SamplerBase {
 public:
  JumpSampler(const SamplerModels& m, const SamplerSettings& s, const std::string& type)
      : SamplerBase(m), chain_(make_chain(m, ddpm_, ddim_, s, false)), gamma_(s.gamma) {
    require_student(type);
    prefix_ = type == "consistency" ? 0 : s.prefix_steps.resolved("sampler");
    t_s_ = switch_timestep(s, m.policy.noise_scheduler);  // -1: the chain is done
    if (type == "hcp_chain") {
      if (t_s_ < 0 && !s.chain_times.empty()) {
        throw sampler_error("chain_times", "no jumps after a prefix that reaches t = 0");
      }
      std::int64_t above = t_s_;
      for (const std::int64_t tau : s.chain_times) {
        if (tau < 0 || tau >= above) {
          throw sampler_error("chain_times", "expected grid timesteps in [0, " +
                                                 std::to_string(t_s_) +
                                                 "), strictly descending; got " + std::to_string(tau));
        }
        above = tau;
      }
      chain_times_ = s.chain_times;
      for (const std::int64_t tau : chain_times_) {
        const double sigma_tau = m.student->sigmas().sigma(tau);
        chain_det_scale_.push_back(std::sqrt(1.0 - gamma_ * gamma_) * sigma_tau);
        chain_noise_scale_.push_back(gamma_ * sigma_tau);
      }
    } else if (!s.chain_times.empty()) {
      throw sampler_error("chain_times", "only used by type hcp_chain");
    }
  }

  SamplerNfe nfe() const override {
    if (t_s_ < 0) return {static_cast<int>(prefix_), 0};  // the whole chain ran: no jump
    return {static_cast<int>(prefix_), 1 + static_cast<int>(chain_times_.size())};
  }

  SamplerPlan plan() const override {
    SamplerPlan p;
    p.teacher_steps = chain_.coefficients(0, prefix_);
    p.jump_timestep = t_s_;
    p.chain_times = chain_times_;
    p.chain_det_scale = chain_det_scale_;
    p.chain_noise_scale = chain_noise_scale_;
    p.clamp_output = true;
    return p;
  }

  torch::Tensor sample(const SamplerConditioning& cond, std::int64_t batch,
                       at::Generator& g) override {
    torch::NoGradGuard no_grad;
    const torch::Tensor x = run_prefix(chain_, prefix_, cond, batch, g);
    if (t_s_ < 0) return x.clamp(-1.0, 1.0);
    ConsistencyModel& student = models_.student;
    const diffusion::SigmaSchedule& sigmas = student->sigmas();
    torch::Tensor x0 = student->jump_from_vp(x, t_s_, cond.student).clamp(-1.0, 1.0);
    torch::Tensor x_ve = sigmas.to_ve(x, t_s_);
    std::int64_t previous = t_s_;
    for (size_t j = 0; j < chain_times_.size(); ++j) {
      const std::int64_t tau = chain_times_[j];
      const double sigma_prev = sigmas.sigma(previous);
      const torch::Tensor eps_det = (x_ve - x0) / sigma_prev;
      const torch::Tensor z = cpu_randn(x0.sizes(), g, x0.device());
      x_ve = x0 + chain_det_scale_[j] * eps_det + chain_noise_scale_[j] * z;
      const torch::Tensor index =
          torch::full({batch}, tau, torch::TensorOptions().dtype(torch::kInt64).device(x0.device()));
      x0 = student->forward(x_ve, index, cond.student).clamp(-1.0, 1.0);
      previous = tau;
    }
    return x0;
  }

 private:
  TeacherChain chain_;
  double gamma_ = 1.0;
  std::int64_t prefix_ = 0;
  std::int64_t t_s_ = 0;  ///< grid index of the first jump; < 0 when the prefix is the whole chain
  std::vector<std::int64_t> chain_times_;
  std::vector<double> chain_det_scale_;    // sqrt(1 - gamma^2) sigma_tau, per chain time
  std::vector<double> chain_noise_scale_;  // gamma sigma_tau
};

// hcp_ode / hcp_denoise: the bounds of every student sampler at the same t_s and seeds. The
// same N_s ancestral teacher steps as hcp down to t_s, then either the teacher's deterministic
// DDIM (eta = 0) over the rest of the N-step chain (the teacher's own probability-flow ODE: what
// a perfect consistency student returns) or the teacher's x0_hat at t_s (Ho et al. Eq. 15,
// clipped as clip_sample says: what a pure denoiser E[x0 | x_t] returns). Both are steps of the
// teacher's chain, so the TorchScript export replays them from plan() as it replays ddpm.
class TeacherSwitchSampler final : public SamplerBase {
 public:
  TeacherSwitchSampler(const SamplerModels& m, const SamplerSettings& s, bool ode)
      : SamplerBase(m),
        prefix_chain_(make_chain(m, ddpm_, ddim_, s, false)),
        ode_chain_(make_chain(m, ddpm_, ddim_, s, true)),
        ode_(ode) {
    ode_chain_.eta = 0.0;
    prefix_ = s.prefix_steps.resolved("sampler");
    t_s_ = switch_timestep(s, m.policy.noise_scheduler);
  }
  SamplerNfe nfe() const override {
    const std::int64_t tail = t_s_ < 0 ? 0 : ode_ ? ode_chain_.num_inference_steps - prefix_ : 1;
    return {static_cast<int>(prefix_ + tail), 0};
  }
  SamplerPlan plan() const override {
    SamplerPlan p;
    p.teacher_steps = prefix_chain_.coefficients(0, prefix_);
    if (t_s_ < 0) return p;
    if (ode_) {
      const auto rest = ode_chain_.coefficients(prefix_, ode_chain_.num_inference_steps - prefix_);
      p.teacher_steps.insert(p.teacher_steps.end(), rest.begin(), rest.end());
    } else {
      p.teacher_steps.push_back(denoise_step());
      p.clamp_output = true;
    }
    return p;
  }
  torch::Tensor sample(const SamplerConditioning& cond, std::int64_t batch,
                       at::Generator& g) override {
    torch::NoGradGuard no_grad;
    const torch::Tensor x = run_prefix(prefix_chain_, prefix_, cond, batch, g);
    if (t_s_ < 0) return x;
    if (ode_) return ode_chain_.run(x, cond.teacher, prefix_, ode_chain_.num_inference_steps - prefix_, g);
    const diffusion::StepCoefficients c = denoise_step();
    const torch::Tensor timestep =
        torch::full({batch}, t_s_, torch::TensorOptions().dtype(torch::kInt64).device(x.device()));
    const torch::Tensor eps = models_.teacher->predict_eps(x, timestep, cond.teacher);
    cpu_randn(x.sizes(), g, x.device());  // the step's noise draw, unused (SamplerPlan's order)
    torch::Tensor x0 = (x - c.eps_scale * eps) / c.x0_divisor;
    if (c.clip) x0 = x0.clamp(-1.0, 1.0);
    return x0.clamp(-1.0, 1.0);
  }

 private:
  // x0_hat at t_s as a chain step: x_prev = 1 * x0_hat + 0 * eps, no noise.
  diffusion::StepCoefficients denoise_step() const {
    const double ac = ddpm_.alpha_cumprod(t_s_);
    diffusion::StepCoefficients c;
    c.timestep = t_s_;
    c.eps_scale = std::sqrt(1.0 - ac);
    c.x0_divisor = std::sqrt(ac);
    c.clip = ddpm_.settings().clip_sample;
    c.x0_weight = 1.0;
    c.carry_weight = 0.0;
    c.carry_eps = true;
    c.add_noise = false;
    return c;
  }

  TeacherChain prefix_chain_, ode_chain_;
  bool ode_ = true;
  std::int64_t prefix_ = 0;
  std::int64_t t_s_ = -1;
};

}  // namespace

void SamplerRegistry::add(const std::string& type, SamplerFactory factory, SamplerTraits traits) {
  HCP_CHECK(!entries_.count(type), "sampler type '" << type << "' registered twice");
  entries_[type] = Entry{std::move(factory), traits};
}

const SamplerRegistry::Entry& SamplerRegistry::entry(const std::string& type) const {
  const auto it = entries_.find(type);
  if (it == entries_.end()) {
    throw ConfigError("sampler.type: unknown sampler '" + type + "' (known: " + join(types(), ", ") + ")");
  }
  return it->second;
}

std::unique_ptr<Sampler> SamplerRegistry::create(const SamplerModels& models,
                                                 const SamplerSettings& settings) const {
  return entry(settings.type).factory(models, settings);
}

std::vector<std::string> SamplerRegistry::types() const {
  std::vector<std::string> out;
  for (const auto& [type, e] : entries_) out.push_back(type);
  return out;
}

void register_builtin_samplers(SamplerRegistry& r) {
  r.add("ddpm", [](const SamplerModels& m, const SamplerSettings& s) {
    return std::make_unique<TeacherSampler>(m, s, false);
  }, {false, false});
  r.add("ddim", [](const SamplerModels& m, const SamplerSettings& s) {
    return std::make_unique<TeacherSampler>(m, s, true);
  }, {false, false});
  for (const char* type : {"hcp", "consistency", "hcp_chain"}) {
    r.add(type, [type](const SamplerModels& m, const SamplerSettings& s) {
      return std::make_unique<JumpSampler>(m, s, type);
    }, {true, true});
  }
  r.add("hcp_ode", [](const SamplerModels& m, const SamplerSettings& s) {
    return std::make_unique<TeacherSwitchSampler>(m, s, true);
  }, {false, true});
  r.add("hcp_denoise", [](const SamplerModels& m, const SamplerSettings& s) {
    return std::make_unique<TeacherSwitchSampler>(m, s, false);
  }, {false, true});
}

SamplerRegistry& sampler_registry() {
  static SamplerRegistry registry = [] {
    SamplerRegistry r;
    register_builtin_samplers(r);
    return r;
  }();
  return registry;
}

// ---- HybridPolicy ------------------------------------------------------------------------------
HybridPolicy::HybridPolicy(SamplerModels models, data::Normalizer normalizer,
                           SamplerSettings sampler)
    : models_(std::move(models)), normalizer_(std::move(normalizer)), settings_(std::move(sampler)) {
  models_.teacher->to(models_.device);
  models_.teacher->eval();
  if (models_.student) {
    models_.student->to(models_.device);
    models_.student->eval();
  }
  sampler_ = sampler_registry().create(models_, settings_);
}

PolicyOutput HybridPolicy::predict_action(const ObsBatch& obs, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const ObsBatch normalized =
      prepare_obs(obs, models_.teacher->shape(), models_.policy, normalizer_, models_.device);
  const SamplerNfe nfe = sampler_->nfe();
  SamplerConditioning cond;  // once per action sequence, per network that runs
  if (nfe.teacher > 0) cond.teacher = models_.teacher->encode(normalized);
  if (nfe.student > 0) cond.student = models_.student->encode(normalized);
  const torch::Tensor x0 = sampler_->sample(cond, obs.begin()->second.size(0), generator);
  return make_policy_output(x0, normalizer_, models_.policy, nfe.total());
}

}  // namespace hcp::policy
