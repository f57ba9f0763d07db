// What a dataset file holds, as plain values: the per-step layout of its arrays. Code that needs
// only the shapes (the policy's shape resolution, hcp/policy/obs_preprocess.h) uses this and
// builds without HDF5; dataset_file.h reads it from a file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace hcp::data {

/// Element type of a stored array. Only these two exist in the layout.
enum class ElementType { kFloat32, kUInt8 };

/// Layout of one array of every episode: the same in all episodes except for the row count n.
struct ArrayInfo {
  std::string name;  ///< "actions", or the obs key, e.g. "agent_pos"
  ElementType type = ElementType::kFloat32;
  std::vector<std::int64_t> step_shape;  ///< shape of one step: [Da], [D...] or [H, W, C]

  /// uint8 arrays are images [H, W, C]; float32 arrays are low-dim.
  bool is_image() const { return type == ElementType::kUInt8; }
  /// Number of values per step (product of step_shape).
  std::int64_t step_numel() const {
    std::int64_t numel = 1;
    for (const std::int64_t d : step_shape) numel *= d;
    return numel;
  }
};

/// A dataset's arrays: DatasetFile::layout() of an open file.
struct DatasetLayout {
  std::filesystem::path path;  ///< the file, for messages
  ArrayInfo actions;           ///< [Da] per step
  std::vector<ArrayInfo> obs;  ///< per obs key, sorted by name
  /// The obs keys, in order.
  std::vector<std::string> obs_keys() const {
    std::vector<std::string> out;
    for (const ArrayInfo& info : obs) out.push_back(info.name);
    return out;
  }
};

}  // namespace hcp::data
