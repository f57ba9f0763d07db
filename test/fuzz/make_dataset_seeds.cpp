// Writes the seed corpus of fuzz_dataset (small valid robomimic-layout HDF5 files) with the
// library's own writer: build-fuzz/make_dataset_seeds DIR. scripts/fuzz.sh runs it before the
// dataset harness; test/fuzz/corpus/dataset/ holds the committed copies.
#include <ATen/ATen.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "hcp/data/dataset_file.h"

namespace {

hcp::data::Episode lowdim_episode(std::int64_t n, double offset) {
  hcp::data::Episode e;
  e.actions = at::arange(n * 2, at::kFloat).reshape({n, 2}).div(10).add(offset);
  e.obs["agent_pos"] = at::arange(n * 3, at::kFloat).reshape({n, 3}).mul(-0.5);
  e.attrs["source_file"] = "seed_" + std::to_string(n) + ".pkl";
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_dataset_seeds DIR\n");
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  const hcp::data::DatasetMeta meta{"avoiding", R"({"settings": {"max_steps": 5}})"};

  hcp::data::WriteOptions plain;
  plain.compression_level = 0;
  plain.shuffle = false;
  hcp::data::write_dataset(dir / "lowdim_plain.h5", {lowdim_episode(3, 0), lowdim_episode(2, 1)},
                           meta, plain);

  hcp::data::WriteOptions gzip;  // the default: gzip 4 with shuffle
  gzip.lowdim_chunk_rows = 2;
  hcp::data::write_dataset(dir / "lowdim_gzip.h5", {lowdim_episode(4, 0)}, meta, gzip);

  hcp::data::Episode image = lowdim_episode(2, 0);
  image.obs["image"] = at::arange(2 * 4 * 4 * 3, at::kByte).reshape({2, 4, 4, 3});
  hcp::data::write_dataset(dir / "image_plain.h5", {image}, {"pusht", "{}"}, plain);
  return 0;
}
