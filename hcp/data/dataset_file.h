// Demonstration datasets on disk: HDF5 files in the robomimic layout (docs/data.md).
//
//   /data                       attrs: total (int64, sum of num_samples), env (string, optional
//                               when reading: robomimic files keep it inside env_args),
//                               env_args (string, a JSON object)
//   /data/demo_<i>              i = 0..N-1 when written; read in numeric order (demo_2 before
//                               demo_10), gaps allowed; attr num_samples (int64 = n) plus any
//                               string attrs (Episode::attrs, e.g. source_file)
//   /data/demo_<i>/actions      [n, Da] float32
//   /data/demo_<i>/obs/<key>    [n, D...] float32 (low-dim) or [n, H, W, C] uint8 (images)
//
// Other objects (robomimic's states, rewards, dones, next_obs, /mask) are ignored when reading.
// Strings are written as variable-length UTF-8 (what h5py writes); fixed-length strings are
// also read. Every file or layout problem is one hcp::Error line naming the file, the episode
// and the key, e.g. "data.h5: data/demo_3/obs/agent_pos: 119 rows, but actions has 120".
//
// The serial HDF5 library is not thread-safe, so every call into it from this module is
// serialized by one process-wide lock; a DatasetFile may be shared between threads.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "hcp/data/dataset_layout.h"
#include "hcp/data/episode.h"

namespace hcp::data {

/// numpy's name: "float32" or "uint8".
const char* element_type_name(ElementType type);

/// How write_dataset stores the arrays (every dataset is chunked).
struct WriteOptions {
  int compression_level = 4;              ///< gzip (deflate) level 0-9; 0 writes uncompressed
  bool shuffle = true;                    ///< byte-shuffle before gzip: smaller float data
  std::int64_t lowdim_chunk_rows = 1024;  ///< rows per chunk of float32 arrays (capped at n)
  std::int64_t image_chunk_rows = 1;      ///< frames per chunk of uint8 images (capped at n):
                                          ///< one frame per chunk keeps random access cheap
};

/// The checks write_dataset runs before writing (the same rules open() applies to a file):
/// at least one episode; actions defined, 2-D [n, Da] float32 with n >= 1; at least one obs
/// key, each [n, D...] float32 or [n, H, W, C] uint8 with the same n; no zero-size dimension;
/// the same obs keys, per-step shapes and types in every episode; obs keys free of '/';
/// attr names non-empty and not "num_samples"; no NaN or Inf in any float32 array.
/// Tensors may be on any device and non-contiguous. Throws hcp::Error("<source>: data/demo_<i>
/// /...: problem"), where `source` names the file about to be written.
void validate_episodes(const std::vector<Episode>& episodes, const std::string& source);

/// Writes `episodes` as demo_0..demo_<N-1> to `path` (folders created as needed). Validates
/// first and throws before creating anything; the file appears atomically
/// (hcp::write_path_atomic), so a failing write leaves neither a partial file nor a changed
/// previous one.
void write_dataset(const std::filesystem::path& path, const std::vector<Episode>& episodes,
                   const DatasetMeta& meta, const WriteOptions& options = {});

/// An open dataset. open() checks the layout of every episode from metadata alone (shapes,
/// types, num_samples, total), so it is cheap even for image datasets; the arrays are read per
/// episode on demand, and every float32 array read is checked for NaN and Inf.
class DatasetFile {
 public:
  /// Opens and validates `path`; throws hcp::Error for a missing, non-HDF5, truncated or
  /// malformed file (see the top of this header).
  static DatasetFile open(const std::filesystem::path& path);

  DatasetFile(DatasetFile&&) noexcept;
  DatasetFile& operator=(DatasetFile&&) noexcept;
  ~DatasetFile();

  const std::filesystem::path& path() const;
  const DatasetMeta& meta() const;

  std::size_t num_episodes() const;
  /// Sum of the episode lengths (equal to the /data attr total).
  std::int64_t total_steps() const;
  /// Number of steps n of episode `index` (0-based, in numeric order of the demo groups).
  std::int64_t episode_length(std::size_t index) const;
  /// The group name of episode `index`, e.g. "demo_3".
  const std::string& episode_name(std::size_t index) const;

  /// The actions array: step_shape [Da].
  const ArrayInfo& actions_info() const;
  /// One entry per obs key, sorted by key.
  const std::vector<ArrayInfo>& obs_info() const;
  /// The obs keys, sorted.
  std::vector<std::string> obs_keys() const;
  /// The arrays' layout as plain values (path, actions, obs).
  DatasetLayout layout() const;

  /// Reads one episode: actions [n, Da] float32, obs per key [n, ...], and the string attrs of
  /// its group. CPU, contiguous tensors. Throws hcp::Error for an index out of range, a read
  /// failure (e.g. a damaged chunk) or NaN/Inf (naming the key and the first bad row).
  Episode read_episode(std::size_t index) const;
  /// Reads every episode in order (meant for small low-dim datasets).
  std::vector<Episode> read_all() const;

 private:
  struct Impl;
  explicit DatasetFile(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcp::data
