// libFuzzer harness: the robomimic layout rules of the HDF5 dataset reader (hcp/data/
// dataset_file.h). The input bytes drive the HDF5 writer to make a valid HDF5 container whose
// content is fuzzed: /data present or not, a group or a dataset; its attrs total, env and env_args
// of any type or missing; demo_<k> names; num_samples of any type; actions and obs/<key> with any
// element type, rank, dimensions (0 included), storage, NaN/Inf values, or the wrong object kind.
// Then open() and every read_episode() run on the file. A refused file is one hcp::Error;
// anything else (a crash, a sanitizer report, another exception) is a finding. (Byte mutations of
// the container itself test libhdf5 instead: fuzz_dataset_bytes.cpp.)
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"

namespace {

// Owns an HDF5 identifier of the writer (the reader has its own, hcp/data/detail/hdf5_io.h).
struct Id {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Id() {
    if (id >= 0) close(id);
  }
};

// A choice that is usually not taken: 1 in n, and never once the input is used up (so that the
// shortest inputs describe a valid file, and the fuzzer works outward from it).
bool odd(FuzzedDataProvider& in, int n) { return in.ConsumeIntegralInRange(0, n - 1) == n - 1; }

std::string fuzzed_name(FuzzedDataProvider& in, const std::string& usual) {
  switch (in.ConsumeIntegralInRange(0, 5)) {
    case 4:
      return in.ConsumeRandomLengthString(12);
    case 5:
      return usual + std::to_string(in.ConsumeIntegralInRange(-3, 200));
    default:
      return usual;
  }
}

// A string attribute (0: variable length, 1: fixed length), an int64 (2), a float64 or int32 (3)
// or one with a null dataspace (4); usually of kind `usual`.
void write_attribute(hid_t object, const std::string& name, FuzzedDataProvider& in, int usual,
                     const std::string& usual_text, std::int64_t usual_number) {
  if (name.empty() || H5Aexists(object, name.c_str()) > 0) return;
  const int kind = odd(in, 6) ? in.ConsumeIntegralInRange(0, 4) : usual;
  Id space{kind == 4 ? H5Screate(H5S_NULL) : H5Screate(H5S_SCALAR), H5Sclose};
  if (kind <= 1) {
    const std::string text = odd(in, 4) ? in.ConsumeRandomLengthString(40) : usual_text;
    Id type{H5Tcopy(H5T_C_S1), H5Tclose};
    if (kind == 0) {
      H5Tset_size(type.id, H5T_VARIABLE);
      H5Tset_cset(type.id, H5T_CSET_UTF8);
      Id attr{H5Acreate2(object, name.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose};
      const char* value = text.c_str();
      H5Awrite(attr.id, type.id, &value);
    } else {
      H5Tset_size(type.id, text.empty() ? 1 : text.size());
      Id attr{H5Acreate2(object, name.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose};
      H5Awrite(attr.id, type.id, text.empty() ? "" : text.data());
    }
    return;
  }
  const std::int64_t number = odd(in, 4) ? in.ConsumeIntegral<std::int64_t>() : usual_number;
  const double real = static_cast<double>(number) + (in.ConsumeBool() ? 0.5 : 0.0);
  const std::int32_t small = static_cast<std::int32_t>(number);
  const hid_t type =
      kind == 2 ? H5T_NATIVE_INT64 : (in.ConsumeBool() ? H5T_NATIVE_DOUBLE : H5T_NATIVE_INT32);
  Id attr{H5Acreate2(object, name.c_str(), type, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  if (kind == 4) return;  // a null dataspace holds no value
  const void* value = type == H5T_NATIVE_INT64    ? static_cast<const void*>(&number)
                      : type == H5T_NATIVE_DOUBLE ? static_cast<const void*>(&real)
                                                  : static_cast<const void*>(&small);
  H5Awrite(attr.id, type, value);
}

// An array dataset: usually [rows, dims...] of the usual type, else any type, rank or storage;
// its bytes come from the input (so NaN and Inf appear), or the wrong object kind.
void write_array(hid_t parent, const std::string& name, FuzzedDataProvider& in, hid_t usual_type,
                 std::int64_t rows, int usual_rank) {
  if (name.empty() || name.find('/') != std::string::npos ||
      H5Lexists(parent, name.c_str(), H5P_DEFAULT) > 0)
    return;
  if (odd(in, 16)) {  // a group where a dataset belongs
    Id group{H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
    return;
  }
  static const hid_t kTypes[] = {H5T_NATIVE_FLOAT, H5T_NATIVE_UCHAR, H5T_NATIVE_DOUBLE,
                                 H5T_NATIVE_INT32, H5T_NATIVE_INT64, H5T_NATIVE_SCHAR};
  const hid_t type = odd(in, 4) ? kTypes[in.ConsumeIntegralInRange<std::size_t>(0, 5)] : usual_type;
  const int rank = odd(in, 6) ? in.ConsumeIntegralInRange(0, 5) : usual_rank;
  std::vector<hsize_t> dims;
  hsize_t elements = 1;
  for (int d = 0; d < rank; ++d) {
    const bool usual = d == 0 ? !odd(in, 6) : !odd(in, 8);
    const hsize_t n = !usual ? static_cast<hsize_t>(in.ConsumeIntegralInRange(0, 6))
                      : d == 0
                          ? static_cast<hsize_t>(rows)
                          : static_cast<hsize_t>(d == 3 ? 3 : 2 + in.ConsumeIntegralInRange(0, 2));
    dims.push_back(n);
    elements *= n;
  }
  if (elements > 4096) return;
  Id space{rank == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(rank, dims.data(), nullptr),
           H5Sclose};
  Id plist{H5Pcreate(H5P_DATASET_CREATE), H5Pclose};
  if (rank > 0 && elements > 0 && odd(in, 2)) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = 1;
    H5Pset_chunk(plist.id, rank, chunk.data());
    if (odd(in, 2)) H5Pset_deflate(plist.id, 1);
  }
  Id dataset{H5Dcreate2(parent, name.c_str(), type, space.id, H5P_DEFAULT, plist.id, H5P_DEFAULT),
             H5Dclose};
  if (dataset.id < 0) return;
  const std::size_t bytes = static_cast<std::size_t>(elements) * H5Tget_size(type);
  std::vector<std::uint8_t> values = in.ConsumeBytes<std::uint8_t>(bytes);
  values.resize(bytes, 0);
  if (bytes > 0) H5Dwrite(dataset.id, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
}

// The number of links in `group` so far: demo_0, demo_1, ... by default.
std::int64_t episode_counter(hid_t group) {
  H5G_info_t info;
  return H5Gget_info(group, &info) >= 0 ? static_cast<std::int64_t>(info.nlinks) : 0;
}

// Returns the rows the episode was meant to have (0 where it is not a group).
std::int64_t write_episode(hid_t data, FuzzedDataProvider& in) {
  const std::string name = fuzzed_name(in, "demo_" + std::to_string(episode_counter(data)));
  if (name.empty() || name.find('/') != std::string::npos ||
      H5Lexists(data, name.c_str(), H5P_DEFAULT) > 0) {
    return 0;
  }
  if (odd(in, 16)) {  // a dataset where an episode group belongs
    write_array(data, name, in, H5T_NATIVE_FLOAT, 2, 2);
    return 0;
  }
  Id group{H5Gcreate2(data, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
  const std::int64_t rows = odd(in, 8) ? 0 : 1 + in.ConsumeIntegralInRange(0, 4);
  if (!odd(in, 8)) write_attribute(group.id, "num_samples", in, 2, "3", rows);
  for (int a = in.ConsumeIntegralInRange(0, 2); a > 0; --a) {
    write_attribute(group.id, fuzzed_name(in, "source_file"), in, 0, "x.pkl", 1);
  }
  if (!odd(in, 8)) write_array(group.id, "actions", in, H5T_NATIVE_FLOAT, rows, 2);
  if (odd(in, 8)) return rows;  // no obs
  if (odd(in, 16)) {            // obs as a dataset
    write_array(group.id, "obs", in, H5T_NATIVE_FLOAT, rows, 2);
    return rows;
  }
  Id obs{H5Gcreate2(group.id, "obs", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
  for (int k = 1 + in.ConsumeIntegralInRange(0, 2); k > 0; --k) {
    const bool image = odd(in, 4);
    write_array(obs.id, fuzzed_name(in, image ? "image" : "agent_pos"), in,
                image ? H5T_NATIVE_UCHAR : H5T_NATIVE_FLOAT, rows, image ? 4 : 2);
  }
  return rows;
}

void write_file(const std::filesystem::path& path, FuzzedDataProvider& in) {
  Id file{H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose};
  if (odd(in, 16)) {
    if (odd(in, 2)) write_array(file.id, "data", in, H5T_NATIVE_FLOAT, 1, 1);
    return;
  }
  Id data{H5Gcreate2(file.id, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose};
  // The episodes first: total is usually their sum of rows.
  std::int64_t total = 0;
  for (int e = 1 + in.ConsumeIntegralInRange(0, 3); e > 0; --e) total += write_episode(data.id, in);
  if (!odd(in, 8)) write_attribute(data.id, "total", in, 2, "5", total);
  if (!odd(in, 4)) write_attribute(data.id, "env", in, 0, "avoiding", 0);
  if (!odd(in, 4)) {
    write_attribute(data.id, "env_args", in, 0, R"({"env_name": "avoiding", "settings": {}})", 0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("hcp-fuzz-dataset-" + std::to_string(::getpid()) + ".h5");
  static const bool quiet = [] { return H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0; }();
  (void)quiet;
  // HCP_FUZZ_PRINT=1 prints each input's outcome: which rules a corpus reaches.
  static const bool print = std::getenv("HCP_FUZZ_PRINT") != nullptr;
  FuzzedDataProvider in(bytes, size);
  write_file(path, in);
  try {
    const hcp::data::DatasetFile file = hcp::data::DatasetFile::open(path);
    (void)file.layout();
    for (std::size_t i = 0; i < file.num_episodes(); ++i) (void)file.read_episode(i);
    if (print) std::printf("accepted: %zu episodes\n", file.num_episodes());
  } catch (const hcp::Error& e) {
    if (print) std::printf("refused: %s\n", e.what());
  }
  return 0;
}
