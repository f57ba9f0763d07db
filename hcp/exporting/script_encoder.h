// Diffusion Policy's observation encoder (hcp/models/obs_encoder.h) as TorchScript: low-dim keys
// flattened per step, each camera through its own center crop -> ResNet18-GN -> SpatialSoftmax ->
// Linear -> ReLU, features time-major. Classes: BasicBlockGn (and ...Down with the strided 1x1
// downsample), ResNet18Gn, SpatialSoftmax, RgbEncoder, and ObsEncoder, whose forward is
// generated for the policy's keys.
#pragma once

#include <vector>

#include "hcp/exporting/script_builder.h"
#include "hcp/models/obs_encoder_settings.h"
#include "hcp/models/obs_key_spec.h"

namespace hcp::exporting {

/// The encoder of `tensors` (names as the eager ObsEncoder's, e.g. "rgb.image.backbone...").
/// forward(obs: Dict[str, Tensor]) -> [B, To * F]: obs normalized, [B, To, ...] per key.
torch::jit::Module script_obs_encoder(ScriptBuilder& builder, TensorSource tensors,
                                      const std::vector<models::ObsKeySpec>& keys,
                                      std::int64_t n_obs_steps,
                                      const models::ObsEncoderSettings& settings);

}  // namespace hcp::exporting
