// ConditionalUnet1D: the noise-prediction network of Diffusion Policy (docs/teacher.md; DP's
// `diffusion_policy/model/diffusion/conditional_unet1d.py`, `conv1d_components.py`,
// `positional_embedding.py`), reproduced layer for layer so that the parameter counts match DP
// exactly (low-dim Push-T 65,783,298; image Push-T 251,511,938).
//
// Tensors: the public interface is (B, T, Da) like DP's; internally (B, C, T). The conditioning
// vector cond = cat(step_embedding [B, step_embed_dim], global_cond [B, global_cond_dim]) feeds
// every residual block. Submodule names follow DP's state dict (e.g.
// "down_modules.0.0.blocks.0.block.0.weight", "diffusion_step_encoder.1.weight").
#pragma once

#include <torch/torch.h>

#include <vector>

#include "hcp/models/packed_linear.h"
#include "hcp/models/unet_settings.h"

namespace hcp::models {

/// Sinusoidal embedding of a (possibly non-integer) timestep, DP's SinusoidalPosEmb:
/// half = dim / 2, freq_i = exp(-i ln(10000) / (half - 1)), out = cat(sin(t freq), cos(t freq)).
class SinusoidalPosEmbImpl : public torch::nn::Module {
 public:
  explicit SinusoidalPosEmbImpl(int64_t dim);
  /// t [B] (any real dtype) -> [B, dim] float32 (or t's floating dtype).
  torch::Tensor forward(const torch::Tensor& t);

 private:
  int64_t dim_;
  // freq_i, cached per dtype and device (not a buffer: DP's state dict has none here).
  torch::Tensor freqs_;
};
TORCH_MODULE(SinusoidalPosEmb);

/// Conv1d(in, out, k, padding k/2) -> GroupNorm(n_groups, out) -> Mish; [B, in, T] -> [B, out, T].
/// Registered as "block" = Sequential(conv, norm, mish), as DP's.
/// The convolution runs through conv1d_gemm.h with the given ConvImpl; the parameters stay
/// torch::nn::Conv1d's (same names, layout and initialisation).
class Conv1dBlockImpl : public torch::nn::Module {
 public:
  Conv1dBlockImpl(int64_t in_channels, int64_t out_channels, int64_t kernel_size, int64_t n_groups,
                  ConvImpl conv_impl = ConvImpl::automatic);
  torch::Tensor forward(const torch::Tensor& x);
  /// The weights' precision of its convolution's batch-1 kernel (conv_impl.h); fp32 at first.
  void set_weights(WeightPrecision weights) { weights_ = weights; }

 private:
  ConvImpl conv_impl_;
  WeightPrecision weights_ = WeightPrecision::fp32;
  torch::nn::Conv1d conv_{nullptr};
  torch::nn::GroupNorm norm_{nullptr};
};
TORCH_MODULE(Conv1dBlock);

/// Conv1d(d, d, 3, stride 2, padding 1): [B, d, T] -> [B, d, ceil(T / 2)].
class Downsample1dImpl : public torch::nn::Module {
 public:
  explicit Downsample1dImpl(int64_t dim, ConvImpl conv_impl = ConvImpl::automatic);
  torch::Tensor forward(const torch::Tensor& x);
  void set_weights(WeightPrecision weights) { weights_ = weights; }

 private:
  ConvImpl conv_impl_;
  WeightPrecision weights_ = WeightPrecision::fp32;
  torch::nn::Conv1d conv_{nullptr};
};
TORCH_MODULE(Downsample1d);

/// ConvTranspose1d(d, d, 4, stride 2, padding 1): [B, d, T] -> [B, d, 2T].
class Upsample1dImpl : public torch::nn::Module {
 public:
  explicit Upsample1dImpl(int64_t dim);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::ConvTranspose1d conv_{nullptr};
};
TORCH_MODULE(Upsample1d);

/// DP's ConditionalResidualBlock1D with FiLM conditioning:
///   h = blocks.0(x); e = cond_encoder(cond) = Linear(Mish(cond)) -> [B, 2C] (or [B, C]);
///   cond_predict_scale: h = scale * h + bias (scale = e[:, :C], bias = e[:, C:]; no "+1");
///   otherwise:          h = h + e;
///   out = blocks.1(h) + residual_conv(x), residual_conv = Conv1d(in, out, 1) when in != out.
/// x [B, in, T], cond [B, cond_dim] -> [B, out, T].
class ConditionalResidualBlock1DImpl : public torch::nn::Module {
 public:
  ConditionalResidualBlock1DImpl(int64_t in_channels, int64_t out_channels, int64_t cond_dim,
                                 int64_t kernel_size, int64_t n_groups, bool cond_predict_scale,
                                 ConvImpl conv_impl = ConvImpl::automatic);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cond);
  /// The same with the FiLM embedding precomputed: embed = cond_encoder(cond), [B, 2C or C].
  torch::Tensor forward_embedded(const torch::Tensor& x, const torch::Tensor& embed);
  /// The Linear of cond_encoder (after its Mish), for packing all blocks' encoders into one.
  const torch::nn::Linear& cond_linear() const { return cond_linear_; }
  /// The weights' precision of its convolutions' batch-1 kernels.
  void set_weights(WeightPrecision weights);

