// The zarr reader and Diffusion Policy's ReplayBuffer importer against
// ../shared/data/dp_pusht_sample (10 of DP's Push-T demos and their expected.json), and every
// bad input the importer refuses, each leaving no output file.
#include <blosc.h>
#include <torch/torch.h>

#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hcp/core/error.h"
#include "hcp/data/dataset_file.h"
#include "hcp/data/dp_zarr_import.h"
#include "hcp/data/zarr_array.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
using namespace hcp::data;

namespace dp_zarr_test {

constexpr double kTwoPi = 6.283185307179586;

fs::path sample_dir() {
  const fs::path shared = hcp::test::shared_dir();
  return shared.empty() ? fs::path() : shared / "data" / "dp_pusht_sample";
}
fs::path sample_zarr() { return sample_dir() / "pusht_cchi_v7_sample.zarr"; }

nlohmann::json expected() {
  std::ifstream in(sample_dir() / "expected.json");
  return nlohmann::json::parse(in);
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

// A copy of the sample without the images (fast to corrupt), in `dir`/s.zarr.
fs::path lowdim_copy(const fs::path& dir) {
  const fs::path copy = dir / "s.zarr";
  fs::copy(sample_zarr(), copy, fs::copy_options::recursive);
  fs::remove_all(copy / "data" / "img");
  return copy;
}

// Replaces `from` by `to` in the .zarray of array `name` of the copy.
void edit_zarray(const fs::path& zarr, const std::string& name, const std::string& from,
                 const std::string& to) {
  const fs::path header = zarr / name / ".zarray";
  std::string text = read_text(header);
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  write_text(header, text);
}

// Imports the copy and expects one hcp::Error containing `needle`, and no output file.
void refuses(const fs::path& zarr, const fs::path& out, const std::string& needle) {
  INFO("expecting an error containing: " << needle);
  try {
    import_dp_zarr(zarr, out, {});
    FAIL("the import succeeded");
  } catch (const hcp::Error& e) {
    const std::string message = e.what();
    INFO(message);
    CHECK(message.find(needle) != std::string::npos);
    CHECK(message.find('\n') == std::string::npos);
  }
  CHECK_FALSE(fs::exists(out));
}

#define HCP_SKIP_WITHOUT_DP_SAMPLE()                                    \
  if (zt::sample_dir().empty())                                         \
  HCP_SKIP_UNLESS_CI(                                                   \
      "../shared/data/dp_pusht_sample not found (a fresh clone has no " \
      "../shared)")

}  // namespace dp_zarr_test
namespace zt = dp_zarr_test;

TEST_CASE("libblosc decodes zstd, the codec of DP's zarr", "[zarr]") {
  CHECK(blosc_compname_to_compcode("zstd") >= 0);
  CHECK(std::string(blosc_list_compressors()).find("zstd") != std::string::npos);
}

TEST_CASE("the .zarray parser reads DP's headers and refuses what it cannot read", "[zarr]") {
  const std::string good =
      R"({"chunks":[161,5],"compressor":{"blocksize":0,"clevel":5,"cname":"zstd","id":"blosc",)"
      R"("shuffle":2},"dtype":"<f4","fill_value":0.0,"filters":null,"order":"C",)"
      R"("shape":[25650,5],"zarr_format":2})";
  const ZarrArrayMeta m = parse_zarray(good, "x/.zarray");
  CHECK(m.shape == std::vector<std::int64_t>{25650, 5});
  CHECK(m.chunks == std::vector<std::int64_t>{161, 5});
  CHECK(m.dtype == ZarrDtype::kFloat32);
  CHECK(m.blosc);
  CHECK(m.blosc_codec == "zstd");

  const auto bad = [&](const std::string& from, const std::string& to, const std::string& needle) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    INFO(text);
    try {
      parse_zarray(text, "x/.zarray");
      FAIL("parsed");
    } catch (const hcp::Error& e) {
      CHECK(std::string(e.what()).find("x/.zarray: ") == 0);
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
    }
  };
  bad("\"<f4\"", "\">f4\"", "unsupported dtype '>f4'");
  bad("\"<f4\"", "\"<c8\"", "unsupported dtype");
  bad("\"C\"", "\"F\"", "unsupported order");
  bad("\"filters\":null", "\"filters\":[{\"id\":\"delta\"}]", "unsupported filters");
  bad("\"id\":\"blosc\"", "\"id\":\"zlib\"", "unsupported compressor 'zlib'");
  bad("\"cname\":\"zstd\"", "\"cname\":\"nope\"", "Blosc codec 'nope'");
  bad("\"zarr_format\":2", "\"zarr_format\":3", "unsupported zarr_format");
  bad("[161,5]", "[161]", "'chunks' has 1 dimensions");
  bad("[161,5]", "[0,5]", "'chunks' must be >= 1");
  bad("[25650,5]", "[-1,5]", "negative 'shape'");
  bad("[25650,5]", "[4611686018427387904,5]", "implausibly large");
  bad(good.substr(0, 5), "{\"chunks\"]", "not JSON");
}

