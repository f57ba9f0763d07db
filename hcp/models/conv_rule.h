// The rule of `conv_impl: auto` on a CPU (docs/benchmarks.md, "Per layer"): which kernel one
// float32 convolution takes, from its shape, whether autograd records it, and the instruction set
// hcp's kernels target (cpu_isa.h). By shape and CPU only, never by a timing, so the same machine
// and config always run the same kernels. Torch-free: conv1d_gemm.h applies it to tensors, and the
// trainers describe it in their logs (describe_auto_kernels).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/models/conv_impl.h"
#include "hcp/models/cpu_isa.h"

namespace hcp::models {

/// One call of conv1d: x [batch, c_in, length], weight [c_out, c_in, kernel].
struct ConvShape {
  std::int64_t batch = 1, c_in = 1, c_out = 1, kernel = 1, stride = 1, padding = 0, length = 1;

  std::int64_t output_length() const { return (length + 2 * padding - kernel) / stride + 1; }
  std::int64_t columns() const { return batch * output_length(); }  ///< the GEMM's N
  std::int64_t depth() const { return c_in * kernel; }              ///< the GEMM's K
  std::int64_t weights() const { return c_out * c_in * kernel; }
  bool pointwise() const { return kernel == 1 && stride == 1 && padding == 0; }
};

/// Columns (B x T_out) up to which the skinny kernel beats OpenBLAS at batch 1 (measured: 2x at
/// 4 columns on 1024 x 5120 weights, 1.2x at 8, even at 16).
constexpr std::int64_t kSkinnyMaxColumns = 8;
/// The same with bfloat16 weights (weights: bf16), where half the bytes move the break-even.
constexpr std::int64_t kSkinnyMaxColumnsBf16 = 16;
/// Depth (C_in k) and weights below which auto keeps aten where the skinny kernel could run: the
/// network's first layers (2 action channels, depth 2-10) are faster in aten's direct loop.
constexpr std::int64_t kSkinnyMinDepth = 32;
constexpr std::int64_t kSkinnyMinWeights = 2048;
/// Inference beyond the skinny kernel: the BLAS path for 1x1 convolutions of >= kBlasMinWeights / 4
/// weights, for layers of >= kBlasMinWeights weights at <= kBlasMaxColumns columns, and for the
/// small layers (<= kBlasSmallWeights weights at kBlasMaxColumns to kBlasSmallColumns columns: the
/// quickstart UNet at batch 8); aten's (oneDNN's) convolution elsewhere (256-512 channels at 64-128
/// columns, and the small layers at batch 1 where the skinny kernel does not apply).
constexpr std::int64_t kBlasMaxColumns = 32;
constexpr std::int64_t kBlasMinWeights = std::int64_t{1} << 20;
constexpr std::int64_t kBlasSmallWeights = std::int64_t{1} << 17;
constexpr std::int64_t kBlasSmallColumns = 128;
/// Under autograd on an AVX-512 CPU: the BLAS path for layers of >= kTrainBlasMinWeights weights
/// (DP's 1024-channel layers at T = 4, where oneDNN's forward + backward took 3 x as long), and
/// for 1x1 and strided layers of >= kTrainBlasMinWeights / 4; aten's elsewhere.
constexpr std::int64_t kTrainBlasMinWeights = std::int64_t{1} << 21;
/// On an AVX2 CPU, where oneDNN has no AVX-512 kernels, the BLAS path also takes output lengths
/// <= kAvx2BlasMaxLength and the strided layers, for inference and training; under autograd also
/// layers of >= kTrainBlasMinWeightsAvx2 weights and depths < kSkinnyMinDepth, so that aten's
/// convolution keeps only the small layers at T >= 8.
constexpr std::int64_t kAvx2BlasMaxLength = 4;
constexpr std::int64_t kTrainBlasMinWeightsAvx2 = std::int64_t{1} << 18;

/// Whether auto lets the skinny kernel take this layer at all (depth and weights; conv1d_gemm.cpp
/// adds the column limit of the weight precision).
inline bool skinny_worthwhile(const ConvShape& s) {
  return s.depth() >= kSkinnyMinDepth && s.weights() >= kSkinnyMinWeights;
}

/// The kernel auto takes for a CPU convolution of this shape. `skinny_ok`: the tensors allow the
/// skinny kernel at all (float32, no autograd, a kernel for this CPU; conv1d_gemm.cpp checks them).
ConvPath auto_conv_path(const ConvShape& shape, bool autograd, bool skinny_ok, CpuIsa isa);

/// One line for a run's log: the kernels auto takes for `layers` (a UNet's, unet_layers.h) at
/// their batch, e.g. "training at batch 64 on avx512: 12 BLAS, 20 aten of 32 convolutions".
std::string describe_auto_kernels(const std::vector<ConvShape>& layers, bool autograd, CpuIsa isa);

}  // namespace hcp::models
