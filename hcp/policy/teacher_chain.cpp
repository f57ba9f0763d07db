#include "hcp/policy/teacher_chain.h"

#include <algorithm>

#include "hcp/policy/sampler.h"

namespace hcp::policy {

torch::Tensor TeacherChain::run(torch::Tensor x, const torch::Tensor& cond, std::int64_t first,
                                std::int64_t count, at::Generator& generator) {
  torch::NoGradGuard no_grad;
  const std::vector<std::int64_t> timesteps = ddpm->inference_timesteps(num_inference_steps);
  const std::int64_t B = x.size(0);
  const std::int64_t last =
      std::min<std::int64_t>(first + count, static_cast<std::int64_t>(timesteps.size()));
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

std::int64_t TeacherChain::timestep_after(std::int64_t steps) const {
  const std::vector<std::int64_t> timesteps = ddpm->inference_timesteps(num_inference_steps);
  return steps < static_cast<std::int64_t>(timesteps.size()) ? timesteps[static_cast<size_t>(steps)]
                                                             : -1;
}

}  // namespace hcp::policy