TEST_CASE("the chunk decoder refuses truncated, corrupt and wrong-size chunks", "[zarr]") {
  ZarrArrayMeta m =
      parse_zarray(R"({"chunks":[4,2],"compressor":{"id":"blosc","cname":"zstd"},"dtype":"<f4",)"
                   R"("filters":null,"order":"C","shape":[10,2],"zarr_format":2})",
                   "m");
  std::vector<float> values(8);
  for (int i = 0; i < 8; ++i) values[static_cast<size_t>(i)] = 0.5f * static_cast<float>(i);
  std::string packed(32 + BLOSC_MAX_OVERHEAD, '\0');
  const int size =
      blosc_compress_ctx(5, 2, 4, 32, values.data(), packed.data(), packed.size(), "zstd", 0, 1);
  REQUIRE(size > 0);
  packed.resize(static_cast<size_t>(size));
  const std::vector<std::uint8_t> out = decode_zarr_chunk(m, packed, "c");
  REQUIRE(out.size() == 32);
  CHECK(std::memcmp(out.data(), values.data(), 32) == 0);

  CHECK_THROWS_WITH(decode_zarr_chunk(m, packed.substr(0, 10), "c"),
                    Catch::Contains("shorter than a Blosc header (truncated)"));
  CHECK_THROWS_WITH(decode_zarr_chunk(m, packed.substr(0, packed.size() - 1), "c"),
                    Catch::Contains("(truncated)"));
  m.chunks = {5, 2};  // the header says 32 bytes, a chunk is now 40
  CHECK_THROWS_WITH(decode_zarr_chunk(m, packed, "c"),
                    Catch::Contains("decompresses to 32 bytes, a chunk is 40"));
  // A compressible chunk (blosc stores tiny ones as plain copies) with its zstd stream damaged.
  ZarrArrayMeta big = m;
  big.shape = {2048, 2};
  big.chunks = {1024, 2};
  std::vector<float> ramp(2048);
  for (size_t i = 0; i < ramp.size(); ++i) ramp[i] = static_cast<float>(i % 7);
  std::string squeezed(8192 + BLOSC_MAX_OVERHEAD, '\0');
  const int big_size = blosc_compress_ctx(5, 2, 4, 8192, ramp.data(), squeezed.data(),
                                          squeezed.size(), "zstd", 0, 1);
  REQUIRE(big_size > 16);
  REQUIRE(big_size < 4096);
  squeezed.resize(static_cast<size_t>(big_size));
  CHECK(decode_zarr_chunk(big, squeezed, "c").size() == 8192);
  std::string corrupt = squeezed;
  for (size_t i = 16; i < corrupt.size(); ++i) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5a);
  CHECK_THROWS_WITH(decode_zarr_chunk(big, corrupt, "c"), Catch::StartsWith("c: "));
  m.chunks = {4, 2};
  m.blosc = false;
  CHECK_THROWS_WITH(decode_zarr_chunk(m, std::string(31, '\0'), "c"),
                    Catch::Contains("31 bytes, a chunk is 32 (truncated)"));
}

