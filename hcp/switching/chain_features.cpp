#include "hcp/switching/chain_features.h"

#include <torch/torch.h>

#include "hcp/core/error.h"
#include "hcp/diffusion/ddpm_scheduler.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"
#include "hcp/policy/teacher_chain.h"
#include "hcp/switching/principal_component.h"

namespace hcp::switching {
namespace {

std::vector<std::vector<double>> rows_of(const torch::Tensor& flat) {
  const torch::Tensor cpu = flat.to(torch::kCPU, torch::kFloat64).contiguous();
  const std::int64_t n = cpu.size(0), d = cpu.size(1);
  const double* p = cpu.data_ptr<double>();
  std::vector<std::vector<double>> rows(static_cast<size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) rows[static_cast<size_t>(i)].assign(p + i * d, p + (i + 1) * d);
  return rows;
}

}  // namespace

ChainFeatures teacher_chain_features(const policy::SamplerModels& models,
                                     const data::Normalizer& normalizer,
                                     const policy::ObsBatch& obs, std::int64_t num_inference_steps,
                                     const SwitchTimeSettings& settings) {
  HCP_CHECK(!obs.empty(), "switch time: no observations");
  torch::NoGradGuard no_grad;
  const diffusion::DdpmScheduler ddpm(models.policy.noise_scheduler);
  policy::DiffusionModel teacher = models.teacher;  // a handle: encode() is not const
  policy::TeacherChain chain;
  chain.teacher = teacher;
  chain.ddpm = &ddpm;
  chain.num_inference_steps = num_inference_steps;
  const std::vector<std::int64_t> timesteps = ddpm.inference_timesteps(num_inference_steps);

  ChainFeatures out;
  out.timesteps = timesteps;
  for (std::int64_t t : timesteps) out.alphas_cumprod.push_back(ddpm.alpha_cumprod(t));

  const policy::ObsBatch normalized =
      policy::prepare_obs(obs, teacher->shape(), models.policy, normalizer, models.device);
  const std::int64_t observations = obs.begin()->second.size(0);
  const std::int64_t S = settings.samples;
  const std::int64_t T = models.policy.horizon;
  const std::int64_t Da = teacher->shape().action_dim;
  const std::int64_t flat = T * Da;
  if (settings.feature == "element" && settings.element >= flat) {
    throw ConfigError("switch.element: " + std::to_string(settings.element) +
                      " is outside the flattened action chunk (" + std::to_string(T) + " x " +
                      std::to_string(Da) + " = " + std::to_string(flat) + " elements)");
  }
  at::Generator generator = policy::make_generator(settings.seed);
  for (std::int64_t b = 0; b < observations; ++b) {
    policy::ObsBatch one;
    for (const auto& [key, value] : normalized) one[key] = value.narrow(0, b, 1);
    const torch::Tensor cond = teacher->encode(one).expand({S, -1}).contiguous();
    torch::Tensor x = policy::cpu_randn({S, T, Da}, generator, models.device);
    std::vector<torch::Tensor> states;
    states.reserve(timesteps.size());
    for (std::int64_t i = 0; i < num_inference_steps; ++i) {
      states.push_back(x.reshape({S, flat}).to(torch::kCPU, torch::kFloat64));
      x = chain.run(x, cond, i, 1, generator);
    }
    const torch::Tensor final_flat = x.reshape({S, flat}).to(torch::kCPU, torch::kFloat64);

    std::vector<std::vector<double>> per_state;
    per_state.reserve(states.size());
    if (settings.feature == "element") {
      for (const torch::Tensor& s : states) {
        const torch::Tensor column = s.select(1, settings.element).contiguous();
        const double* p = column.data_ptr<double>();
        per_state.emplace_back(p, p + S);
      }
    } else {
      const Projection pc = first_principal_component(rows_of(final_flat));
      for (const torch::Tensor& s : states) {
        std::vector<double> values;
        values.reserve(static_cast<size_t>(S));
        for (const auto& row : rows_of(s)) values.push_back(project(pc, row));
        per_state.push_back(std::move(values));
      }
    }
    out.features.push_back(std::move(per_state));
  }
  return out;
}

}  // namespace hcp::switching
