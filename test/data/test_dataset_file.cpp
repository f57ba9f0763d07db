// HDF5 demonstration datasets (hcp/data/dataset_file.h, dataset_summary.h).
//
// Good files come from write_dataset; bad files are built directly with the HDF5 C API
// (RawFile below), because write_dataset refuses to produce them.
#include <ATen/ATen.h>
#include <hdf5.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"
#include "hcp/data/dataset_summary.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
using hcp::data::DatasetFile;
using hcp::data::DatasetMeta;
using hcp::data::ElementType;
using hcp::data::Episode;

namespace {

// ---- good data ----------------------------------------------------------------------------------

// [rows, cols] float32 with distinct, non-round values (exact equality must survive the trip).
at::Tensor ramp(std::int64_t rows, std::int64_t cols, float offset) {
  return at::arange(rows * cols, at::kFloat).reshape({rows, cols}).div(7.0).add(offset);
}

// n steps: actions [n, 2], obs agent_pos [n, 2], goal [n, 3], image [n, 8, 8, 3] uint8.
Episode make_episode(std::int64_t n, int index) {
  Episode episode;
  const float offset = static_cast<float>(index) * 100.0f;
  episode.actions = ramp(n, 2, offset - 50.0f);
  episode.obs["agent_pos"] = ramp(n, 2, offset);
  episode.obs["goal"] = ramp(n, 3, -offset);
  episode.obs["image"] = at::arange(n * 8 * 8 * 3, at::kLong)
                             .add(index)
                             .remainder(256)
                             .to(at::kByte)
                             .reshape({n, 8, 8, 3});
  episode.attrs["source_file"] = "run_" + std::to_string(index) + ".pkl";
  episode.attrs["index"] = std::to_string(index);
  return episode;
}

DatasetMeta make_meta() {
  DatasetMeta meta;
  meta.env = "avoiding";
  meta.env_args = R"({"seed": 3, "note": "caf\u00e9 \u2192 ok"})";
  return meta;
}

bool same_tensor(const at::Tensor& a, const at::Tensor& b) {
  return a.defined() && b.defined() && a.scalar_type() == b.scalar_type() &&
         a.sizes() == b.sizes() && at::equal(a, b);
}

// The message of the hcp::Error that `action` throws ("" when it throws none).
template <typename F>
std::string error_of(F&& action) {
  try {
    action();
  } catch (const hcp::Error& error) {
    return error.what();
  }
  return "";
}

std::string open_error(const fs::path& path) {
  return error_of([&] { DatasetFile::open(path); });
}

std::vector<std::string> folder_entries(const fs::path& folder) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) {
    names.push_back(entry.path().filename().string());
  }
  return names;
}

// ---- raw HDF5 files -----------------------------------------------------------------------------

// Creates objects by path with the C API; every call is expected to succeed.
class RawFile {
 public:
  explicit RawFile(const fs::path& path) {
    file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(file_ >= 0);
    links_ = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(links_, 1);
  }
  ~RawFile() {
    H5Pclose(links_);
    H5Fclose(file_);
  }
  RawFile(const RawFile&) = delete;
  RawFile& operator=(const RawFile&) = delete;

