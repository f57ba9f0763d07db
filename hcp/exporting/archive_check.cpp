#include "hcp/exporting/archive_check.h"

#include <torch/torch.h>

#include "hcp/core/error.h"
#include "hcp/exporting/scripted_policy.h"
#include "hcp/policy/hybrid_policy.h"

namespace hcp::exporting {
namespace {

// Observations spread over the normalizer's range (the data's [min, max]); images in [0, 1].
policy::ObsBatch random_observations(const policy::HybridPolicy& p, std::int64_t batch) {
  torch::manual_seed(0);
  policy::ObsBatch obs;
  const std::int64_t to = p.models().policy.n_obs_steps;
  for (const auto& key : p.models().teacher->shape().obs) {
    std::vector<std::int64_t> sizes{batch, to};
    sizes.insert(sizes.end(), key.shape.begin(), key.shape.end());
    if (key.type == models::ObsKeyType::Rgb) {
      obs[key.name] = torch::rand(sizes);
    } else {
      obs[key.name] = p.normalizer().unnormalize(key.name, torch::rand(sizes) * 2.0 - 1.0);
    }
  }
  return obs;
}

}  // namespace

ArchiveCheck check_archive(policy::HybridPolicy& eager, const std::filesystem::path& archive,
                           std::int64_t batch, double tolerance) {
  ScriptedPolicy loaded = ScriptedPolicy::load(archive);
  const policy::ObsBatch obs = random_observations(eager, batch);
  at::Generator g1 = policy::make_generator(1), g2 = policy::make_generator(1);
  const at::Tensor a = eager.predict_action(obs, g1).action;
  const at::Tensor b = loaded.predict_action(obs, g2).action;
  ArchiveCheck check;
  check.max_difference = (a - b).abs().max().item<double>();
  if (!(check.max_difference <= tolerance)) {
    throw Error("export: " + archive.string() + " differs from the eager policy by " +
                std::to_string(check.max_difference) +
                " on a random batch (a bug: please report it)");
  }
  check.batch = batch;
  check.nfe = loaded.nfe();
  for (const auto& p : loaded.module().parameters()) check.parameters += p.numel();
  for (const auto& k : eager.models().teacher->shape().obs) check.obs_keys.push_back(k.name);
  return check;
}

}  // namespace hcp::exporting
