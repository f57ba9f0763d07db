#include "hcp/models/crop_randomizer.h"

#include <cmath>
#include <utility>

#include "hcp/core/error.h"

namespace hcp::models {
namespace {

thread_local at::Generator* crop_generator = nullptr;  // set by ScopedCropGenerator

}  // namespace

ScopedCropGenerator::ScopedCropGenerator(at::Generator generator)
    : generator_(std::move(generator)), previous_(crop_generator) {
  crop_generator = &generator_;
}

ScopedCropGenerator::~ScopedCropGenerator() { crop_generator = previous_; }

int64_t center_crop_offset(int64_t size, int64_t crop) {
  // (size - crop) / 2 is an integer or a half; nearbyint rounds halves to even in the default
  // rounding mode, as Python's round().
  return static_cast<int64_t>(std::nearbyint(static_cast<double>(size - crop) / 2.0));
}

CropRandomizerImpl::CropRandomizerImpl(int64_t crop_height, int64_t crop_width)
    : crop_height_(crop_height), crop_width_(crop_width) {
  HCP_CHECK(crop_height >= 1 && crop_width >= 1,
            "crop size must be positive, got " << crop_height << " x " << crop_width);
}

torch::Tensor CropRandomizerImpl::forward(const torch::Tensor& images) {
  HCP_CHECK(images.dim() == 4, "CropRandomizer expects [N, C, H, W], got " << images.sizes());
  const int64_t n = images.size(0), c = images.size(1), h = images.size(2), w = images.size(3);
  HCP_CHECK(h >= crop_height_ && w >= crop_width_,
            "CropRandomizer: image " << h << " x " << w << " is smaller than the crop "
                                     << crop_height_ << " x " << crop_width_);
  if (!is_training()) {
    return images.narrow(2, center_crop_offset(h, crop_height_), crop_height_)
        .narrow(3, center_crop_offset(w, crop_width_), crop_width_);
  }
  // Random top-left corners, one per image: [N].
  const auto opts = torch::TensorOptions().device(images.device());
  const c10::optional<at::Generator> g =
      crop_generator ? c10::optional<at::Generator>(*crop_generator) : c10::nullopt;
  const torch::Tensor top =
      (torch::rand({n}, g, opts) * static_cast<double>(h - crop_height_)).to(torch::kLong);
  const torch::Tensor left =
      (torch::rand({n}, g, opts) * static_cast<double>(w - crop_width_)).to(torch::kLong);
  const auto lopts = opts.dtype(torch::kLong);
  const torch::Tensor rows = top.unsqueeze(1) + torch::arange(crop_height_, lopts);  // [N, ch]
  const torch::Tensor cols = left.unsqueeze(1) + torch::arange(crop_width_, lopts);  // [N, cw]
  // Flat pixel index rows * W + cols, gathered from every channel: [N, C, ch * cw].
  const torch::Tensor index = (rows.unsqueeze(2) * w + cols.unsqueeze(1))
                                  .reshape({n, 1, crop_height_ * crop_width_})
                                  .expand({n, c, crop_height_ * crop_width_});
  return images.reshape({n, c, h * w}).gather(2, index).reshape({n, c, crop_height_, crop_width_});
}

}  // namespace hcp::models