  void group(const std::string& path) {
    const hid_t group = H5Gcreate2(file_, path.c_str(), links_, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(group >= 0);
    H5Gclose(group);
  }

  // `memory_type` describes `data`; the file stores `file_type`.
  void dataset(const std::string& path, hid_t file_type, hid_t memory_type,
               const std::vector<hsize_t>& dims, const void* data) {
    const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    const hid_t dataset =
        H5Dcreate2(file_, path.c_str(), file_type, space, links_, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(dataset >= 0);
    REQUIRE(H5Dwrite(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0);
    H5Dclose(dataset);
    H5Sclose(space);
  }

  void int_attr(const std::string& object, const std::string& name, std::int64_t value) {
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t attr = H5Acreate_by_name(file_, object.c_str(), name.c_str(), H5T_STD_I64LE, space,
                                         H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(attr >= 0);
    REQUIRE(H5Awrite(attr, H5T_NATIVE_INT64, &value) >= 0);
    H5Aclose(attr);
    H5Sclose(space);
  }

  // Variable-length UTF-8 (as h5py writes str) or fixed-length ASCII with the given padding
  // (as h5py writes numpy bytes: NUL-padded).
  void string_attr(const std::string& object, const std::string& name, const std::string& value,
                   bool variable, H5T_str_t pad = H5T_STR_NULLPAD) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    const hid_t space = H5Screate(H5S_SCALAR);
    if (variable) {
      H5Tset_size(type, H5T_VARIABLE);
      H5Tset_cset(type, H5T_CSET_UTF8);
    } else {
      H5Tset_size(type, value.size() + 3);  // room for padding, as fixed-width fields have
      H5Tset_strpad(type, pad);
    }
    const hid_t attr = H5Acreate_by_name(file_, object.c_str(), name.c_str(), type, space,
                                         H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(attr >= 0);
    if (variable) {
      const char* data = value.c_str();
      REQUIRE(H5Awrite(attr, type, &data) >= 0);
    } else {
      std::string padded = value;
      padded.resize(value.size() + 3, pad == H5T_STR_SPACEPAD ? ' ' : '\0');
      REQUIRE(H5Awrite(attr, type, padded.data()) >= 0);
    }
    H5Aclose(attr);
    H5Sclose(space);
    H5Tclose(type);
  }

 private:
  hid_t file_ = -1;
  hid_t links_ = -1;
};

// A small low-dim dataset written by hand; each field injects one fault, always into demo_1
// (so that a message naming demo_0 would be wrong).
struct RawSpec {
  int episodes = 2;
  std::int64_t n = 5;
  bool with_data = true;
  bool with_demos = true;
  bool with_actions = true;
  std::int64_t obs_rows_delta = 0;     // rows of demo_1/obs/agent_pos minus n
  std::int64_t num_samples_delta = 0;  // demo_1's num_samples minus n
  std::int64_t total_delta = 0;        // /data total minus the true total
  bool float64_actions = false;        // demo_1/actions stored as float64
  bool int32_obs = false;              // demo_1/obs/agent_pos stored as int32
  int bad_row = -1;                    // row of demo_1/obs/agent_pos set to bad_value
  float bad_value = std::numeric_limits<float>::quiet_NaN();
  bool fixed_strings = false;  // fixed-length instead of variable-length strings
  H5T_str_t pad = H5T_STR_NULLPAD;
};

void write_raw(const fs::path& path, const RawSpec& spec) {
  RawFile raw(path);
  if (!spec.with_data) {
    raw.group("other");
    return;
  }
  raw.group("data");
  raw.string_attr("data", "env", "avoiding", !spec.fixed_strings, spec.pad);
  raw.string_attr("data", "env_args", R"({"seed": 1})", !spec.fixed_strings, spec.pad);
  raw.group("data/mask");  // not a demo: ignored
  std::int64_t total = 0;
  for (int e = 0; spec.with_demos && e < spec.episodes; ++e) {
    const std::string demo = "data/demo_" + std::to_string(e);
    const bool faulty = e == 1;
    const std::int64_t n = spec.n;
    raw.group(demo);
    total += n;
    raw.int_attr(demo, "num_samples", n + (faulty ? spec.num_samples_delta : 0));
    raw.string_attr(demo, "source_file", "raw_" + std::to_string(e) + ".pkl", !spec.fixed_strings,
                    spec.pad);

    std::vector<double> actions(static_cast<std::size_t>(n * 2));
    for (std::size_t i = 0; i < actions.size(); ++i) actions[i] = 0.25 * static_cast<double>(i);
    if (spec.with_actions) {
      if (faulty && spec.float64_actions) {
        raw.dataset(demo + "/actions", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                    {static_cast<hsize_t>(n), 2}, actions.data());
      } else {
        const std::vector<float> as_float(actions.begin(), actions.end());
        raw.dataset(demo + "/actions", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT,
                    {static_cast<hsize_t>(n), 2}, as_float.data());
      }
    }

    const std::int64_t rows = n + (faulty ? spec.obs_rows_delta : 0);
    std::vector<float> pos(static_cast<std::size_t>(rows * 2), 1.5f);
    if (faulty && spec.bad_row >= 0)
      pos[static_cast<std::size_t>(spec.bad_row * 2 + 1)] = spec.bad_value;
    if (faulty && spec.int32_obs) {
      const std::vector<std::int32_t> as_int(pos.begin(), pos.end());
      raw.dataset(demo + "/obs/agent_pos", H5T_STD_I32LE, H5T_NATIVE_INT32,
                  {static_cast<hsize_t>(rows), 2}, as_int.data());
    } else {
      raw.dataset(demo + "/obs/agent_pos", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT,
                  {static_cast<hsize_t>(rows), 2}, pos.data());
    }
  }
  raw.int_attr("data", "total", total + spec.total_delta);
}

// ---- inspecting written files -------------------------------------------------------------------

struct StoredDataset {
  std::vector<hsize_t> chunk;
  bool deflate = false;
  bool shuffle = false;
};

StoredDataset inspect_dataset(const fs::path& path, const std::string& name) {
  StoredDataset out;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(file >= 0);
  const hid_t dataset = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  REQUIRE(dataset >= 0);
  const hid_t dcpl = H5Dget_create_plist(dataset);
  REQUIRE(H5Pget_layout(dcpl) == H5D_CHUNKED);
  out.chunk.resize(8);
  out.chunk.resize(static_cast<std::size_t>(H5Pget_chunk(dcpl, 8, out.chunk.data())));
  for (int i = 0; i < H5Pget_nfilters(dcpl); ++i) {
    unsigned flags = 0;
    std::size_t count = 0;
    unsigned config = 0;
    const H5Z_filter_t filter = H5Pget_filter2(dcpl, static_cast<unsigned>(i), &flags, &count,
                                               nullptr, 0, nullptr, &config);
    out.deflate = out.deflate || filter == H5Z_FILTER_DEFLATE;
    out.shuffle = out.shuffle || filter == H5Z_FILTER_SHUFFLE;
  }
  H5Pclose(dcpl);
  H5Dclose(dataset);
  H5Fclose(file);
  return out;
}

// True when attribute `name` of `object` is a variable-length UTF-8 string.
bool is_variable_utf8(const fs::path& path, const std::string& object, const std::string& name) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(file >= 0);
  const hid_t attr = H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  REQUIRE(attr >= 0);
  const hid_t type = H5Aget_type(attr);
  const bool result = H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) > 0 &&
                      H5Tget_cset(type) == H5T_CSET_UTF8;
  H5Tclose(type);
  H5Aclose(attr);
  H5Fclose(file);
  return result;
}

}  // namespace

// ---- round trip ---------------------------------------------------------------------------------

TEST_CASE("write_dataset then DatasetFile reproduces every tensor, attr and meta exactly",
          "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const fs::path path = dir.path() / "sub" / "data.h5";  // folder created by the writer
  const std::vector<std::int64_t> lengths = {5, 7, 3};
  std::vector<Episode> episodes;
  for (int i = 0; i < 3; ++i) episodes.push_back(make_episode(lengths[i], i));
  hcp::data::write_dataset(path, episodes, make_meta());
  REQUIRE(fs::exists(path));
  CHECK(folder_entries(path.parent_path()) == std::vector<std::string>{"data.h5"});

  const DatasetFile file = DatasetFile::open(path);
  CHECK(file.path() == path);
  CHECK(file.meta().env == "avoiding");
  CHECK(file.meta().env_args == make_meta().env_args);
  REQUIRE(file.num_episodes() == 3);
  CHECK(file.total_steps() == 15);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(file.episode_length(i) == lengths[i]);
    CHECK(file.episode_name(i) == "demo_" + std::to_string(i));
  }
  CHECK(file.obs_keys() == std::vector<std::string>{"agent_pos", "goal", "image"});
  CHECK(file.actions_info().step_shape == std::vector<std::int64_t>{2});
  REQUIRE(file.obs_info().size() == 3);
  CHECK(file.obs_info()[1].type == ElementType::kFloat32);
  CHECK(file.obs_info()[1].step_shape == std::vector<std::int64_t>{3});
  CHECK(file.obs_info()[2].type == ElementType::kUInt8);
  CHECK(file.obs_info()[2].is_image());
  CHECK(file.obs_info()[2].step_shape == std::vector<std::int64_t>{8, 8, 3});

