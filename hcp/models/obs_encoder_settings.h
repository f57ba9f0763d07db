// Settings of the image observation encoder (docs/teacher.md; DP's hybrid image policy with
// `crop_shape: [84, 84]`, `obs_encoder_group_norm: true`, `eval_fixed_crop: true`). Torch-free.
#pragma once

#include <cstdint>

#include "hcp/core/settings_io.h"

namespace hcp::models {

struct ObsEncoderSettings {
  int64_t crop_height = 84;    ///< pixels; random crop in training, center crop in eval
  int64_t crop_width = 84;     ///< pixels
  bool crop = true;            ///< false: feed the whole image to the ResNet trunk
  int64_t num_keypoints = 32;  ///< SpatialSoftmax keypoints K: 2K features before the Linear
};

template <class V>
void visit_fields(V& v, ObsEncoderSettings& s) {
  v.field("crop_height", s.crop_height, Rule().min(1));
  v.field("crop_width", s.crop_width, Rule().min(1));
  v.field("crop", s.crop);
  v.field("num_keypoints", s.num_keypoints, Rule().min(1));
}

}  // namespace hcp::models
