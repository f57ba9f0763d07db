// An exported archive (policy_export.h) behind the Policy interface, so that the runner, the
// benchmarks and the tests drive it like the eager policy. Its noise comes from the caller's
// generator, drawn exactly as the eager sampler draws it (noise_draws tensors of [B, T, Da] on
// the CPU), so for the same generator state the two compute the same action chunk.
#pragma once

#include <filesystem>
#include <string>

#include <torch/script.h>

#include "hcp/policy/policy.h"

namespace hcp::exporting {

class ScriptedPolicy : public policy::Policy {
 public:
  /// Opens an archive written by `hcp export`; hcp::Error naming the file when it is missing, not
  /// a TorchScript archive, or not an hcp policy (no metadata.json / predict_action).
  static ScriptedPolicy load(const std::filesystem::path& path, c10::Device device = c10::kCPU);

  /// From a module in memory (e.g. ExportedPolicy::module), moved to `device`.
  ScriptedPolicy(torch::jit::Module module, std::string metadata_json, c10::Device device);

  policy::PolicyOutput predict_action(const policy::ObsBatch& obs, at::Generator& generator) override;

  /// The module's predict_trajectory [B, T, Da] with explicit noise [noise_draws, B, T, Da] (or
  /// undefined: the module draws it).
  at::Tensor call(const policy::ObsBatch& obs, const at::Tensor& noise);

  std::int64_t noise_draws() const { return noise_draws_; }
  int nfe() const { return nfe_; }
  const std::string& metadata_json() const { return metadata_json_; }
  torch::jit::Module& module() { return module_; }

 private:
  torch::jit::Module module_;
  std::string metadata_json_;
  c10::Device device_;
  std::int64_t noise_draws_ = 0, horizon_ = 0, action_dim_ = 0, n_obs_steps_ = 0, n_action_steps_ = 0;
  int nfe_ = 0;
};

}  // namespace hcp::exporting
