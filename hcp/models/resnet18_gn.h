// The ResNet-18 convolutional trunk of DP's image encoders (torchvision resnet18 without avgpool
// and fc, as robomimic's ResNet18Conv), with every BatchNorm replaced by GroupNorm(C / 16, C) as
// DP's `obs_encoder_group_norm: true` does (docs/teacher.md). 11,176,512 parameters for 3 input
// channels. Randomly initialised as torchvision: convs kaiming_normal(fan_out, relu), norms 1 / 0.
#pragma once

#include <torch/torch.h>

namespace hcp::models {

/// torchvision's BasicBlock: conv3x3(stride) -> norm -> relu -> conv3x3 -> norm, plus the identity
/// or downsample = (conv1x1(stride) -> norm); relu. [N, in, H, W] -> [N, out, H / stride, ...].
class BasicBlockGnImpl : public torch::nn::Module {
 public:
  BasicBlockGnImpl(int64_t in_channels, int64_t out_channels, int64_t stride);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr};
  torch::nn::GroupNorm norm1_{nullptr}, norm2_{nullptr};
  torch::nn::Sequential downsample_{nullptr};  // null when the shape is unchanged
};
TORCH_MODULE(BasicBlockGn);

/// images [N, C, H, W] -> features [N, 512, ceil(H / 32), ceil(W / 32)] (84 x 84 -> 3 x 3).
/// Names follow torchvision ("conv1", "layer1.0.conv1", "layer2.0.downsample.0"), with the
/// GroupNorms called norm1 / norm2 / "downsample.1" / top-level "norm1".
class ResNet18GnImpl : public torch::nn::Module {
 public:
  explicit ResNet18GnImpl(int64_t in_channels = 3);
  torch::Tensor forward(const torch::Tensor& images);

  /// Spatial size of the output for an input of `size` pixels: each of the five stride-2 stages
  /// maps n -> ceil(n / 2).
  static int64_t output_size(int64_t size);
  static constexpr int64_t kOutputChannels = 512;

 private:
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::GroupNorm norm1_{nullptr};
  torch::nn::Sequential layer1_{nullptr}, layer2_{nullptr}, layer3_{nullptr}, layer4_{nullptr};
};
TORCH_MODULE(ResNet18Gn);

}  // namespace hcp::models
