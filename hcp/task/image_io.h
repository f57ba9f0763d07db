// Writing env images: PNG files and mp4 videos, both appearing atomically under their final
// name (hcp/core/atomic_file.h), so that a crash never leaves a half-written figure or video.
// OpenCV is used inside only.
#pragma once

#include <filesystem>
#include <memory>

#include "hcp/task/env.h"

namespace hcp::task {

/// Writes `image` (RGB) as PNG. Throws hcp::Error for an empty or malformed image or a failed
/// write; then neither a partial file nor a changed previous file is left.
void write_png(const std::filesystem::path& path, const Image& image);

/// An mp4 video (OpenCV VideoWriter, fourcc mp4v), written to a temporary "*.mp4" file in the
/// target's folder and renamed onto the target by close(). Every frame must have the size of
/// the first. Destroyed without close(), it removes the temporary file.
class Mp4Writer {
 public:
  /// Nothing is opened before the first frame (its size fixes the video's). fps > 0.
  Mp4Writer(std::filesystem::path path, double fps);
  ~Mp4Writer();
  Mp4Writer(const Mp4Writer&) = delete;
  Mp4Writer& operator=(const Mp4Writer&) = delete;

  /// Appends one RGB frame; throws hcp::Error for a size change or when the codec is missing.
  void write(const Image& frame);
  /// Finishes the file and renames it onto the target. Throws hcp::Error when no frame was
  /// written or the rename fails.
  void close();

  int frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcp::task
