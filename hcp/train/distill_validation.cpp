#include "hcp/train/distill_validation.h"

#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"
#include "hcp/train/consistency_loss.h"
#include "hcp/train/teacher_trajectories.h"
#include "hcp/train/training_data.h"

namespace hcp::train {

DistillValidation::DistillValidation(const DistillValidationSpec& spec,
                                     const data::SequenceSampler& windows,
                                     const policy::PolicyShape& shape,
                                     const policy::DiffusionPolicySettings& policy,
                                     const data::Normalizer& normalizer, policy::DiffusionModel teacher)
    : spec_(spec), sigmas_(diffusion::DdpmScheduler(policy.noise_scheduler)) {
  torch::NoGradGuard no_grad;
  const diffusion::DdpmScheduler ddpm(policy.noise_scheduler);
  const double n = static_cast<double>(spec.batches);
  denoiser_.assign(spec.times.size(), 0.0);
  if (spec.forward_targets) target_.assign(spec.times.size(), 0.0);
  const diffusion::DdimScheduler ddim(policy.noise_scheduler);
  for (std::int64_t b = 0; b < spec.batches; ++b) {
    at::Generator g = step_generator(spec.seed, "distill.val", b);  // the same batches every time
    const auto batch = draw_batch(windows, spec.batch_size, g);
    const policy::ObsBatch obs = policy::prepare_obs(policy::to_policy_obs(batch.obs, shape), shape,
                                                     policy, normalizer, spec.device);
    const torch::Tensor x0 = normalizer.normalize(data::Normalizer::kActionKey, batch.action.to(spec.device));
    const torch::Tensor noise = policy::cpu_randn(x0.sizes(), g, spec.device);
    const torch::Tensor cond = teacher->encode(obs);
    for (size_t j = 0; j < spec.times.size(); ++j) {
      const std::int64_t k = spec.times[j];
      const torch::Tensor index = torch::full({x0.size(0)}, k, torch::kInt64);
      Case c{obs, x0, ddpm.add_noise(x0, noise, index), {}, j};
      // The ceiling's map: the teacher's clipped DDIM over every grid step, clamped (hcp_ode).
      c.endpoint = teacher_ode_endpoint(teacher, policy, c.x_t, k, cond);
      if (spec.forward_targets) {  // what targets: forward trains on from x_k, clamped
        const DistillSettings& d = *spec.forward_targets;
        const torch::Tensor zero = torch::zeros_like(index);
        const torch::Tensor end = solve_teacher_ode(teacher, ddim, sigmas_, d.solver, c.x_t, index,
                                                    zero, d.ode_steps, cond);
        target_[j] +=
            torch::mse_loss(sigmas_.to_ve(end, zero).clamp(-1.0, 1.0), c.endpoint).item<double>() /
            n;
      }
      const torch::Tensor eps = teacher->predict_eps(c.x_t, index.to(spec.device), cond);
      denoiser_[j] +=
          torch::mse_loss(ddpm.predict_x0(eps, k, c.x_t).clamp(-1.0, 1.0), c.endpoint).item<double>() / n;
      cases_.push_back(std::move(c));
    }
  }
}

DistillScores DistillValidation::score(policy::ConsistencyModel& student) const {
  torch::NoGradGuard no_grad;
  const bool was_training = student->is_training();
  student->eval();
  DistillScores out{std::vector<double>(spec_.times.size(), 0.0), std::vector<double>(spec_.times.size(), 0.0)};
  const double n = static_cast<double>(spec_.batches);
  for (const Case& c : cases_) {
    const torch::Tensor index = torch::full({c.x0.size(0)}, spec_.times[c.time], torch::kInt64);
    const torch::Tensor jump =
        student->forward(sigmas_.to_ve(c.x_t, index), index, student->encode(c.obs)).clamp(-1.0, 1.0);
    out.ode[c.time] += torch::mse_loss(jump, c.endpoint).item<double>() / n;
    out.x0[c.time] += torch::mse_loss(jump, c.x0).item<double>() / n;
  }
  if (was_training) student->train();
  return out;
}

std::vector<Metric> DistillValidation::row(const DistillScores& scores, bool with_denoiser) const {
  const auto column = [](const char* prefix, std::int64_t t) {
    return std::string(prefix) + "_t" + std::to_string(t);
  };
  std::vector<Metric> out;
  for (size_t j = 0; j < spec_.times.size(); ++j) out.push_back({column("val_ode_mse", spec_.times[j]), scores.ode[j]});
  for (size_t j = 0; j < spec_.times.size(); ++j) out.push_back({column("val_x0_mse", spec_.times[j]), scores.x0[j]});
  for (size_t j = 0; with_denoiser && j < spec_.times.size(); ++j) {
    out.push_back({column("denoiser_ode_mse", spec_.times[j]), denoiser_[j]});
  }
  for (size_t j = 0; with_denoiser && j < target_.size(); ++j) {
    out.push_back({column("target_ode_mse", spec_.times[j]), target_[j]});
  }
  return out;
}

}  // namespace hcp::train
