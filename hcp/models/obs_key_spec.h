// One observation key as the encoder sees it (DP's `shape_meta.obs`): its name, whether it is a
// low-dimensional vector or an RGB image, and its per-step shape. Torch-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcp/core/settings_io.h"

namespace hcp::models {

enum class ObsKeyType { LowDim, Rgb };
HCP_ENUM_NAMES(ObsKeyType, {ObsKeyType::LowDim, "low_dim"}, {ObsKeyType::Rgb, "rgb"});

/// "low_dim" / "rgb".
const char* to_string(ObsKeyType type);

struct ObsKeySpec {
  std::string name;                      ///< key in the observation map (and in the dataset)
  ObsKeyType type = ObsKeyType::LowDim;  ///< low-dim vector or RGB image
  std::vector<int64_t> shape;            ///< per step: [D] for low-dim, [C, H, W] for rgb
};

template <class V>
void visit_fields(V& v, ObsKeySpec& s) {
  v.field("name", s.name, Rule().required());
  v.field("type", s.type);
  v.field("shape", s.shape, Rule().required());
}

}  // namespace hcp::models
