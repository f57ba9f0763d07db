// `hcp export` (docs/export.md): a trained HybridPolicy with any sampler of the family as one
// TorchScript archive that torch::jit::load (C++) and torch.jit.load (Python) open without hcp.
//
// The archive's module, class __torch__.hcp.HcpPolicy:
//   predict_action(obs: Dict[str, Tensor], noise: Optional[Tensor] = None) -> Tensor [B, Ta, Da]
//   predict_trajectory(obs, noise) -> Tensor [B, T, Da]    (the whole unnormalized prediction)
//   obs_shapes() -> Dict[str, List[int]]: per key [To, per-step shape...] (float layout)
//   check_obs(obs) -> int (B)   raises "hcp policy: observation 'k' ..." naming key and shape
//   sample(normalized_obs, noise) -> Tensor [B, T, Da]      (normalized: the sampler loop)
//   submodules: normalizer (normalize_obs, unnormalize_action), teacher (encode, predict_eps:
//   encoder + ConditionalUnet1D), student (ConsistencyModel: forward, jump_from_vp; absent for
//   ddpm / ddim)
//   attributes: n_obs_steps, n_action_steps, horizon, action_dim, noise_draws, nfe, sampler_type,
//   image_keys (the rgb keys)
// obs: per key low-dim float [B, To, D], images float [B, To, C, H, W] in [0, 1] or uint8
// [B, To, H, W, C]; unnormalized, as the eager Policy. noise: [noise_draws, B, T, Da] N(0, I)
// draws in the eager sampler's order (SamplerPlan); given, the result is deterministic and equals
// the eager policy's for a generator that draws the same tensors; None draws them on the module's
// device from torch's global generator.
// Extra files: metadata.json (keys, shapes, To, Ta, Da, sampler, NFE, noise shape, provenance,
// and `kernels`: hcp_ops or aten, the archive kind of script_builder.h) and config.json (the
// checkpoint's resolved config).
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "hcp/exporting/script_builder.h"
#include "hcp/policy/hybrid_policy.h"

namespace hcp::exporting {

/// Where the policy came from, for metadata.json.
struct ExportProvenance {
  std::string checkpoint;    ///< the checkpoint file
  std::string kind;          ///< teacher | student
  std::int64_t step = 0;     ///< its optimizer steps
  std::string config_yaml;   ///< its resolved config (becomes config.json)
};

struct ExportedPolicy {
  torch::jit::Module module;
  std::string metadata_json;
  std::string config_json;
  std::int64_t noise_draws = 0;  ///< first dimension of `noise`
  /// What its code calls: hcp_ops when any method calls torch.ops.hcp (the archive needs
  /// libhcp_ops.so), else aten (also for an hcp_ops request where conv_impl is aten).
  ArchiveKernels kernels = ArchiveKernels::aten;
  std::size_t tensors = 0;  ///< trained tensors exported (all of the eager networks')
};

/// Builds the module from the policy's networks, normalizer and sampler plan, with `kernels`'
/// operators. Throws hcp::Error when a network tensor would be left out or a generated method
/// does not compile.
/// `weights` bf16: an hcp_ops archive whose batch-1 kernels read bfloat16 copies of the weights
/// (models/conv_impl.h; hcp::Error for an aten archive, which cannot).
ExportedPolicy export_policy(const policy::HybridPolicy& policy, const ExportProvenance& provenance,
                             ArchiveKernels kernels = ArchiveKernels::hcp_ops,
                             models::WeightPrecision weights = models::WeightPrecision::fp32);

/// The archive kind metadata.json names ("kernels"; an archive without the key is aten's). Throws
/// hcp::Error naming `where` for a kind this hcp cannot serve.
ArchiveKernels archive_kernels_of(const std::string& metadata_json, const std::string& where);

/// Writes the archive with its extra files atomically (a temporary file renamed).
void save_exported_policy(const ExportedPolicy& exported, const std::filesystem::path& path);

/// The extra files every archive has.
inline constexpr const char* kMetadataFile = "metadata.json";
inline constexpr const char* kConfigFile = "config.json";

}  // namespace hcp::exporting
