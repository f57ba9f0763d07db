// Spatial soft-argmax keypoints (robomimic's SpatialSoftmax, as DP's hybrid image policy uses it
// with num_kp = 32, temperature 1, no noise; docs/teacher.md; Finn et al., Deep Spatial
// Autoencoders).
#pragma once

#include <torch/torch.h>

namespace hcp::models {

/// features [N, C, H, W] -> 1x1 conv C -> K keypoint maps -> softmax over the H*W pixels of each
/// map -> expected (x, y) under that distribution, with x on linspace(-1, 1, W) along the width
/// and y on linspace(-1, 1, H) along the height. Output [N, K, 2] (x, y per keypoint, robomimic's
/// layout); flatten(1) gives the [N, 2K] feature [x_0, y_0, x_1, y_1, ...].
/// Buffers: "temperature" [1] (fixed, 1.0), "pos_x" / "pos_y" [1, H*W].
class SpatialSoftmaxImpl : public torch::nn::Module {
 public:
  SpatialSoftmaxImpl(int64_t in_channels, int64_t height, int64_t width, int64_t num_keypoints);

  torch::Tensor forward(const torch::Tensor& features);

  int64_t num_keypoints() const { return num_keypoints_; }

 private:
  int64_t in_channels_, height_, width_, num_keypoints_;
  torch::nn::Conv2d keypoint_conv_{nullptr};
  torch::Tensor temperature_, pos_x_, pos_y_;
};
TORCH_MODULE(SpatialSoftmax);

}  // namespace hcp::models
