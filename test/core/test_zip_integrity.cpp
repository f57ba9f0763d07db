// verify_zip_records: the CRC-32 check that LibTorch's archive reader leaves out.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "hcp/core/zip_integrity.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;

namespace {

// A LibTorch archive (what checkpoints are) with one 4096-float tensor.
fs::path write_archive(const fs::path& path) {
  torch::serialize::OutputArchive archive;
  archive.write("w", torch::arange(4096, torch::kFloat32));
  archive.save_to(path.string());
  return path;
}

hcp::ZipError::Kind failure(const fs::path& path, std::string& message) {
  try {
    hcp::verify_zip_records(path);
  } catch (const hcp::ZipError& e) {
    message = e.what();
    return e.kind();
  }
  FAIL("no error for " << path);
  return hcp::ZipError::Kind::unreadable;
}

}  // namespace

TEST_CASE("crc32 gives the standard check value", "[core][zip]") {
  CHECK(hcp::crc32("123456789") == 0xCBF43926U);
  CHECK(hcp::crc32("") == 0U);
  CHECK(hcp::crc32("6789", hcp::crc32("12345")) == 0xCBF43926U);  // incremental
}

TEST_CASE("every record of a LibTorch archive is checked; a flipped byte is named", "[core][zip]") {
  hcp::test::TempDir dir;
  const fs::path good = write_archive(dir.path() / "a.pt");
  const hcp::ZipCheck check = hcp::verify_zip_records(good);
  CHECK(check.records >= 3);  // data.pkl, the tensor, version (and more)
  CHECK(check.bytes >= 4096 * 4);

  std::string bytes = hcp::test::read_text(good);
  const float marker = 2048.0f;  // element 2048 of arange, inside the tensor record
  const std::string needle(reinterpret_cast<const char*>(&marker), sizeof marker);
  const std::size_t at = bytes.find(needle);
  REQUIRE(at != std::string::npos);
  bytes[at] = static_cast<char>(bytes[at] ^ 0x01);
  const fs::path flipped = dir.write("flipped.pt", bytes);
  std::string message;
  CHECK(failure(flipped, message) == hcp::ZipError::Kind::corrupt_record);
  CHECK_THAT(message, Catch::StartsWith(flipped.string() + ": record '") &&
                          Catch::Contains("/data/") &&
                          Catch::EndsWith("is corrupt (its CRC-32 does not match): the file was "
                                          "damaged after it was written"));

  const std::string original = hcp::test::read_text(good);
  for (const std::size_t keep :
       {std::size_t{0}, std::size_t{10}, original.size() / 2, original.size() - 10}) {
    INFO("truncated to " << keep);
    const fs::path cut = dir.write("cut.pt", original.substr(0, keep));
    CHECK(failure(cut, message) == hcp::ZipError::Kind::unreadable);
    CHECK_THAT(message, Catch::StartsWith(cut.string() + ": "));
  }
  const fs::path junk = dir.write("junk.pt", std::string(100, 'x'));
  CHECK(failure(junk, message) == hcp::ZipError::Kind::unreadable);
  CHECK(message == junk.string() + ": no end-of-central-directory record");
}