  const std::vector<Episode> read = file.read_all();
  REQUIRE(read.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    INFO("episode " << i);
    CHECK(same_tensor(read[i].actions, episodes[i].actions));
    CHECK(read[i].actions.is_contiguous());
    CHECK(read[i].actions.device().is_cpu());
    REQUIRE(read[i].obs.size() == 3);
    for (const auto& [key, tensor] : episodes[i].obs) {
      INFO("key " << key);
      CHECK(same_tensor(read[i].obs.at(key), tensor));
    }
    CHECK(read[i].attrs == episodes[i].attrs);  // num_samples is not an Episode attr
  }

  // The stored layout itself: total/num_samples ints, strings, chunks and filters.
  {
    const hid_t h5 = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    REQUIRE(h5 >= 0);
    std::int64_t total = 0;
    std::int64_t num_samples = 0;
    const hid_t total_attr = H5Aopen_by_name(h5, "data", "total", H5P_DEFAULT, H5P_DEFAULT);
    H5Aread(total_attr, H5T_NATIVE_INT64, &total);
    H5Aclose(total_attr);
    const hid_t n_attr =
        H5Aopen_by_name(h5, "data/demo_1", "num_samples", H5P_DEFAULT, H5P_DEFAULT);
    H5Aread(n_attr, H5T_NATIVE_INT64, &num_samples);
    H5Aclose(n_attr);
    H5Fclose(h5);
    CHECK(total == 15);
    CHECK(num_samples == 7);
  }
  CHECK(is_variable_utf8(path, "data", "env_args"));
  CHECK(is_variable_utf8(path, "data/demo_0", "source_file"));
  const StoredDataset actions = inspect_dataset(path, "data/demo_1/actions");
  CHECK(actions.chunk == std::vector<hsize_t>{7, 2});  // min(n, 1024) rows
  CHECK(actions.deflate);
  CHECK(actions.shuffle);
  const StoredDataset image = inspect_dataset(path, "data/demo_1/obs/image");
  CHECK(image.chunk == std::vector<hsize_t>{1, 8, 8, 3});  // one frame per chunk
  CHECK(image.deflate);
}

