#include "hcp/data/zarr_array.h"

#include <blosc.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>
#include <utility>

#include "hcp/core/error.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace hcp::data {
namespace {

// Bytes of `path`; refuses a missing or unreadable file.
std::string read_bytes(const fs::path& path, const char* what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw Error(path.string() + ": missing " + what);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open " + what);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(path.string() + ": cannot read " + what);
  return ss.str();
}

std::vector<std::int64_t> int_list(const json& j, const char* key, const std::string& source) {
  if (!j.contains(key) || !j[key].is_array() || j[key].empty()) {
    throw Error(source + ": '" + key + "' must be a non-empty list of integers");
  }
  std::vector<std::int64_t> out;
  for (const json& v : j[key]) {
    if (!v.is_number_integer()) throw Error(source + ": '" + key + "' must hold integers");
    out.push_back(v.get<std::int64_t>());
  }
  return out;
}

// a * b, refusing overflow past 2^62 (no array of ours comes near it).
std::int64_t checked_mul(std::int64_t a, std::int64_t b, const std::string& source) {
  constexpr std::int64_t kLimit = std::int64_t{1} << 62;
  if (a != 0 && b > kLimit / a) throw Error(source + ": the array is implausibly large");
  return a * b;
}

// The .zarray text as a JSON object of zarr_format 2.
json zarray_json(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(source + ": not JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object()) throw Error(source + ": not a JSON object");
  if (!j.contains("zarr_format") || j["zarr_format"] != 2) {
    throw Error(source + ": unsupported zarr_format (only 2 is read)");
  }
  return j;
}

// Sets meta's shape and chunks; refuses mismatched or implausible ones. The element counts of
// the array and of a chunk.
std::pair<std::int64_t, std::int64_t> zarray_shape(const json& j, const std::string& source,
                                                   ZarrArrayMeta& meta) {
  meta.shape = int_list(j, "shape", source);
  meta.chunks = int_list(j, "chunks", source);
  if (meta.chunks.size() != meta.shape.size()) {
    throw Error(source + ": 'chunks' has " + std::to_string(meta.chunks.size()) +
                " dimensions, 'shape' has " + std::to_string(meta.shape.size()));
  }
  if (meta.shape.size() > 8) throw Error(source + ": more than 8 dimensions");
  std::int64_t total = 1, chunk_total = 1;
  for (std::size_t d = 0; d < meta.shape.size(); ++d) {
    if (meta.shape[d] < 0) throw Error(source + ": negative 'shape'");
    if (meta.chunks[d] < 1) throw Error(source + ": 'chunks' must be >= 1");
    total = checked_mul(total, meta.shape[d], source);
    chunk_total = checked_mul(chunk_total, meta.chunks[d], source);
  }
  return {total, chunk_total};
}

// Sets meta's dtype (text, type and item size); refuses any but the ones we read.
void zarray_dtype(const json& j, const std::string& source, ZarrArrayMeta& meta) {
  if (!j.contains("dtype") || !j["dtype"].is_string()) {
    throw Error(source + ": 'dtype' must be a string (structured dtypes are not supported)");
  }
  meta.dtype_text = j["dtype"].get<std::string>();
  const std::string& t = meta.dtype_text;
  if (t == "<f4") {
    meta.dtype = ZarrDtype::kFloat32, meta.item_size = 4;
  } else if (t == "<f8") {
    meta.dtype = ZarrDtype::kFloat64, meta.item_size = 8;
  } else if (t == "<i4") {
    meta.dtype = ZarrDtype::kInt32, meta.item_size = 4;
  } else if (t == "<i8") {
    meta.dtype = ZarrDtype::kInt64, meta.item_size = 8;
  } else if (t == "|u1" || t == "<u1") {
    meta.dtype = ZarrDtype::kUint8, meta.item_size = 1;
  } else {
    throw Error(source + ": unsupported dtype '" + t +
                "' (read: <f4, <f8, <i4, <i8, |u1; little-endian only)");
  }
}

// Sets meta's compressor (none, or a Blosc codec this libblosc has); refuses any other.
void zarray_compressor(const json& j, const std::string& source, ZarrArrayMeta& meta) {
  if (!j.contains("compressor")) throw Error(source + ": no 'compressor' (null for none)");
  const json& c = j["compressor"];
  if (c.is_null()) return;
  if (!c.is_object() || !c.contains("id") || !c["id"].is_string()) {
    throw Error(source + ": 'compressor' must be null or an object with an 'id'");
  }
  if (c["id"] != "blosc") {
    throw Error(source + ": unsupported compressor '" + c["id"].get<std::string>() +
                "' (read: blosc, or null)");
  }
  meta.blosc = true;
  meta.blosc_codec = c.contains("cname") && c["cname"].is_string() ? c["cname"].get<std::string>()
                                                                   : std::string("blosclz");
  if (blosc_compname_to_compcode(meta.blosc_codec.c_str()) < 0) {
    throw Error(source + ": Blosc codec '" + meta.blosc_codec +
                "' is not in this libblosc (it has " + blosc_list_compressors() + ")");
  }
}

}  // namespace

std::int64_t ZarrArrayMeta::elements() const {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  return n;
}

std::int64_t ZarrArrayMeta::chunk_elements() const {
  std::int64_t n = 1;
  for (std::int64_t d : chunks) n *= d;
  return n;
}

ZarrArrayMeta parse_zarray(const std::string& text, const std::string& source) {
  const json j = zarray_json(text, source);
  ZarrArrayMeta meta;
  const auto [total, chunk_total] = zarray_shape(j, source, meta);

  zarray_dtype(j, source, meta);
  checked_mul(chunk_total, meta.item_size, source);
  checked_mul(total, meta.item_size, source);

  if (!j.contains("order") || j["order"] != "C") {
    throw Error(source + ": unsupported order " +
                (j.contains("order") ? j["order"].dump() : "(none)") + " (only \"C\" is read)");
  }
  if (j.contains("filters") && !j["filters"].is_null() &&
      !(j["filters"].is_array() && j["filters"].empty())) {
    throw Error(source + ": unsupported filters " + j["filters"].dump() + " (only null is read)");
  }
  zarray_compressor(j, source, meta);
  if (j.contains("dimension_separator")) {
    const json& s = j["dimension_separator"];
    if (s == ".") {
      meta.separator = '.';
    } else if (s == "/") {
      meta.separator = '/';
    } else {
      throw Error(source + ": unsupported dimension_separator " + s.dump() + " (\".\" or \"/\")");
    }
  }
  return meta;
}

std::vector<std::uint8_t> decode_zarr_chunk(const ZarrArrayMeta& meta, const std::string& bytes,
                                            const std::string& source) {
  const std::size_t want = static_cast<std::size_t>(meta.chunk_elements() * meta.item_size);
  std::vector<std::uint8_t> out(want);
  if (!meta.blosc) {
    if (bytes.size() != want) {
      throw Error(source + ": " + std::to_string(bytes.size()) + " bytes, a chunk is " +
                  std::to_string(want) + (bytes.size() < want ? " (truncated)" : ""));
    }
    std::memcpy(out.data(), bytes.data(), want);
    return out;
  }
  if (bytes.size() < BLOSC_MIN_HEADER_LENGTH) {
    throw Error(source + ": " + std::to_string(bytes.size()) +
                " bytes, shorter than a Blosc header (truncated)");
  }
  std::size_t nbytes = 0, cbytes = 0, blocksize = 0;
  blosc_cbuffer_sizes(bytes.data(), &nbytes, &cbytes, &blocksize);
  if (cbytes != bytes.size()) {
    throw Error(source + ": the Blosc header announces " + std::to_string(cbytes) +
                " bytes, the file has " + std::to_string(bytes.size()) +
                (bytes.size() < cbytes ? " (truncated)" : ""));
  }
  if (nbytes != want) {
    throw Error(source + ": decompresses to " + std::to_string(nbytes) + " bytes, a chunk is " +
                std::to_string(want));
  }
  std::size_t validated = 0;
  if (blosc_cbuffer_validate(bytes.data(), bytes.size(), &validated) != 0 || validated != want) {
    throw Error(source + ": not a valid Blosc buffer");
  }
  if (want > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw Error(source + ": a chunk of " + std::to_string(want) + " bytes is too large for Blosc");
  }
  const int got = blosc_decompress_ctx(bytes.data(), out.data(), want, 1);
  if (got < 0 || static_cast<std::size_t>(got) != want) {
    throw Error(source + ": corrupt Blosc data (decompression " +
                (got < 0 ? "failed, code " + std::to_string(got)
                         : "gave " + std::to_string(got) + " bytes") +
                ")");
  }
  return out;
}

ZarrArray read_zarr_array(const fs::path& dir) {
  const fs::path header = dir / ".zarray";
  ZarrArray array;
  array.meta = parse_zarray(read_bytes(header, "zarr array header .zarray"), header.string());
  const ZarrArrayMeta& m = array.meta;
  const std::size_t item = static_cast<std::size_t>(m.item_size);
  array.bytes.assign(static_cast<std::size_t>(m.elements()) * item, 0);
  if (m.elements() == 0) return array;

  std::error_code ec;
  const fs::path root = fs::canonical(dir, ec);
  if (ec) throw Error(dir.string() + ": cannot resolve the array folder");
  const std::size_t rank = m.shape.size();
  std::vector<std::int64_t> grid(rank), index(rank, 0);
  for (std::size_t d = 0; d < rank; ++d) grid[d] = (m.shape[d] + m.chunks[d] - 1) / m.chunks[d];

  // Strides (in elements) of the array and of one chunk, C order.
  std::vector<std::int64_t> stride(rank, 1), cstride(rank, 1);
  for (std::size_t d = rank - 1; d-- > 0;) {
    stride[d] = stride[d + 1] * m.shape[d + 1];
    cstride[d] = cstride[d + 1] * m.chunks[d + 1];
  }
  while (true) {
    std::string key;
    for (std::size_t d = 0; d < rank; ++d) {
      if (d) key += m.separator;
      key += std::to_string(index[d]);
    }
    const fs::path chunk_path = dir / key;
    const fs::path resolved = fs::weakly_canonical(chunk_path, ec);
    const std::string rel = ec ? std::string("..") : resolved.lexically_relative(root).string();
    if (rel.empty() || rel.rfind("..", 0) == 0) {
      throw Error(chunk_path.string() + ": the chunk resolves outside the array folder " +
                  root.string());
    }
    const std::vector<std::uint8_t> chunk =
        decode_zarr_chunk(m, read_bytes(chunk_path, "zarr chunk"), chunk_path.string());

    // Copy the chunk's part inside the array, one innermost run at a time.
    std::vector<std::int64_t> extent(rank), local(rank, 0);
    for (std::size_t d = 0; d < rank; ++d) {
      extent[d] = std::min(m.chunks[d], m.shape[d] - index[d] * m.chunks[d]);
    }
    const std::size_t run = static_cast<std::size_t>(extent[rank - 1]) * item;
    while (true) {
      std::int64_t dst = 0, src = 0;
      for (std::size_t d = 0; d < rank; ++d) {
        dst += (index[d] * m.chunks[d] + local[d]) * stride[d];
        src += local[d] * cstride[d];
      }
      std::memcpy(array.bytes.data() + dst * item, chunk.data() + src * item, run);
      std::size_t d = rank - 1;
      while (d-- > 0) {
        if (++local[d] < extent[d]) break;
        local[d] = 0;
      }
      if (d == static_cast<std::size_t>(-1)) break;
    }

    std::size_t d = rank;
    while (d-- > 0) {
      if (++index[d] < grid[d]) break;
      index[d] = 0;
    }
    if (d == static_cast<std::size_t>(-1)) break;
  }
  return array;
}

void check_zarr_group(const fs::path& dir) {
  const fs::path header = dir / ".zgroup";
  const std::string text = read_bytes(header, "zarr group header .zgroup");
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(header.string() + ": not JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object() || !j.contains("zarr_format") || j["zarr_format"] != 2) {
    throw Error(header.string() + ": unknown zarr group (zarr_format 2 expected)");
  }
}

std::vector<std::string> zarr_group_arrays(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory() && fs::exists(entry.path() / ".zarray")) {
      names.push_back(entry.path().filename().string());
    }
  }
  if (ec) throw Error(dir.string() + ": cannot list the group (" + ec.message() + ")");
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace hcp::data
