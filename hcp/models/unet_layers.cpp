#include "hcp/models/unet_layers.h"

namespace hcp::models {

std::int64_t UnetConvLayer::output_length() const {
  if (aten_only && kernel == 4 && stride == 2) return 2 * length;  // Upsample1d
  return (length + 2 * padding - kernel) / stride + 1;
}

double UnetConvLayer::flops(std::int64_t batch) const {
  // A transposed convolution meets each input with all of its taps: B C_in C_out k T_in.
  const std::int64_t positions = aten_only && stride == 2 ? length : output_length();
  return 2.0 * static_cast<double>(batch * c_in * c_out * kernel * positions);
}

std::vector<UnetConvLayer> unet_conv_layers(const UnetSettings& settings, std::int64_t input_dim,
                                            std::int64_t horizon) {
  const std::int64_t k = settings.kernel_size;
  std::vector<UnetConvLayer> layers;
  // ConditionalResidualBlock1D: two Conv1dBlocks, and a 1x1 residual conv when in != out.
  auto res = [&](const std::string& where, std::int64_t in, std::int64_t out, std::int64_t T) {
    layers.push_back({where + ".conv0", in, out, k, 1, k / 2, T, false});
    layers.push_back({where + ".conv1", out, out, k, 1, k / 2, T, false, true});
    if (in != out) layers.push_back({where + ".residual", in, out, 1, 1, 0, T, false});
  };
  std::vector<std::int64_t> dims{input_dim};
  dims.insert(dims.end(), settings.down_dims.begin(), settings.down_dims.end());
  const std::size_t levels = settings.down_dims.size();
  std::int64_t T = horizon;
  for (std::size_t i = 0; i < levels; ++i) {
    const std::string level = "down" + std::to_string(i);
    res(level + ".res0", dims[i], dims[i + 1], T);
    res(level + ".res1", dims[i + 1], dims[i + 1], T);
    if (i + 1 < levels) {
      layers.push_back({level + ".downsample", dims[i + 1], dims[i + 1], 3, 2, 1, T, false});
      T = layers.back().output_length();
    }
  }
  res("mid0", dims.back(), dims.back(), T);
  res("mid1", dims.back(), dims.back(), T);
  for (std::size_t i = levels - 1, u = 0; i >= 1; --i, ++u) {
    const std::string level = "up" + std::to_string(u);
    res(level + ".res0", 2 * dims[i + 1], dims[i], T);
    res(level + ".res1", dims[i], dims[i], T);
    layers.push_back({level + ".upsample", dims[i], dims[i], 4, 2, 1, T, true});
    T = layers.back().output_length();
  }
  layers.push_back({"final.conv", dims[1], dims[1], k, 1, k / 2, T, false});
  layers.push_back({"final.proj", dims[1], input_dim, 1, 1, 0, T, true});
  return layers;
}

std::vector<ConvShape> unet_conv_shapes(const UnetSettings& settings, std::int64_t input_dim,
                                        std::int64_t horizon, std::int64_t batch) {
  std::vector<ConvShape> shapes;
  for (const UnetConvLayer& l : unet_conv_layers(settings, input_dim, horizon)) {
    if (l.aten_only) continue;
    shapes.push_back({batch, l.c_in, l.c_out, l.kernel, l.stride, l.padding, l.length});
  }
  return shapes;
}

std::string describe_unet_kernels(const UnetSettings& settings, std::int64_t input_dim,
                                  std::int64_t horizon, std::int64_t batch, bool training) {
  const std::vector<ConvShape> shapes = unet_conv_shapes(settings, input_dim, horizon, batch);
  switch (settings.conv_impl) {
    case ConvImpl::automatic:
      return "conv_impl auto, " + describe_auto_kernels(shapes, training, cpu_isa());
    case ConvImpl::gemm:
      return std::string("conv_impl gemm: im2col + BLAS") +
             (training ? "" : " (the skinny kernel at <= 8 columns)") + " on " +
             cpu_isa_name(cpu_isa());
    case ConvImpl::aten:
      break;
  }
  return "conv_impl aten: LibTorch's conv1d and mish";
}

}  // namespace hcp::models
