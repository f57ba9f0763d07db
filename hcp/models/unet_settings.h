// Settings of the ConditionalUnet1D noise-prediction network (docs/teacher.md, DP's
// `diffusion_policy/model/diffusion/conditional_unet1d.py`). Torch-free: parsed with the rest of
// the config. The defaults are DP's low-dim Push-T configuration.
#pragma once

#include <cstdint>
#include <vector>

#include "hcp/core/settings_io.h"
#include "hcp/models/conv_impl.h"

namespace hcp::models {

// The names of conv_impl.h's enums, for settings files (not in conv_impl.h: the kernels' library
// compiles that header with nothing of hcp::core).
HCP_ENUM_NAMES(ConvImpl, {ConvImpl::automatic, "auto"}, {ConvImpl::aten, "aten"},
               {ConvImpl::gemm, "gemm"});
HCP_ENUM_NAMES(WeightPrecision, {WeightPrecision::fp32, "fp32"}, {WeightPrecision::bf16, "bf16"});

struct UnetSettings {
  std::vector<int64_t> down_dims{256, 512, 1024};  ///< channels per U-Net level, coarsest last
  int64_t kernel_size = 5;                         ///< temporal kernel of every Conv1dBlock
  int64_t n_groups = 8;                            ///< GroupNorm groups (divides every down_dim)
  int64_t diffusion_step_embed_dim = 256;          ///< width of the sinusoidal step embedding
  bool cond_predict_scale = true;                  ///< FiLM: predict scale and bias, not bias only
  ConvImpl conv_impl = ConvImpl::automatic;        ///< conv and Mish kernels; no effect on weights
  /// The weights' precision in the batch-1 kernels (conv_impl.h): inference only, the trained
  /// parameters stay float32.
  WeightPrecision weights = WeightPrecision::fp32;
};

template <class V>
void visit_fields(V& v, UnetSettings& s) {
  v.field("down_dims", s.down_dims);
  v.field("kernel_size", s.kernel_size, Rule().min(1));
  v.field("n_groups", s.n_groups, Rule().min(1));
  v.field("step_embed_dim", s.diffusion_step_embed_dim, Rule().min(4));
  v.field("cond_predict_scale", s.cond_predict_scale);
  v.field("conv_impl", s.conv_impl);
  v.field("weights", s.weights);
}

}  // namespace hcp::models