TEST_CASE("write_dataset honours WriteOptions and rejects invalid ones", "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const std::vector<Episode> episodes = {make_episode(6, 0)};
  hcp::data::WriteOptions options;
  options.compression_level = 0;
  options.shuffle = false;
  options.lowdim_chunk_rows = 4;
  options.image_chunk_rows = 2;
  const fs::path path = dir.path() / "plain.h5";
  hcp::data::write_dataset(path, episodes, make_meta(), options);
  const StoredDataset actions = inspect_dataset(path, "data/demo_0/actions");
  CHECK(actions.chunk == std::vector<hsize_t>{4, 2});
  CHECK_FALSE(actions.deflate);
  CHECK_FALSE(actions.shuffle);
  CHECK(inspect_dataset(path, "data/demo_0/obs/image").chunk == std::vector<hsize_t>{2, 8, 8, 3});
  CHECK(same_tensor(DatasetFile::open(path).read_episode(0).obs.at("goal"),
                    episodes[0].obs.at("goal")));

  options.compression_level = 12;
  CHECK_THROWS_AS(hcp::data::write_dataset(dir.path() / "bad.h5", episodes, make_meta(), options),
                  hcp::ConfigError);
  CHECK_FALSE(fs::exists(dir.path() / "bad.h5"));
}

TEST_CASE("episodes are read in numeric order: demo_2 before demo_10", "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const fs::path path = dir.path() / "eleven.h5";
  std::vector<Episode> episodes;
  for (int i = 0; i < 11; ++i) episodes.push_back(make_episode(i + 1, i));  // length = i + 1
  hcp::data::write_dataset(path, episodes, make_meta());

  const DatasetFile file = DatasetFile::open(path);
  REQUIRE(file.num_episodes() == 11);
  CHECK(file.total_steps() == 66);
  for (std::size_t i = 0; i < 11; ++i) {
    INFO("episode " << i);
    CHECK(file.episode_name(i) == "demo_" + std::to_string(i));
    CHECK(file.episode_length(i) == static_cast<std::int64_t>(i) + 1);
  }
  const Episode tenth = file.read_episode(10);
  CHECK(tenth.attrs.at("index") == "10");
  CHECK(same_tensor(tenth.actions, episodes[10].actions));
  CHECK(file.read_episode(2).attrs.at("index") == "2");
}

