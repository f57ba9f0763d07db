#include "hcp/models/conv_rule.h"

namespace hcp::models {

ConvPath auto_conv_path(const ConvShape& s, bool autograd, bool skinny_ok, CpuIsa isa) {
  if (autograd) {
    if (isa == CpuIsa::avx512) {
      // Measured per layer (bench.layers) on a Zen 4: oneDNN's AVX-512 forward + backward on
      // DP's large layers at T = 4 took 2.8-3.5 x the BLAS path's; on the smaller layers the two
      // tie or oneDNN wins by up to 1.8 x (64-256 channels at T = 8-16).
      const bool large = s.weights() >= kTrainBlasMinWeights;
      const bool reshaped =
          (s.pointwise() || s.stride > 1) && s.weights() >= kTrainBlasMinWeights / 4;
      return large || reshaped ? ConvPath::gemm_blas : ConvPath::aten;
    }
    // AVX2 (oneDNN's AVX2 kernels; measured with the AVX-512 units masked, and on a Zen 3 in
    // issue 32's whole-network rows): BLAS wins on every layer but the small ones at T >= 8.
    const bool blas = s.output_length() <= kAvx2BlasMaxLength || s.stride > 1 ||
                      s.weights() >= kTrainBlasMinWeightsAvx2 || s.depth() < kSkinnyMinDepth;
    return blas ? ConvPath::gemm_blas : ConvPath::aten;
  }
  if (skinny_ok && isa != CpuIsa::none && s.columns() <= kSkinnyMaxColumns &&
      skinny_worthwhile(s)) {
    return ConvPath::gemm_skinny;
  }
  // AVX2: oneDNN's AVX2 kernels lose to BLAS at T_out <= 4 and on the strided layers at any batch
  // (per layer at batch 8 with the AVX-512 units masked: 0.42-0.88 x aten's time).
  if (isa != CpuIsa::avx512 && (s.output_length() <= kAvx2BlasMaxLength || s.stride > 1)) {
    return ConvPath::gemm_blas;
  }
  const bool pointwise = s.pointwise() && s.weights() >= kBlasMinWeights / 4;
  const bool large_few = s.weights() >= kBlasMinWeights && s.columns() <= kBlasMaxColumns;
  const bool small = s.weights() <= kBlasSmallWeights && s.columns() >= kBlasMaxColumns &&
                     s.columns() <= kBlasSmallColumns && s.depth() >= kSkinnyMinDepth;
  return pointwise || large_few || small ? ConvPath::gemm_blas : ConvPath::aten;
}

std::string describe_auto_kernels(const std::vector<ConvShape>& layers, bool autograd, CpuIsa isa) {
  int counts[4] = {0, 0, 0, 0};
  for (const ConvShape& s : layers) {
    ++counts[static_cast<int>(auto_conv_path(s, autograd, !autograd && isa != CpuIsa::none, isa))];
  }
  std::string out = std::string(autograd ? "training" : "inference") + " at batch " +
                    std::to_string(layers.empty() ? 0 : layers.front().batch) + " on " +
                    cpu_isa_name(isa) + ":";
  const char* names[4] = {"aten", "BLAS", "skinny", "skinny bf16"};
  bool first = true;
  for (const int path : {2, 1, 0}) {
    if (counts[path] == 0) continue;
    out += std::string(first ? " " : ", ") + std::to_string(counts[path]) + " " + names[path];
    first = false;
  }
  return out + " of " + std::to_string(layers.size()) + " convolutions";
}

}  // namespace hcp::models
