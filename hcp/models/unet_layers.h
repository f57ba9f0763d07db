// The convolutions of a ConditionalUnet1D, in the order its forward runs them, with the length
// each one sees (conditional_unet1d.h). Torch-free: the network bench's FLOP count and its
// per-layer rows (bench/layer_bench.h) read the architecture from here instead of building it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/models/conv_rule.h"
#include "hcp/models/unet_settings.h"

namespace hcp::models {

struct UnetConvLayer {
  std::string where;  ///< e.g. "down1.res0.conv0", "mid0.conv1", "up0.upsample", "final.proj"
  std::int64_t c_in = 0, c_out = 0, kernel = 1, stride = 1, padding = 0;
  std::int64_t length = 0;  ///< the input's length T
  /// Upsample1d's ConvTranspose1d and the final 1x1 projection run aten's kernels under every
  /// conv_impl; every other layer goes through conv1d_gemm.h's conv1d.
  bool aten_only = false;
  /// The second conv of a ConditionalResidualBlock1D: its block has a FiLM Linear to c_out.
  bool ends_block = false;

  /// Output length (for the transposed convolution: its upsampled length).
  std::int64_t output_length() const;
  /// Multiply-adds x 2 of one call at `batch`.
  double flops(std::int64_t batch) const;
};

/// Every convolution of ConditionalUnet1D(input_dim, ..., settings) on a horizon-`horizon` input.
std::vector<UnetConvLayer> unet_conv_layers(const UnetSettings& settings, std::int64_t input_dim,
                                            std::int64_t horizon);

/// The shapes of the layers that go through conv1d_gemm.h's conv1d (not aten_only), at `batch`.
std::vector<ConvShape> unet_conv_shapes(const UnetSettings& settings, std::int64_t input_dim,
                                        std::int64_t horizon, std::int64_t batch);

/// One line for a run's log: the kernels the UNet's convolutions take on this CPU at `batch`,
/// e.g. "conv_impl auto, training at batch 64 on avx512: 5 BLAS, 18 aten of 23 convolutions".
std::string describe_unet_kernels(const UnetSettings& settings, std::int64_t input_dim,
                                  std::int64_t horizon, std::int64_t batch, bool training);

}  // namespace hcp::models