TEST_CASE("read_episode reads one episode lazily", "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const fs::path path = dir.path() / "lazy.h5";
  std::vector<Episode> episodes;
  for (int i = 0; i < 3; ++i) episodes.push_back(make_episode(4 + i, i));
  hcp::data::write_dataset(path, episodes, make_meta());

  DatasetFile file = DatasetFile::open(path);
  const Episode second = file.read_episode(1);
  CHECK(second.length() == 5);
  CHECK(same_tensor(second.actions, episodes[1].actions));
  CHECK(same_tensor(second.obs.at("image"), episodes[1].obs.at("image")));
  CHECK(second.attrs.at("source_file") == "run_1.pkl");

  const std::string message = error_of([&] { file.read_episode(3); });
  CHECK_THAT(message, Catch::Contains(path.string()) && Catch::Contains("episode 3 out of range"));

  // The file stays usable after a move.
  DatasetFile moved = std::move(file);
  CHECK(same_tensor(moved.read_episode(2).obs.at("goal"), episodes[2].obs.at("goal")));
}

TEST_CASE("hand-written robomimic files are read, with variable or fixed-length strings",
          "[data][dataset_file]") {
  hcp::test::TempDir dir;
  for (const bool fixed : {false, true}) {
    for (const H5T_str_t pad : {H5T_STR_NULLPAD, H5T_STR_NULLTERM, H5T_STR_SPACEPAD}) {
      if (!fixed && pad != H5T_STR_NULLPAD) continue;
      INFO("fixed " << fixed << " pad " << pad);
      RawSpec spec;
      spec.fixed_strings = fixed;
      spec.pad = pad;
      const fs::path path = dir.path() / ("raw_" + std::to_string(fixed) + "_" +
                                          std::to_string(static_cast<int>(pad)) + ".h5");
      write_raw(path, spec);
      const DatasetFile file = DatasetFile::open(path);
      CHECK(file.meta().env == "avoiding");
      CHECK(file.meta().env_args == R"({"seed": 1})");
      CHECK(file.num_episodes() == 2);  // data/mask is not a demo
      const Episode episode = file.read_episode(1);
      CHECK(episode.attrs.at("source_file") == "raw_1.pkl");
      CHECK(episode.actions.scalar_type() == at::kFloat);
      CHECK(episode.actions[4][1].item<float>() == 2.25f);  // element 9 * 0.25
    }
  }
}

// ---- bad input ----------------------------------------------------------------------------------

TEST_CASE("bad files give one clear hcp::Error naming the file, episode and key",
          "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const auto raw_error = [&](const std::string& name, const RawSpec& spec) {
    const fs::path path = dir.path() / name;
    write_raw(path, spec);
    const std::string message = open_error(path);
    INFO(message);
    CHECK(message.rfind(path.string() + ": ", 0) == 0);  // starts with the file
    CHECK(message.find('\n') == std::string::npos);
    return message;
  };

  SECTION("missing file") {
    const fs::path path = dir.path() / "absent.h5";
    CHECK(open_error(path) == path.string() + ": no such file");
  }
  SECTION("a folder") { CHECK_THAT(open_error(dir.path()), Catch::Contains("is a folder")); }
  SECTION("not HDF5") {
    const fs::path text = dir.write("notes.h5", "just some text, not HDF5\n");
    CHECK(open_error(text) == text.string() + ": not an HDF5 file");
    const fs::path empty = dir.write("empty.h5", "");
    CHECK(open_error(empty) == empty.string() + ": not an HDF5 file");
  }
  SECTION("truncated") {
    const fs::path path = dir.path() / "truncated.h5";
    std::vector<Episode> episodes;
    for (int i = 0; i < 3; ++i) episodes.push_back(make_episode(20, i));
    hcp::data::write_dataset(path, episodes, make_meta());
    fs::resize_file(path, fs::file_size(path) / 2);
    const std::string message = open_error(path);
    INFO(message);
    CHECK(message.rfind(path.string() + ": ", 0) == 0);
    CHECK_THAT(message, Catch::Contains("truncated"));
    CHECK(message.find('\n') == std::string::npos);
  }
  // One malformed part each: how the raw file is changed, and the end of the message (for the
  // missing /data group, a part of it: `at_end` false).
  struct Malformed {
    const char* file;
    void (*change)(RawSpec&);
    const char* message_end;
    bool at_end = true;
  };
  const Malformed cases[] = {
      {"no_data.h5", [](RawSpec& r) { r.with_data = false; }, "no group 'data'", false},
      {"no_demos.h5", [](RawSpec& r) { r.with_demos = false; }, "data: no demo_<i> groups"},
      {"no_actions.h5", [](RawSpec& r) { r.with_actions = false; },
       "data/demo_0: no dataset 'actions'"},
      {"rows.h5", [](RawSpec& r) { r.obs_rows_delta = -1; },
       "data/demo_1/obs/agent_pos: 4 rows, but actions has 5"},
      {"num_samples.h5", [](RawSpec& r) { r.num_samples_delta = 2; },
       "data/demo_1: num_samples = 7, but actions has 5 rows"},
      {"f64.h5", [](RawSpec& r) { r.float64_actions = true; },
       "data/demo_1/actions: expected float32, got float64"},
      {"i32.h5", [](RawSpec& r) { r.int32_obs = true; },
       "data/demo_1/obs/agent_pos: expected float32 or uint8, got int32"},
      {"total.h5", [](RawSpec& r) { r.total_delta = 1; },
       "data: attribute total = 11, but the episodes have 10 steps"},
  };
  for (const Malformed& c : cases) {
    INFO(c.file);
    RawSpec spec;
    c.change(spec);
    const std::string message = raw_error(c.file, spec);
    if (c.at_end) {
      CHECK_THAT(message, Catch::EndsWith(c.message_end));
    } else {
      CHECK_THAT(message, Catch::Contains(c.message_end));
    }
  }
}