TEST_CASE("the sample of DP's Push-T demos imports to every value of expected.json",
          "[zarr][shared]") {
  HCP_SKIP_WITHOUT_DP_SAMPLE();
  const auto want = zt::expected();
  hcp::test::TempDir tmp;
  const fs::path out = tmp.path() / "dp.h5";
  const DpZarrImportResult result = import_dp_zarr(zt::sample_zarr(), out);
  CHECK(result.episodes == 10);
  CHECK(result.images);

  const DatasetFile file = DatasetFile::open(out);
  CHECK(file.meta().env == "pusht");
  REQUIRE(file.num_episodes() == want["episodes"].size());
  std::int64_t total = 0;
  for (size_t i = 0; i < file.num_episodes(); ++i) {
    INFO("episode " << i);
    const auto& w = want["episodes"][i];
    const Episode e = file.read_episode(i);
    total += e.length();
    CHECK(e.length() == w["length"].get<std::int64_t>());
    CHECK(e.attrs.at("source_episode") == std::to_string(i));
    for (const char* key : {"state", "keypoints", "image", "agent_pos", "n_contacts"}) {
      CHECK(e.obs.count(key) == 1);
    }
    const torch::Tensor state = e.obs.at("state");
    REQUIRE(state.size(1) == 6);
    for (const auto& [row, name] :
         {std::pair<std::int64_t, const char*>{0, "state_first"}, {e.length() - 1, "state_last"}}) {
      const auto s = w[name].get<std::vector<double>>();
      for (int k = 0; k < 4; ++k) CHECK(state[row][k].item<double>() == Approx(s[k]).margin(1e-4));
      // The angle as (cos, sin): atan2 gives DP's angle back, modulo 2 pi.
      double angle = std::atan2(state[row][5].item<double>(), state[row][4].item<double>());
      if (angle < 0) angle += zt::kTwoPi;
      CHECK(std::remainder(angle - s[4], zt::kTwoPi) == Approx(0.0).margin(1e-6));
      CHECK(e.obs.at("agent_pos")[row][0].item<double>() == Approx(s[0]).margin(1e-4));
    }
    const auto a = w["action_first"].get<std::vector<double>>();
    CHECK(e.actions[0][0].item<double>() == Approx(a[0]));
    CHECK(e.actions[0][1].item<double>() == Approx(a[1]));
    const auto sum = w["action_sum"].get<std::vector<double>>();
    const torch::Tensor action_sum = e.actions.to(torch::kFloat64).sum(0);
    CHECK(action_sum[0].item<double>() == Approx(sum[0]).epsilon(1e-9));
    CHECK(action_sum[1].item<double>() == Approx(sum[1]).epsilon(1e-9));
    const torch::Tensor kp = e.obs.at("keypoints");
    REQUIRE(kp.size(1) == 20);
    const auto kp_first = w["keypoint_first"];
    for (int j = 0; j < 9; ++j) {
      CHECK(kp[0][2 * j].item<double>() == Approx(kp_first[j][0].get<double>()).margin(1e-4));
      CHECK(kp[0][2 * j + 1].item<double>() == Approx(kp_first[j][1].get<double>()).margin(1e-4));
    }
    CHECK(kp[0][18].item<double>() == Approx(w["state_first"][0].get<double>()).margin(1e-4));
    const torch::Tensor image = e.obs.at("image");
    CHECK(image.scalar_type() == torch::kUInt8);
    CHECK(image.sizes() == torch::IntArrayRef({e.length(), 96, 96, 3}));
    CHECK(image.to(torch::kFloat64).mean().item<double>() ==
          Approx(w["img_mean"].get<double>()).epsilon(1e-9));
  }
  CHECK(file.total_steps() == total);
}

