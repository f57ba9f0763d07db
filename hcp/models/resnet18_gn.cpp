#include "hcp/models/resnet18_gn.h"

namespace hcp::models {
namespace nn = torch::nn;
namespace {

// DP's replacement of BatchNorm2d(C): GroupNorm(num_groups = C / 16, C); weight 1, bias 0.
nn::GroupNorm group_norm(int64_t channels) {
  return nn::GroupNorm(nn::GroupNormOptions(channels / 16, channels));
}

// torchvision's conv initialisation: kaiming_normal_(mode = fan_out, nonlinearity = relu).
nn::Conv2d conv(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding) {
  nn::Conv2d c(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(false));
  nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
  return c;
}

nn::Sequential make_layer(int64_t in, int64_t out, int64_t stride) {
  return nn::Sequential(BasicBlockGn(in, out, stride), BasicBlockGn(out, out, 1));
}

}  // namespace

BasicBlockGnImpl::BasicBlockGnImpl(int64_t in_channels, int64_t out_channels, int64_t stride) {
  conv1_ = register_module("conv1", conv(in_channels, out_channels, 3, stride, 1));
  norm1_ = register_module("norm1", group_norm(out_channels));
  conv2_ = register_module("conv2", conv(out_channels, out_channels, 3, 1, 1));
  norm2_ = register_module("norm2", group_norm(out_channels));
  if (stride != 1 || in_channels != out_channels) {
    downsample_ = register_module(
        "downsample",
        nn::Sequential(conv(in_channels, out_channels, 1, stride, 0), group_norm(out_channels)));
  }
}

torch::Tensor BasicBlockGnImpl::forward(const torch::Tensor& x) {
  torch::Tensor out = torch::relu(norm1_->forward(conv1_->forward(x)));
  out = norm2_->forward(conv2_->forward(out));
  out = out + (downsample_ ? downsample_->forward(x) : x);
  return torch::relu(out);
}

ResNet18GnImpl::ResNet18GnImpl(int64_t in_channels) {
  conv1_ = register_module("conv1", conv(in_channels, 64, 7, 2, 3));
  norm1_ = register_module("norm1", group_norm(64));
  layer1_ = register_module("layer1", make_layer(64, 64, 1));
  layer2_ = register_module("layer2", make_layer(64, 128, 2));
  layer3_ = register_module("layer3", make_layer(128, 256, 2));
  layer4_ = register_module("layer4", make_layer(256, 512, 2));
}

torch::Tensor ResNet18GnImpl::forward(const torch::Tensor& images) {
  torch::Tensor x = torch::relu(norm1_->forward(conv1_->forward(images)));   // [N, 64, H/2, W/2]
  x = torch::max_pool2d(x, /*kernel_size=*/3, /*stride=*/2, /*padding=*/1);  // [N, 64, H/4, W/4]
  x = layer1_->forward(x);                                                   // [N, 64, H/4, ...]
  x = layer2_->forward(x);                                                   // [N, 128, H/8, ...]
  x = layer3_->forward(x);                                                   // [N, 256, H/16, ..]
  return layer4_->forward(x);                                                // [N, 512, H/32, ..]
}

int64_t ResNet18GnImpl::output_size(int64_t size) {
  for (int i = 0; i < 5; ++i) size = (size + 1) / 2;
  return size;
}

}  // namespace hcp::models
