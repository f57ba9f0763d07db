// A reader for zarr v2 arrays on disk (the format Diffusion Policy's ReplayBuffer saves,
// docs/data.md): a folder with a `.zarray` JSON header and one file per chunk, named by the
// chunk's grid index ("3.0.0", or "3/0/0" with dimension_separator "/").
//
// Supported: zarr_format 2, order "C", filters null, compressor null or Blosc (any codec the
// installed libblosc decodes; Debian's decodes zstd, lz4, zlib, blosclz and snappy), dtypes
// little-endian float32/float64/int32/int64 and uint8. Everything else is refused. A chunk file
// must be there (no fill_value holes), must hold exactly the bytes its Blosc header announces,
// and must decompress to exactly one full chunk (zarr v2 stores edge chunks at full size). A
// chunk path that resolves (through links) outside the array's folder is refused. Every problem
// is one hcp::Error line naming the file and what is wrong.
//
// No torch here: the fuzz harness (test/fuzz/fuzz_zarr.cpp) links this file alone.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace hcp::data {

enum class ZarrDtype { kFloat32, kFloat64, kInt32, kInt64, kUint8 };

/// The header of one array (`.zarray`).
struct ZarrArrayMeta {
  std::vector<std::int64_t> shape;   ///< at least one dimension
  std::vector<std::int64_t> chunks;  ///< per dimension, >= 1
  ZarrDtype dtype = ZarrDtype::kFloat32;
  std::string dtype_text;   ///< as written, e.g. "<f4"
  int item_size = 4;        ///< bytes per element
  bool blosc = false;       ///< Blosc-compressed chunks; false: raw bytes
  std::string blosc_codec;  ///< e.g. "zstd" (informative; the chunk header decides)
  char separator = '.';     ///< between the chunk key's indices

  std::int64_t elements() const;        ///< product of shape
  std::int64_t chunk_elements() const;  ///< product of chunks
};

/// Parses a `.zarray` text; errors read "<source>: <problem>".
ZarrArrayMeta parse_zarray(const std::string& text, const std::string& source);

/// Decodes the stored bytes of one chunk into exactly chunk_elements() * item_size bytes;
/// errors read "<source>: <problem>" (truncated, corrupt, wrong size).
std::vector<std::uint8_t> decode_zarr_chunk(const ZarrArrayMeta& meta, const std::string& bytes,
                                            const std::string& source);

/// A whole array in C order, little-endian elements of meta.dtype.
struct ZarrArray {
  ZarrArrayMeta meta;
  std::vector<std::uint8_t> bytes;  ///< elements() * item_size
};

/// Reads `dir` (a folder holding `.zarray` and the chunk files).
ZarrArray read_zarr_array(const std::filesystem::path& dir);

/// Checks that `dir` is a zarr v2 group (a `.zgroup` with zarr_format 2).
void check_zarr_group(const std::filesystem::path& dir);

/// The names of the arrays directly inside group `dir` (sub-folders with a `.zarray`), sorted.
std::vector<std::string> zarr_group_arrays(const std::filesystem::path& dir);

}  // namespace hcp::data
