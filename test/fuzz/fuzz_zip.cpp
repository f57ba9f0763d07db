// libFuzzer harness: the CRC-32 check that runs on checkpoints and TorchScript archives before
// LibTorch reads them (hcp/core/zip_integrity.h), on arbitrary bytes written to a file.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "hcp/core/zip_integrity.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("hcp-fuzz-zip-" + std::to_string(::getpid()));
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    (void)hcp::verify_zip_records(path);
  } catch (const hcp::ZipError&) {
  }
  return 0;
}