TEST_CASE("NaN or Inf in a stored float array fails the read, naming key and first bad row",
          "[data][dataset_file]") {
  hcp::test::TempDir dir;
  for (const float bad :
       {std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::infinity()}) {
    RawSpec spec;
    spec.bad_row = 3;
    spec.bad_value = bad;
    const fs::path path = dir.path() / (std::isnan(bad) ? "nan.h5" : "inf.h5");
    write_raw(path, spec);
    const DatasetFile file = DatasetFile::open(path);  // metadata is fine
    CHECK_NOTHROW(file.read_episode(0));
    const std::string expected =
        path.string() + ": data/demo_1/obs/agent_pos: " + (std::isnan(bad) ? "NaN" : "Inf") +
        " at row 3";
    CHECK(error_of([&] { file.read_episode(1); }) == expected);
    CHECK(error_of([&] { file.read_all(); }) == expected);
  }
}

// ---- refusing to write --------------------------------------------------------------------------

TEST_CASE("write_dataset refuses NaN and leaves no file, nor changes an existing one",
          "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const fs::path path = dir.path() / "data.h5";
  std::vector<Episode> episodes = {make_episode(4, 0), make_episode(6, 1)};
  episodes[1].actions[2][1] = std::numeric_limits<float>::quiet_NaN();

  CHECK(error_of([&] { hcp::data::write_dataset(path, episodes, make_meta()); }) ==
        path.string() + ": data/demo_1/actions: NaN at row 2");
  CHECK(folder_entries(dir.path()).empty());

  // With a previous good file in place: it stays as it was.
  const std::vector<Episode> good = {make_episode(3, 5)};
  hcp::data::write_dataset(path, good, make_meta());
  const auto size_before = fs::file_size(path);
  episodes[1].actions[2][1] = std::numeric_limits<float>::infinity();
  CHECK(error_of([&] { hcp::data::write_dataset(path, episodes, make_meta()); }) ==
        path.string() + ": data/demo_1/actions: Inf at row 2");
  CHECK(folder_entries(dir.path()) == std::vector<std::string>{"data.h5"});
  CHECK(fs::file_size(path) == size_before);
  CHECK(same_tensor(DatasetFile::open(path).read_episode(0).actions, good[0].actions));
}