TEST_CASE("the importer refuses bad zarr groups with one line and no output file",
          "[zarr][shared]") {
  HCP_SKIP_WITHOUT_DP_SAMPLE();
  hcp::test::TempDir tmp;
  const fs::path out = tmp.path() / "out" / "dp.h5";

  SECTION("a clean low-dim copy imports") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    const DpZarrImportResult r = import_dp_zarr(z, out);
    CHECK(r.episodes == 10);
    CHECK_FALSE(r.images);
  }
  SECTION("no .zgroup") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    fs::remove(z / ".zgroup");
    zt::refuses(z, out, "missing zarr group header .zgroup");
  }
  SECTION("an unknown .zgroup") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    zt::write_text(z / "meta" / ".zgroup", R"({"zarr_format": 3})");
    zt::refuses(z, out, "unknown zarr group");
  }
  SECTION("no .zarray") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    fs::remove(z / "meta" / "episode_ends" / ".zarray");
    zt::refuses(z, out, "episode_ends/.zarray: missing zarr array header");
  }
  SECTION("an unsupported dtype, order, filter or compressor") {
    // {array, text in its .zarray, replaced by, the message}
    const std::array<std::array<const char*, 4>, 4> cases{{
        {"data/state", "\"<f4\"", "\">f4\"", "state/.zarray: unsupported dtype '>f4'"},
        {"data/state", "\"C\"", "\"F\"", "unsupported order"},
        {"data/action", "\"filters\": null", "\"filters\": [{\"id\": \"delta\"}]",
         "action/.zarray: unsupported filters"},
        {"data/keypoint", "\"id\": \"blosc\"", "\"id\": \"lzma\"",
         "keypoint/.zarray: unsupported compressor 'lzma'"},
    }};
    for (const auto& [array, from, to, message] : cases) {
      INFO(message);
      const fs::path z = zt::lowdim_copy(tmp.path());
      zt::edit_zarray(z, array, from, to);
      zt::refuses(z, out, message);
      fs::remove_all(z);
    }
  }
  SECTION("a missing, truncated or wrong-size chunk") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    SECTION("missing") {
      fs::remove(z / "data" / "state" / "3.0");
      zt::refuses(z, out, "state/3.0: missing zarr chunk");
    }
    SECTION("truncated") {
      const fs::path chunk = z / "data" / "action" / "2.0";
      const std::string bytes = zt::read_text(chunk);
      zt::write_text(chunk, bytes.substr(0, bytes.size() / 2));
      zt::refuses(z, out, "action/2.0: the Blosc header announces");
    }
    SECTION("wrong size") {
      zt::edit_zarray(z, "data/n_contacts", "161,", "160,");
      zt::refuses(z, out, "n_contacts/0.0: decompresses to 644 bytes, a chunk is 640");
    }
  }
  SECTION("episode_ends that do not increase or do not end at N") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    const fs::path ends = z / "meta" / "episode_ends";
    // Rewrite the array as 3 raw (uncompressed) int64 ends in one chunk.
    zt::write_text(ends / ".zarray",
                   R"({"chunks": [3], "compressor": null, "dtype": "<i8", "fill_value": 0,)"
                   R"( "filters": null, "order": "C", "shape": [3], "zarr_format": 2})");
    const auto write_ends = [&](std::vector<std::int64_t> v) {
      zt::write_text(ends / "0", std::string(reinterpret_cast<const char*>(v.data()), 24));
    };
    SECTION("not increasing") {
      write_ends({500, 400, 1280});
      zt::refuses(z, out, "episode_ends[1] = 400 is not above the previous end 500");
    }
    SECTION("not ending at N") {
      write_ends({100, 400, 1279});
      zt::refuses(z, out, "the last episode ends at 1279, but the arrays have 1280 rows");
    }
  }
  SECTION("arrays whose lengths disagree") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    zt::edit_zarray(z, "data/state", "1280,", "1279,");
    zt::refuses(z, out, "1279 rows, but data/");
  }
  SECTION("a chunk that resolves outside the array's folder") {
    const fs::path z = zt::lowdim_copy(tmp.path());
    const fs::path chunk = z / "data" / "action" / "1.0";
    fs::copy_file(chunk, tmp.path() / "outside");
    fs::remove(chunk);
    fs::create_symlink(tmp.path() / "outside", chunk);
    zt::refuses(z, out, "action/1.0: the chunk resolves outside the array folder");
  }
}
