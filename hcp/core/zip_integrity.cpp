#include "hcp/core/zip_integrity.h"

#include <array>
#include <fstream>
#include <string>
#include <vector>

namespace hcp {
namespace {

// Slicing-by-8 tables: t[0] is the byte-wise table, t[k][n] the CRC of n followed by k zero bytes
// (about 4x the byte-wise speed: a checkpoint is read at roughly its disk speed).
using CrcTables = std::array<std::array<std::uint32_t, 256>, 8>;

const CrcTables& crc_tables() {
  static const CrcTables tables = [] {
    CrcTables t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
      t[0][n] = c;
    }
    for (std::size_t k = 1; k < 8; ++k) {
      for (std::size_t n = 0; n < 256; ++n)
        t[k][n] = (t[k - 1][n] >> 8) ^ t[0][t[k - 1][n] & 0xFFU];
    }
    return t;
  }();
  return tables;
}

std::uint64_t little_endian(const std::string& bytes, std::size_t at, int width) {
  std::uint64_t v = 0;
  for (int i = width - 1; i >= 0; --i) {
    v = (v << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  }
  return v;
}

class ZipFile {
 public:
  explicit ZipFile(const std::filesystem::path& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw ZipError(ZipError::Kind::unreadable, path, "cannot open the file");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
  }
  std::uint64_t size() const { return size_; }
  /// `count` bytes at `offset`; an error when they are not all inside the file.
  std::string read(std::uint64_t offset, std::uint64_t count, const char* what) {
    if (offset > size_ || count > size_ - offset)
      fail(std::string(what) + " lies outside the file");
    std::string out(static_cast<std::size_t>(count), '\0');
    in_.seekg(static_cast<std::streamoff>(offset));
    in_.read(out.data(), static_cast<std::streamsize>(count));
    if (!in_) fail(std::string("cannot read ") + what);
    return out;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw ZipError(ZipError::Kind::unreadable, path_, what);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
};

struct CentralDirectory {
  std::uint64_t offset = 0, size = 0, entries = 0;
};

// The end-of-central-directory record (and its zip64 form when the fields are saturated).
CentralDirectory find_central_directory(ZipFile& zip) {
  const std::uint64_t tail = std::min<std::uint64_t>(zip.size(), 22 + 65535);
  const std::string end = zip.read(zip.size() - tail, tail, "the end of the archive");
  const std::size_t at = end.rfind("PK\x05\x06");
  if (at == std::string::npos || at + 22 > end.size())
    zip.fail("no end-of-central-directory record");
  CentralDirectory cd{little_endian(end, at + 16, 4), little_endian(end, at + 12, 4),
                      little_endian(end, at + 10, 2)};
  if (cd.offset == 0xFFFFFFFFU || cd.size == 0xFFFFFFFFU || cd.entries == 0xFFFFU) {
    if (at < 20 || end.compare(at - 20, 4, "PK\x06\x07") != 0) zip.fail("no zip64 locator");
    const std::uint64_t record = little_endian(end, at - 20 + 8, 8);
    const std::string z64 = zip.read(record, 56, "the zip64 end record");
    if (z64.compare(0, 4, "PK\x06\x06") != 0) zip.fail("bad zip64 end record");
    cd = {little_endian(z64, 48, 8), little_endian(z64, 40, 8), little_endian(z64, 32, 8)};
  }
  return cd;
}

// A central header's zip64 extra field supplies the sizes and offset that are 0xFFFFFFFF.
void apply_zip64_extra(const std::string& extra, std::uint64_t& size, std::uint64_t& compressed,
                       std::uint64_t& local) {
  for (std::size_t at = 0; at + 4 <= extra.size();) {
    const std::uint64_t id = little_endian(extra, at, 2), length = little_endian(extra, at + 2, 2);
    if (id == 1) {
      std::size_t field = at + 4;
      for (std::uint64_t* value : {&size, &compressed, &local}) {
        if (*value != 0xFFFFFFFFU) continue;
        if (field + 8 > extra.size()) return;
        *value = little_endian(extra, field, 8);
        field += 8;
      }
      return;
    }
    at += 4 + static_cast<std::size_t>(length);
  }
}

}  // namespace

std::uint32_t crc32(std::string_view bytes, std::uint32_t crc) {
  const CrcTables& t = crc_tables();
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  std::size_t n = bytes.size();
  crc = ~crc;
  const auto word = [](const unsigned char* q) {
    return static_cast<std::uint32_t>(q[0]) | static_cast<std::uint32_t>(q[1]) << 8 |
           static_cast<std::uint32_t>(q[2]) << 16 | static_cast<std::uint32_t>(q[3]) << 24;
  };
  for (; n >= 8; p += 8, n -= 8) {
    const std::uint32_t one = crc ^ word(p), two = word(p + 4);
    crc = t[7][one & 0xFFU] ^ t[6][(one >> 8) & 0xFFU] ^ t[5][(one >> 16) & 0xFFU] ^
          t[4][one >> 24] ^ t[3][two & 0xFFU] ^ t[2][(two >> 8) & 0xFFU] ^
          t[1][(two >> 16) & 0xFFU] ^ t[0][two >> 24];
  }
  for (; n > 0; ++p, --n) crc = t[0][(crc ^ *p) & 0xFFU] ^ (crc >> 8);
  return ~crc;
}

ZipCheck verify_zip_records(const std::filesystem::path& path) {
  ZipFile zip(path);
  const CentralDirectory cd = find_central_directory(zip);
  const std::string directory = zip.read(cd.offset, cd.size, "the central directory");
  ZipCheck check;
  std::size_t at = 0;
  for (std::uint64_t e = 0; e < cd.entries; ++e) {
    if (at + 46 > directory.size() || directory.compare(at, 4, "PK\x01\x02") != 0) {
      zip.fail("central directory entry " + std::to_string(e) + " is damaged");
    }
    const auto method = little_endian(directory, at + 10, 2);
    const auto crc = static_cast<std::uint32_t>(little_endian(directory, at + 16, 4));
    std::uint64_t compressed = little_endian(directory, at + 20, 4);
    std::uint64_t size = little_endian(directory, at + 24, 4);
    const auto name_length = static_cast<std::size_t>(little_endian(directory, at + 28, 2));
    const auto extra_length = static_cast<std::size_t>(little_endian(directory, at + 30, 2));
    const auto comment_length = static_cast<std::size_t>(little_endian(directory, at + 32, 2));
    std::uint64_t local = little_endian(directory, at + 42, 4);
    if (at + 46 + name_length + extra_length > directory.size()) {
      zip.fail("central directory entry " + std::to_string(e) + " is damaged");
    }
    const std::string name = directory.substr(at + 46, name_length);
    apply_zip64_extra(directory.substr(at + 46 + name_length, extra_length), size, compressed,
                      local);
    at += 46 + name_length + extra_length + comment_length;
    if (method != 0) continue;  // compressed: not inflated here

    const std::string header = zip.read(local, 30, "a local header");
    if (header.compare(0, 4, "PK\x03\x04") != 0)
      zip.fail("the local header of '" + name + "' is damaged");
    const std::uint64_t data =
        local + 30 + little_endian(header, 26, 2) + little_endian(header, 28, 2);
    std::uint32_t actual = 0;
    constexpr std::uint64_t kChunk = 1 << 20;
    for (std::uint64_t done = 0; done < size; done += kChunk) {
      actual =
          crc32(zip.read(data + done, std::min(kChunk, size - done), "a record's data"), actual);
    }
    if (actual != crc) {
      throw ZipError(
          ZipError::Kind::corrupt_record, path,
          "record '" + name +
              "' is corrupt (its CRC-32 does not match): the file was damaged after it was "
              "written");
    }
    ++check.records;
    check.bytes += static_cast<std::int64_t>(size);
  }
  return check;
}

}  // namespace hcp