TEST_CASE("write_dataset validates the layout before creating anything", "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const fs::path path = dir.path() / "data.h5";
  const auto write_error = [&](const std::vector<Episode>& episodes) {
    const std::string message =
        error_of([&] { hcp::data::write_dataset(path, episodes, make_meta()); });
    CHECK(folder_entries(dir.path()).empty());
    return message;
  };
  const std::string prefix = path.string() + ": ";

  CHECK(write_error({}) == prefix + "no episodes to write");

  std::vector<Episode> episodes = {make_episode(4, 0), make_episode(5, 1)};
  episodes[1].actions = episodes[1].actions.to(at::kDouble);
  CHECK(write_error(episodes) == prefix + "data/demo_1/actions: expected float32, got float64");

  episodes = {make_episode(4, 0), make_episode(5, 1)};
  episodes[1].obs["goal"] = episodes[1].obs["goal"].slice(0, 0, 4);
  CHECK(write_error(episodes) == prefix + "data/demo_1/obs/goal: 4 rows, but actions has 5");

  episodes = {make_episode(4, 0), make_episode(5, 1)};
  episodes[0].obs["agent_pos"] = episodes[0].obs["agent_pos"].to(at::kInt);
  CHECK(write_error(episodes) ==
        prefix + "data/demo_0/obs/agent_pos: expected float32 or uint8, got int32");

  episodes = {make_episode(4, 0), make_episode(5, 1)};
  episodes[1].obs.erase("goal");
  CHECK(write_error(episodes) == prefix + "data/demo_1/obs/goal: missing (data/demo_0 has it)");

  episodes = {make_episode(4, 0), make_episode(5, 1)};
  episodes[1].obs["image"] = at::zeros({5, 8, 8, 4}, at::kByte);
  CHECK(write_error(episodes) == prefix +
                                     "data/demo_1/obs/image: shape per step [8, 8, 4] differs "
                                     "from data/demo_0's [8, 8, 3]");

  episodes = {make_episode(4, 0)};
  episodes[0].attrs["num_samples"] = "3";
  CHECK_THAT(write_error(episodes), Catch::Contains("num_samples is reserved"));

  episodes = {make_episode(4, 0)};
  episodes[0].obs["a/b"] = episodes[0].obs["goal"];
  CHECK_THAT(write_error(episodes), Catch::Contains("invalid key 'a/b'"));
}

TEST_CASE("a write that fails after validation leaves no partial file", "[data][dataset_file]") {
  hcp::test::TempDir dir;
  // The target is an existing folder: HDF5 writes the temporary file completely, then the
  // final rename fails; the temporary must be gone and the folder untouched.
  const fs::path target = dir.path() / "taken.h5";
  fs::create_directories(target);
  const std::string message =
      error_of([&] { hcp::data::write_dataset(target, {make_episode(4, 0)}, make_meta()); });
  CHECK_THAT(message, Catch::Contains(target.string()));
  CHECK(folder_entries(dir.path()) == std::vector<std::string>{"taken.h5"});
  CHECK(fs::is_directory(target));
  CHECK(fs::is_empty(target));
}

// ---- summary ------------------------------------------------------------------------------------

