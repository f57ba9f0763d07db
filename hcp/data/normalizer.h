// Per-key linear normalization to [-1, 1], as Diffusion Policy's LinearNormalizer in `limits`
// mode (docs/data.md, "Normalizer"). Saved with the policy in every checkpoint.
//
// For each dimension d of a key: scale = 2 / (max - min), offset = -1 - scale * min, so that
// normalize(x) = x * scale + offset maps [min, max] onto [-1, 1]. A (near-)constant dimension,
// max - min < 1e-4, gets scale = 1, offset = -min (it maps to 0 instead of dividing by ~0).
// Images use the fixed range map x * 2 - 1 from [0, 1].
#pragma once

#include <ATen/core/Tensor.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "hcp/data/episode.h"

namespace torch::serialize {
class InputArchive;
class OutputArchive;
}  // namespace torch::serialize

namespace hcp::data {

/// Normalization of one key: y = x * scale + offset, broadcast over the trailing dimensions.
struct FieldNormalizer {
  at::Tensor scale;   ///< [D...] float32 (the per-step shape of the key; [1] for images)
  at::Tensor offset;  ///< same shape as scale

  /// `limits` fit over data [N, D...]: per-dimension min/max over the first axis.
  static FieldNormalizer fit_limits(const at::Tensor& data, double range_eps = 1e-4);
  /// The fixed image map x * 2 - 1 (images as float in [0, 1]).
  static FieldNormalizer image_range();

  /// x [..., D...] -> normalized, same shape and device as x.
  at::Tensor normalize(const at::Tensor& x) const;
  /// Inverse of normalize().
  at::Tensor unnormalize(const at::Tensor& y) const;
};

/// Normalizers for "action" and every observation key.
class Normalizer {
 public:
  static constexpr const char* kActionKey = "action";

  /// Fits `limits` normalizers for the actions and every low-dim obs key over all steps of
  /// `episodes`; uint8 image keys get image_range().
  static Normalizer fit(const std::vector<Episode>& episodes);

  void set(const std::string& key, FieldNormalizer field);
  bool has(const std::string& key) const { return fields_.count(key) > 0; }
  /// Throws hcp::Error naming the key and the known keys when absent.
  const FieldNormalizer& at(const std::string& key) const;
  std::vector<std::string> keys() const;

  at::Tensor normalize(const std::string& key, const at::Tensor& x) const {
    return at(key).normalize(x);
  }
  at::Tensor unnormalize(const std::string& key, const at::Tensor& y) const {
    return at(key).unnormalize(y);
  }

  /// Into / from a checkpoint archive, under "<prefix>.<key>.scale|offset" and "<prefix>.keys".
  void save(torch::serialize::OutputArchive& archive, const std::string& prefix = "normalizer") const;
  static Normalizer load(torch::serialize::InputArchive& archive,
                         const std::string& prefix = "normalizer");

  /// Stand-alone file (atomic write); load errors name the file.
  void save(const std::filesystem::path& path) const;
  static Normalizer load(const std::filesystem::path& path);

 private:
  std::map<std::string, FieldNormalizer> fields_;
};

}  // namespace hcp::data