 private:
  int64_t out_channels_;
  bool cond_predict_scale_;
  ConvImpl conv_impl_;
  WeightPrecision weights_ = WeightPrecision::fp32;
  torch::nn::Linear cond_linear_{nullptr};
  Conv1dBlock block0_{nullptr};
  Conv1dBlock block1_{nullptr};
  torch::nn::Sequential cond_encoder_{nullptr};
  torch::nn::Conv1d residual_conv_{nullptr};  // null when in == out (identity)
};
TORCH_MODULE(ConditionalResidualBlock1D);

/// The U-Net over the action horizon (Diffusion Policy's ConditionalUnet1D):
///   down, per level i (d_in -> d_i): Res(d_in -> d_i), Res(d_i -> d_i), keep skip,
///        Downsample1d except on the last level;
///   mid: 2 x Res(d_last -> d_last);
///   up, over reversed(levels[1:]): cat(x, skip) -> Res(2 d_i -> d_{i-1}) -> Res -> Upsample1d;
///   final: Conv1dBlock(d_0 -> d_0, k) -> Conv1d(d_0 -> input_dim, 1).
/// The horizon T must be divisible by 2^(levels - 1) (DP's 16 with 3 levels).
/// Per call, Mish(cond) is computed once; without autograd every block's FiLM Linear runs as one
/// packed matrix product (packed_linear.h). The result is DP's to float32 rounding.
class ConditionalUnet1DImpl : public torch::nn::Module {
 public:
  /// input_dim: action dimension Da; global_cond_dim: observation-feature size (0 for none).
  ConditionalUnet1DImpl(int64_t input_dim, int64_t global_cond_dim, const UnetSettings& settings);

  /// sample [B, T, input_dim]; timestep [B] or 0-d (broadcast to B), float or integer, the raw
  /// timestep value (non-integer values allowed: the consistency student feeds continuous ones);
  /// global_cond [B, global_cond_dim] (undefined allowed when global_cond_dim == 0).
  /// Returns [B, T, input_dim].
  torch::Tensor forward(const torch::Tensor& sample, const torch::Tensor& timestep,
                        const torch::Tensor& global_cond);

  int64_t input_dim() const { return input_dim_; }
  int64_t global_cond_dim() const { return global_cond_dim_; }
  const UnetSettings& settings() const { return settings_; }
  /// settings().weights: the precision the batch-1 kernels read the weights in (conv_impl.h).
  /// bf16 is for inference: a forward under autograd with it is a ConfigError, and so is bf16
  /// with conv_impl aten (LibTorch's kernels read fp32 weights).
  void set_weight_precision(WeightPrecision weights);

 private:
  struct DownLevel {
    ConditionalResidualBlock1D res0{nullptr}, res1{nullptr};
    Downsample1d downsample{nullptr};  // null on the last level
  };
  struct UpLevel {
    ConditionalResidualBlock1D res0{nullptr}, res1{nullptr};
    Upsample1d upsample{nullptr};
  };

  int64_t input_dim_;
  int64_t global_cond_dim_;
  UnetSettings settings_;
  // diffusion_step_encoder = Sequential(step_embedding_, step_in_, Mish, step_out_).
  SinusoidalPosEmb step_embedding_{nullptr};
  torch::nn::Linear step_in_{nullptr}, step_out_{nullptr};
  std::vector<DownLevel> down_;
  std::vector<ConditionalResidualBlock1D> mid_;
  std::vector<UpLevel> up_;
  Conv1dBlock final_block_{nullptr};
  torch::nn::Conv1d final_proj_{nullptr};
  PackedLinear film_;  // every block's cond_encoder Linear, in forward order
};
TORCH_MODULE(ConditionalUnet1D);

}  // namespace hcp::models
