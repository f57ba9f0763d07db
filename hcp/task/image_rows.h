// An task::Image from rows of packed RGB bytes with any row stride (e.g. a cv::Mat's data and
// step), for the renderers of the envs. Header-only, no OpenCV.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "hcp/task/env.h"

namespace hcp::task {

inline Image image_from_rows(int width, int height, const std::uint8_t* data,
                             std::size_t row_stride) {
  Image out;
  out.width = width;
  out.height = height;
  const std::size_t row_bytes = static_cast<std::size_t>(width) * 3;
  out.rgb.resize(row_bytes * static_cast<std::size_t>(height));
  for (int r = 0; r < height; ++r) {
    std::memcpy(out.rgb.data() + static_cast<std::size_t>(r) * row_bytes,
                data + static_cast<std::size_t>(r) * row_stride, row_bytes);
  }
  return out;
}

}  // namespace hcp::task