TEST_CASE("dataset summary reports lengths, per-dimension and overall ranges",
          "[data][dataset_summary]") {
  hcp::test::TempDir dir;
  const fs::path path = dir.path() / "known.h5";
  // Two episodes of lengths 2 and 4, values chosen so every extreme is known.
  Episode a;
  a.actions = at::tensor({0.5f, -1.0f, 2.0f, 3.0f}).reshape({2, 2});
  a.obs["pos"] = at::tensor({1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f}).reshape({2, 3});
  a.obs["wide"] = at::full({2, 20}, 0.25f);
  a.obs["image"] = at::full({2, 4, 4, 3}, 7, at::kByte);
  Episode b;
  b.actions = at::tensor({-4.0f, 1.0f, 0.0f, 0.0f, 1.0f, 9.0f, 0.0f, 0.0f}).reshape({4, 2});
  b.obs["pos"] = at::zeros({4, 3});
  b.obs["pos"][3][2] = -8.0f;
  b.obs["wide"] = at::full({4, 20}, -0.5f);
  b.obs["wide"][1][19] = 11.0f;
  b.obs["image"] = at::full({4, 4, 4, 3}, 30, at::kByte);
  b.obs["image"][2][1][1][0] = 200;
  DatasetMeta meta;
  meta.env = "avoiding";
  meta.env_args = R"({"seed": 0})";
  hcp::data::write_dataset(path, {a, b}, meta);

  const DatasetFile file = DatasetFile::open(path);
  hcp::data::DatasetSummary summary = hcp::data::summarize_dataset(file);
  CHECK(summary.file == path.string());
  CHECK(summary.env == "avoiding");
  CHECK(summary.env_args == R"({"seed": 0})");
  CHECK(summary.num_episodes == 2);
  CHECK(summary.total_steps == 6);
  CHECK(summary.min_length == 2);
  CHECK(summary.mean_length == Approx(3.0));
  CHECK(summary.max_length == 4);

  CHECK(summary.actions.per_dimension);
  CHECK(summary.actions.min == std::vector<double>{-4.0, -1.0});
  CHECK(summary.actions.max == std::vector<double>{2.0, 9.0});
  REQUIRE(summary.obs.size() == 3);
  const auto& image = summary.obs[0];
  const auto& pos = summary.obs[1];
  const auto& wide = summary.obs[2];
  CHECK(image.name == "obs/image");
  CHECK(image.type == ElementType::kUInt8);
  CHECK_FALSE(image.per_dimension);
  CHECK(image.min == std::vector<double>{7.0});
  CHECK(image.max == std::vector<double>{200.0});
  CHECK(pos.per_dimension);
  CHECK(pos.min == std::vector<double>{0.0, 0.0, -8.0});
  CHECK(pos.max == std::vector<double>{4.0, 5.0, 6.0});
  CHECK_FALSE(wide.per_dimension);  // 20 > 16 values per step
  CHECK(wide.min == std::vector<double>{-0.5});
  CHECK(wide.max == std::vector<double>{11.0});

  // The in-memory variant agrees.
  const auto in_memory = hcp::data::summarize_episodes({a, b}, meta, "memory");
  CHECK(in_memory.actions.min == summary.actions.min);
  CHECK(in_memory.obs[1].max == summary.obs[1].max);
  CHECK(in_memory.total_steps == 6);

  std::string text = hcp::data::format_dataset_summary(summary);
  INFO(text);
  CHECK_THAT(text, Catch::Contains("episodes  2, 6 steps (episode length min 2, mean 3, max 4)"));
  CHECK_THAT(text, Catch::Contains("obs/image  [4, 4, 3]  uint8    range 7 .. 200"));
  CHECK_THAT(text, Catch::Contains("[2]  -8 .. 6"));
  CHECK_THAT(text, Catch::Contains("avoiding"));
  CHECK_THAT(text, !Catch::Contains("modes"));

  summary.mode_counts = {{"left", 12}, {"right", 8}};
  text = hcp::data::format_dataset_summary(summary);
  CHECK_THAT(text, Catch::Contains("modes") && Catch::Contains("left   12") &&
                       Catch::Contains("right  8"));
}

TEST_CASE("no HDF5 object stays open after reads, writes and failures", "[data][dataset_file]") {
  hcp::test::TempDir dir;
  const fs::path path = dir.path() / "data.h5";
  const std::vector<Episode> episodes = {make_episode(4, 0), make_episode(3, 1)};
  hcp::data::write_dataset(path, episodes, make_meta());
  {
    const DatasetFile file = DatasetFile::open(path);
    file.read_all();
    CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) > 0);  // the open file itself
  }
  RawSpec nan_spec;
  nan_spec.bad_row = 1;
  write_raw(dir.path() / "nan.h5", nan_spec);
  CHECK_FALSE(error_of([&] { DatasetFile::open(dir.path() / "nan.h5").read_episode(1); }).empty());
  RawSpec rows_spec;
  rows_spec.obs_rows_delta = 1;
  write_raw(dir.path() / "rows.h5", rows_spec);
  CHECK_FALSE(open_error(dir.path() / "rows.h5").empty());
  fs::create_directories(dir.path() / "taken.h5");
  CHECK_FALSE(error_of([&] {
                hcp::data::write_dataset(dir.path() / "taken.h5", episodes, make_meta());
              }).empty());
  CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
}

// Inputs test/fuzz/fuzz_dataset_bytes.cpp found (docs/testing.md): corrupt HDF5 metadata that
// libhdf5 itself trips over. One asks malloc for 2^62 bytes (a size field), the other fails
// inside a dataset's layout message (where libhdf5 leaks 128 bytes). Both must stay one line that
// names the file, with no HDF5 object left open.
TEST_CASE("corrupt HDF5 metadata found by the fuzzer is refused in one line",
          "[data][dataset_file]") {
  const fs::path folder = fs::path(HCP_SOURCE_DIR) / "test/data/hdf5";
  for (const char* name : {"fuzz_huge_size.h5", "fuzz_bad_layout_message.h5"}) {
    const fs::path path = folder / name;
    const std::string message = open_error(path);
    INFO(message);
    CHECK(message.rfind(path.string() + ": data/demo_0", 0) == 0);
    CHECK(message.find('\n') == std::string::npos);
  }
  CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
}
