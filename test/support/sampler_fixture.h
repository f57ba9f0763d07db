// Tiny untrained networks for the sampler tests: a teacher (horizon 8, To 2, Ta 4, K = 20, one
// low-dim key), a student that differs from it, a non-identity action normalizer, a batch of 5.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/samplers/hcp_chain.h"
#include "test/support/toy_dataset.h"

namespace hcp::test {

struct SamplerFixture {
  policy::SamplerModels models;
  data::Normalizer normalizer;
  policy::ObsBatch obs;

  SamplerFixture() {
    const experiment::Experiment e =
        experiment::load_experiment_text(tiny_teacher_yaml("unused.h5"), "toy.yaml", {});
    const policy::PolicyShape shape{{{"state", models::ObsKeyType::LowDim, {1}}}, 1};
    torch::manual_seed(3);
    models.policy = e.settings.policy;  // horizon 8, To 2, Ta 4, K = 20
    models.teacher = policy::DiffusionModel(shape, models.policy);
    models.student = policy::ConsistencyModel(shape, models.policy);
    models.student->init_from_teacher(models.teacher);
    torch::NoGradGuard no_grad;
    for (auto& p : models.student->parameters()) p.add_(0.01 * torch::randn_like(p));  // != teacher
    normalizer = policy::identity_normalizer(shape);
    normalizer.set(data::Normalizer::kActionKey,
                   data::FieldNormalizer{torch::full({1}, 2.0f), torch::full({1}, 0.5f)});
    obs = {{"state", torch::randn({5, 2, 1})}};
  }

  policy::SamplerSettings sampler(const std::string& type, std::int64_t steps = 0,
                                  std::int64_t prefix = 0) const {
    policy::SamplerSettings s;
    s.type = type;
    s.num_inference_steps = steps;
    s.prefix_steps.steps = prefix;
    return s;
  }
  policy::SamplerSettings chain_sampler(std::int64_t prefix, std::vector<std::int64_t> times,
                                        double gamma = 1.0) const {
    policy::SamplerSettings s = sampler("hcp_chain", 0, prefix);
    s.sections.set("hcp_chain", policy::HcpChainOptions{std::move(times), gamma});
    return s;
  }
  /// The teacher's conditioning of `obs`, as HybridPolicy computes it once per action sequence.
  /// The teacher's DDPM and DDIM schedulers.
  struct Schedulers {
    diffusion::DdpmScheduler ddpm;
    diffusion::DdimScheduler ddim;
  };
  Schedulers schedulers() const {
    return {diffusion::DdpmScheduler(models.policy.noise_scheduler),
            diffusion::DdimScheduler(models.policy.noise_scheduler)};
  }

  torch::Tensor teacher_cond() const {
    torch::NoGradGuard no_grad;
    const policy::ObsBatch normalized =
        policy::prepare_obs(obs, models.teacher->shape(), models.policy, normalizer, torch::kCPU);
    policy::DiffusionModel teacher = models.teacher;
    return teacher->encode(normalized);
  }
  policy::PolicyOutput run(const policy::SamplerSettings& s, std::uint64_t seed) const {
    policy::HybridPolicy p(models, normalizer, s);
    at::Generator g = policy::make_generator(seed);
    return p.predict_action(obs, g);
  }
};

}  // namespace hcp::test
