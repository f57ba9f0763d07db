// Integrity of a zip archive's records, checked before LibTorch reads it. LibTorch writes
// checkpoints and TorchScript archives as stored (uncompressed) zips with a CRC-32 per record,
// but its reader (1.13) never checks them: a flipped byte inside a tensor loads silently as a
// different weight. verify_zip_records recomputes every record's CRC-32 against the central
// directory, so a damaged file is one clear error instead.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "hcp/core/error.h"

namespace hcp {

/// What verify_zip_records found wrong; the message starts with the path.
class ZipError : public Error {
 public:
  enum class Kind { unreadable, corrupt_record };
  /// The message is "<path>: <problem>".
  ZipError(Kind kind, const std::filesystem::path& path, const std::string& problem)
      : Error(path.string() + ": " + problem), kind_(kind), problem_(problem) {}
  Kind kind() const { return kind_; }
  /// What is wrong, without the path.
  const std::string& problem() const { return problem_; }

 private:
  Kind kind_;
  std::string problem_;
};

/// CRC-32 (IEEE 802.3, as zip uses), continuing from `crc` (0 to start).
std::uint32_t crc32(std::string_view bytes, std::uint32_t crc = 0);

struct ZipCheck {
  std::int64_t records = 0;  ///< records whose CRC-32 was recomputed
  std::int64_t bytes = 0;    ///< their data bytes
};

/// Throws ZipError "<path>: ..." when the file is not a readable zip (unreadable: no end-of-
/// central-directory record, offsets outside the file, damaged headers) or a stored record's data
/// does not match its CRC-32 (corrupt_record). Compressed records are not inflated and are skipped
/// (LibTorch writes none).
ZipCheck verify_zip_records(const std::filesystem::path& path);

}  // namespace hcp
