// libFuzzer harness: the HDF5 dataset reader (hcp/data/dataset_file.h) on arbitrary bytes written
// to a temp file: open() and its layout checks, then every episode read back with its NaN/Inf
// check. The seeds (corpus/dataset/, written by make_dataset_seeds.cpp) are small valid files;
// byte mutations land mostly in HDF5's own metadata, so this harness tests Debian's libhdf5
// 1.10.8 more than hcp: it finds memory errors inside the library within a minute (a
// heap-use-after-free under H5Aexists, docs/testing.md), which hcp cannot fix. It is therefore not
// in fuzz.sh's default list; fuzz_dataset (valid containers, fuzzed layouts) is.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("hcp-fuzz-dataset-bytes-" + std::to_string(::getpid()) + ".h5");
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const hcp::data::DatasetFile file = hcp::data::DatasetFile::open(path);
    (void)file.layout();
    for (std::size_t i = 0; i < file.num_episodes(); ++i) (void)file.read_episode(i);
  } catch (const hcp::Error&) {
  }
  return 0;
}
