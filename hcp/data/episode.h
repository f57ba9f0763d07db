// One demonstration (episode) in memory, and the dataset-level metadata of the HDF5 layout
// (robomimic layout, docs/data.md).
//
// Tensor contracts (CPU tensors, contiguous):
//   actions   [n, Da] float32
//   obs[key]  [n, D...] float32 for low-dim keys; [n, H, W, C] uint8 for images
#pragma once

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <map>
#include <string>

namespace hcp::data {

struct Episode {
  at::Tensor actions;                          ///< [n, Da] float32
  std::map<std::string, at::Tensor> obs;       ///< per key [n, ...]; float32, or uint8 images
  std::map<std::string, std::string> attrs;    ///< string attributes, e.g. "source_file"

  /// Number of steps n (rows of `actions`).
  std::int64_t length() const { return actions.defined() ? actions.size(0) : 0; }
};

/// Attributes of the /data group.
struct DatasetMeta {
  std::string env;                   ///< environment name, e.g. "avoiding"
  std::string env_args = "{}";       ///< JSON object: how the data was made (env settings, source)
};

}  // namespace hcp::data
