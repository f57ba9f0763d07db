// The UNet's 1-D convolutions as im2col + one matrix product (issue 18, docs/benchmarks.md).
//
// Debian's LibTorch has no mkldnn, so torch::conv1d goes through _slow_conv2d_forward. At batch 1
// the large layers of Diffusion Policy's UNet (1024 channels, T = 4) are a matrix product with
// 4 columns, where OpenBLAS reads the weights at ~10 GB/s. Here the weight [C_out, C_in, k] is
// already the packed GEMM operand [C_out, C_in k] (DP's layout is row-major in exactly that order),
// so no packed copy exists and none has to be refreshed after an optimizer step: the view is free.
//   - Skinny path (inference, float32 CPU, B x T_out <= kSkinnyMaxColumns): one pass of im2col
//     into [B T_out, C_in k] (padding written as zeros, no padded copy), then skinny_gemm.h.
//   - BLAS path (any case, autograd included): pad + unfold + addmm, differentiable through aten.
//   - aten: torch::conv1d.
// `ConvImpl::automatic` follows conv_rule.h's rule, by shape and instruction set only, so that a
// run's numbers never depend on timing noise (conv1d_path); off the CPU it is aten. `gemm` never
// calls torch::conv1d. The result equals aten's to float32 rounding.
// With WeightPrecision::bf16 the skinny path streams the weight's bfloat16 copy (bf16_weights.h,
// skinny_gemm_bf16); the other paths, which run where the weights' bytes do not bound the time,
// keep the float32 weight.
#pragma once

#include <torch/torch.h>

#include "hcp/models/conv_impl.h"
#include "hcp/models/conv_rule.h"

namespace hcp::models {

/// The path conv1d(x, weight, ..., impl, weights) takes for this input.
ConvPath conv1d_path(const torch::Tensor& x, const torch::Tensor& weight, std::int64_t stride,
                     std::int64_t padding, ConvImpl impl,
                     WeightPrecision weights = WeightPrecision::fp32);

/// y = conv1d(x, weight, bias, stride, padding): x [B, C_in, T], weight [C_out, C_in, k], bias
/// [C_out] or undefined -> [B, C_out, (T + 2 padding - k) / stride + 1], contiguous.
torch::Tensor conv1d(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                     std::int64_t stride, std::int64_t padding, ConvImpl impl,
                     WeightPrecision weights = WeightPrecision::fp32);

}  // namespace hcp::models
