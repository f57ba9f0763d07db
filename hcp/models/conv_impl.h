// Which kernels the UNet runs (conv1d_gemm.h, mish.h), and on which weight precision. Its own
// header, free of torch and of the settings machinery, so that the kernels' shared library
// (libhcp_ops, torch_ops.h) needs nothing of hcp but the kernels themselves.
#pragma once

namespace hcp::models {

/// How the UNet runs its convolutions (conv1d_gemm.h) and Mish (mish.h). `automatic` ("auto")
/// picks the convolution per call by a measured rule; `gemm` is im2col + a matrix product; both
/// take the fused Mish. `aten` is LibTorch's own conv1d and mish: the stock baseline.
enum class ConvImpl { automatic, aten, gemm };

/// The precision of the weights the UNet's batch-1 kernels stream (bf16_weights.h). `bf16`: the
/// skinny GEMM (conv1d_gemm.h) and the packed FiLM product (packed_linear.h) read a bfloat16 copy
/// of their weights, widened to float32 in registers, float32 sums; half the bytes, which is what
/// bounds a batch-1 forward. Inference only: under autograd the UNet refuses it.
enum class WeightPrecision { fp32, bf16 };

/// The kernels one convolution can take (conv1d_gemm.h): aten's conv1d, im2col + BLAS, the skinny
/// GEMM on float32 or on bfloat16 weights.
enum class ConvPath { aten, gemm_blas, gemm_skinny, gemm_skinny_bf16 };

}  // namespace hcp::models
