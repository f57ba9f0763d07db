#include "hcp/models/spatial_softmax.h"

#include "hcp/core/error.h"

namespace hcp::models {

SpatialSoftmaxImpl::SpatialSoftmaxImpl(int64_t in_channels, int64_t height, int64_t width,
                                       int64_t num_keypoints)
    : in_channels_(in_channels), height_(height), width_(width), num_keypoints_(num_keypoints) {
  HCP_CHECK(in_channels >= 1 && height >= 1 && width >= 1 && num_keypoints >= 1,
            "SpatialSoftmax: bad shape " << in_channels << " x " << height << " x " << width << ", "
                                         << num_keypoints << " keypoints");
  // robomimic names the 1x1 conv `nets`.
  keypoint_conv_ = register_module(
      "nets", torch::nn::Conv2d(torch::nn::Conv2dOptions(in_channels, num_keypoints, 1)));
  temperature_ = register_buffer("temperature", torch::ones({1}));
  // np.meshgrid(linspace(-1, 1, W), linspace(-1, 1, H)): x varies along the width (columns),
  // y along the height (rows); flattened row-major like the feature map.
  const torch::Tensor xs = torch::linspace(-1.0, 1.0, width);   // [W]
  const torch::Tensor ys = torch::linspace(-1.0, 1.0, height);  // [H]
  pos_x_ = register_buffer("pos_x", xs.unsqueeze(0).expand({height, width}).reshape({1, -1}));
  pos_y_ = register_buffer("pos_y", ys.unsqueeze(1).expand({height, width}).reshape({1, -1}));
}

torch::Tensor SpatialSoftmaxImpl::forward(const torch::Tensor& features) {
  HCP_CHECK(features.dim() == 4 && features.size(1) == in_channels_ &&
                features.size(2) == height_ && features.size(3) == width_,
            "SpatialSoftmax expects [N, " << in_channels_ << ", " << height_ << ", " << width_
                                          << "], got " << features.sizes());
  const torch::Tensor maps = keypoint_conv_->forward(features);       // [N, K, H, W]
  const torch::Tensor logits = maps.reshape({-1, height_ * width_});  // [N*K, H*W]
  const torch::Tensor attention = torch::softmax(logits / temperature_, -1);
  const torch::Tensor x = (pos_x_ * attention).sum(1, /*keepdim=*/true);  // [N*K, 1]
  const torch::Tensor y = (pos_y_ * attention).sum(1, /*keepdim=*/true);
  return torch::cat({x, y}, 1).view({-1, num_keypoints_, 2});  // [N, K, 2]
}

}  // namespace hcp::models
