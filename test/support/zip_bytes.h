// Finding a record's data inside a zip (a checkpoint or a TorchScript archive), to damage it in
// tests without touching the zip's structure. Reads the central directory: LibTorch's local
// headers defer the sizes to a data descriptor.
#pragma once

#include <cstddef>
#include <string>

namespace hcp::test {

/// The offset of the middle byte of the largest record whose name contains `name_part`, or
/// std::string::npos when there is none.
inline std::size_t middle_of_largest_record(const std::string& bytes,
                                            const std::string& name_part) {
  const auto u16 = [&](std::size_t at) {
    return static_cast<std::size_t>(static_cast<unsigned char>(bytes[at])) |
           static_cast<std::size_t>(static_cast<unsigned char>(bytes[at + 1])) << 8;
  };
  const auto u32 = [&](std::size_t at) { return u16(at) | u16(at + 2) << 16; };
  std::size_t target = std::string::npos, largest = 0;
  for (std::size_t at = bytes.find("PK\x01\x02");
       at != std::string::npos && at + 46 <= bytes.size(); at = bytes.find("PK\x01\x02", at + 46)) {
    const std::size_t size = u32(at + 24), name = u16(at + 28), local = u32(at + 42);
    if (bytes.substr(at + 46, name).find(name_part) == std::string::npos || size <= largest)
      continue;
    largest = size;
    target = local + 30 + u16(local + 26) + u16(local + 28) + size / 2;
  }
  return target;
}

/// `bytes` with the 8 bytes at `at` inverted.
inline std::string flipped(std::string bytes, std::size_t at) {
  for (std::size_t k = 0; k < 8 && at + k < bytes.size(); ++k) {
    bytes[at + k] = static_cast<char>(~bytes[at + k]);
  }
  return bytes;
}

}  // namespace hcp::test
