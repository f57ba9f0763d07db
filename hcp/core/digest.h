// Content digests for the experiment pipeline's stage cache (hcp/experiment/stage_cache.h): a
// stage's folder is named by the digest of the config it depends on, and a stage remembers the
// digests of the files it consumed, so that a changed input is noticed.
//
// FNV-1a, 64 bit, printed as 16 hex digits. Not cryptographic: it guards against accidents (an
// edited config, a regenerated dataset), not against adversaries.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace hcp {

/// Incremental FNV-1a 64.
class Digest {
 public:
  Digest& add(std::string_view bytes);
  /// The same for `size` raw bytes at `data` (a float array, a tensor's storage).
  Digest& add_bytes(const void* data, std::size_t size) {
    return add(std::string_view(static_cast<const char*>(data), size));
  }
  std::uint64_t value() const { return state_; }
  std::string hex() const;  ///< 16 lower-case hex digits

 private:
  std::uint64_t state_ = 0xCBF29CE484222325ULL;
};

/// Digest of a text (a YAML section, a key).
std::string digest_text(std::string_view text);

/// Digest of a file's bytes. Throws Error "path: cannot read ..." for a missing or unreadable file.
std::string digest_file(const std::filesystem::path& path);

}  // namespace hcp
