// libFuzzer harness: the zarr v2 reader of `hcp import zarr` (hcp/data/zarr_array.h) on arbitrary
// bytes. An input is a 2-byte little-endian length L, a .zarray text of L bytes, then the stored
// bytes of one chunk: the header is parsed, and when it parses (and a chunk is at most 1 MiB) the
// chunk is decoded against it. Every failure must be an hcp::Error; a crash, a leak or undefined
// behaviour is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "hcp/core/error.h"
#include "hcp/data/zarr_array.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::size_t header =
      static_cast<std::size_t>(data[0]) | (static_cast<std::size_t>(data[1]) << 8);
  if (2 + header > size) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 2, header);
  const std::string chunk(reinterpret_cast<const char*>(data) + 2 + header, size - 2 - header);
  try {
    const hcp::data::ZarrArrayMeta meta = hcp::data::parse_zarray(text, "fuzz/.zarray");
    if (meta.chunk_elements() * meta.item_size <= (1 << 20)) {
      (void)hcp::data::decode_zarr_chunk(meta, chunk, "fuzz/0");
    }
  } catch (const hcp::Error&) {
  }
  return 0;
}
