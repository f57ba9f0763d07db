// Image cropping of DP's CropRandomizer with one crop (`diffusion_policy/model/vision/
// crop_randomizer.py`; docs/teacher.md): a random crop per image in train() mode, the center crop
// in eval() mode. No parameters.
#pragma once

#include <torch/torch.h>

namespace hcp::models {

class CropRandomizerImpl : public torch::nn::Module {
 public:
  /// crop_height x crop_width pixels, taken from images at least that large.
  CropRandomizerImpl(int64_t crop_height, int64_t crop_width);

  /// images [N, C, H, W] -> [N, C, crop_height, crop_width] (a view in eval mode).
  /// train(): each image gets its own top-left corner (top, left) = floor(U * (H - ch)),
  /// floor(U * (W - cw)) with U ~ Uniform[0, 1) from torch's default generator (or the calling
  /// thread's ScopedCropGenerator), as DP's
  /// sample_random_image_crops (so the last offset H - ch itself is never drawn, as in DP).
  /// eval(): torchvision's center_crop, top = round((H - ch) / 2) with ties to even.
  torch::Tensor forward(const torch::Tensor& images);

  int64_t crop_height() const { return crop_height_; }
  int64_t crop_width() const { return crop_width_; }

 private:
  int64_t crop_height_;
  int64_t crop_width_;
};
TORCH_MODULE(CropRandomizer);

/// While it lives, the random crops of the calling thread draw from `generator` instead of
/// torch's default one: the gradient shards of a training step (train/gradient_shards.h) run on
/// several threads, and each gets a generator of its own, so no draw depends on thread timing.
class ScopedCropGenerator {
 public:
  explicit ScopedCropGenerator(at::Generator generator);
  ~ScopedCropGenerator();
  ScopedCropGenerator(const ScopedCropGenerator&) = delete;
  ScopedCropGenerator& operator=(const ScopedCropGenerator&) = delete;

 private:
  at::Generator generator_;
  at::Generator* previous_;
};

/// The center-crop offset of torchvision (`int(round((size - crop) / 2.0))`, Python's round
/// half to even): 96 -> 84 gives 6, 7 -> 4 gives 2 (1.5 -> 2), 9 -> 4 gives 2 (2.5 -> 2).
int64_t center_crop_offset(int64_t size, int64_t crop);

}  // namespace hcp::models
