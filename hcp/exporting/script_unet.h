// Diffusion Policy's ConditionalUnet1D (hcp/models/conditional_unet1d.h) as TorchScript: the
// same operators in the same order on the trained weights, so the exported network computes
// what the eager one does. Classes: Conv1dBlock, ConditionalResidualBlock1D (and ...Proj with
// the 1x1 residual convolution), ConditionalUnet1D, whose forward is generated for the
// configured number of levels.
#pragma once

#include "hcp/exporting/script_builder.h"
#include "hcp/models/unet_settings.h"

namespace hcp::exporting {

/// The UNet of `tensors` (names as the eager ConditionalUnet1D's, e.g. "down_modules.0.0...").
/// forward(sample [B, T, Da], timestep [B] float, global_cond [B, G]) -> eps [B, T, Da].
torch::jit::Module script_unet(ScriptBuilder& builder, TensorSource tensors,
                               const models::UnetSettings& settings, std::int64_t input_dim,
                               std::int64_t global_cond_dim);

}  // namespace hcp::exporting
