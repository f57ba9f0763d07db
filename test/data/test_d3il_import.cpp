// The D3IL Avoiding importer against ../shared/data/d3il_avoiding_sample/expected.json.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hcp/core/error.h"
#include "hcp/data/d3il_import.h"
#include "hcp/data/dataset_file.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
using namespace hcp::data;

namespace {

fs::path sample_dir() {
  const fs::path shared = hcp::test::shared_dir();
  return shared.empty() ? fs::path() : shared / "data" / "d3il_avoiding_sample";
}

nlohmann::json expected() {
  std::ifstream in(sample_dir() / "expected.json");
  return nlohmann::json::parse(in);
}

struct Stats {
  std::vector<double> obs_first, obs_last;
  double obs_sum = 0, action_sum = 0, action_abs_max = 0;
};

Stats stats(const std::vector<double>& obs, const std::vector<double>& action, std::int64_t n) {
  Stats s;
  s.obs_first.assign(obs.begin(), obs.begin() + 4);
  s.obs_last.assign(obs.end() - 4, obs.end());
  for (double v : obs) s.obs_sum += v;
  for (double v : action) {
    s.action_sum += v;
    s.action_abs_max = std::max(s.action_abs_max, std::abs(v));
  }
  (void)n;
  return s;
}

#define HCP_SKIP_WITHOUT_SHARED()                                            \
  if (sample_dir().empty())                                                  \
  HCP_SKIP_UNLESS_CI(                                                        \
      "../shared/data/d3il_avoiding_sample not found (a fresh clone has no " \
      "../shared)")

}  // namespace

TEST_CASE("the pickle reader's float64 demos match expected.json to 1e-9", "[d3il][shared]") {
  HCP_SKIP_WITHOUT_SHARED();
  const auto want = expected();
  const auto files = d3il_demo_files(sample_dir());
  REQUIRE(files.size() == want.size());
  for (const auto& file : files) {
    const std::string name = file.filename().string();
    INFO(name);
    const auto& w = want.at(name);
    const D3ilDemo demo = read_d3il_demo(file);
    CHECK(demo.source_file == name);
    REQUIRE(demo.steps == w.at("steps").get<std::int64_t>());
    const Stats s = stats(demo.obs, demo.action, demo.steps);
    for (int i = 0; i < 4; ++i) {
      CHECK(s.obs_first[i] == Approx(w.at("obs_first")[i].get<double>()).margin(1e-9).epsilon(0));
      CHECK(s.obs_last[i] == Approx(w.at("obs_last")[i].get<double>()).margin(1e-9).epsilon(0));
    }
    CHECK(s.obs_sum == Approx(w.at("obs_sum").get<double>()).margin(1e-9).epsilon(0));
    CHECK(s.action_sum == Approx(w.at("action_sum").get<double>()).margin(1e-9).epsilon(0));
    CHECK(s.action_abs_max == Approx(w.at("action_abs_max").get<double>()).margin(1e-9).epsilon(0));
    // The last action is 0 by definition.
    CHECK(demo.action[demo.action.size() - 1] == 0.0);
    CHECK(demo.action[demo.action.size() - 2] == 0.0);
  }
}

TEST_CASE("the imported HDF5 file matches expected.json to float32 rounding", "[d3il][shared]") {
  HCP_SKIP_WITHOUT_SHARED();
  hcp::test::TempDir dir;
  const fs::path out = dir.path() / "avoiding_d3il.h5";
  const D3ilImportResult result = import_d3il_avoiding(sample_dir(), out);
  const auto want = expected();
  CHECK(result.episodes == static_cast<int>(want.size()));
  const DatasetFile file = DatasetFile::open(out);
  CHECK(file.meta().env == "avoiding");
  CHECK(nlohmann::json::parse(file.meta().env_args).at("source") == "d3il");
  REQUIRE(file.num_episodes() == want.size());
  const auto files = d3il_demo_files(sample_dir());
  std::int64_t total = 0;
  const auto close = [](double got, double expect) {  // float32 rounding: 1e-6 relative
    return std::abs(got - expect) <= 1e-6 * std::abs(expect) + 1e-12;
  };
  for (size_t i = 0; i < file.num_episodes(); ++i) {
    const Episode episode = file.read_episode(i);
    const std::string name = files[i].filename().string();  // sorted file-name order
    INFO(name);
    CHECK(episode.attrs.at("source_file") == name);
    const auto& w = want.at(name);
    REQUIRE(episode.length() == w.at("steps").get<std::int64_t>());
    const at::Tensor obs = episode.obs.at(kD3ilObsKey).to(torch::kFloat64);
    const at::Tensor action = episode.actions.to(torch::kFloat64);
    CHECK(obs.sizes() == std::vector<std::int64_t>{episode.length(), 4});
    CHECK(action.sizes() == std::vector<std::int64_t>{episode.length(), 2});
    for (int d = 0; d < 4; ++d) {
      CHECK(close(obs[0][d].item<double>(), w.at("obs_first")[d].get<double>()));
      CHECK(close(obs[-1][d].item<double>(), w.at("obs_last")[d].get<double>()));
    }
    CHECK(close(obs.sum().item<double>(), w.at("obs_sum").get<double>()));
    CHECK(close(action.sum().item<double>(), w.at("action_sum").get<double>()));
    CHECK(close(action.abs().max().item<double>(), w.at("action_abs_max").get<double>()));
    CHECK(action[-1].abs().sum().item<double>() == 0.0);
    total += episode.length();
  }
  CHECK(file.total_steps() == total);
  CHECK(result.steps == total);
}

TEST_CASE("files are imported in sorted name order", "[d3il][shared]") {
  HCP_SKIP_WITHOUT_SHARED();
  const auto files = d3il_demo_files(sample_dir());
  for (size_t i = 1; i < files.size(); ++i) CHECK(files[i - 1].filename() < files[i].filename());
}

TEST_CASE("a pickle with a forbidden global fails the import and writes no file", "[d3il]") {
  hcp::test::TempDir dir;
  const fs::path fixtures = fs::path(HCP_SOURCE_DIR) / "test" / "data" / "pickle";
  fs::copy_file(fixtures / "arrays_p4.pkl", dir.path() / "a_good_looking.pkl");
  fs::copy_file(fixtures / "forbidden_global.pkl", dir.path() / "b_evil.pkl");
  const fs::path out = dir.path() / "out.h5";
  CHECK_THROWS_WITH(import_d3il_avoiding(dir.path(), out),
                    Catch::Contains("a_good_looking.pkl") || Catch::Contains("b_evil.pkl"));
  CHECK_FALSE(fs::exists(out));
  fs::remove(dir.path() / "a_good_looking.pkl");
  CHECK_THROWS_WITH(import_d3il_avoiding(dir.path(), out),
                    Catch::Contains("b_evil.pkl") && Catch::Contains("os.system"));
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("an empty folder or a missing folder is one clear error", "[d3il]") {
  hcp::test::TempDir dir;
  CHECK_THROWS_WITH(d3il_demo_files(dir.path()), Catch::Contains("holds no .pkl"));
  CHECK_THROWS_WITH(d3il_demo_files(dir.path() / "nope"), Catch::Contains("is not a folder"));
}

namespace {

namespace pk = hcp::pickle;

// A float array of `rows` x `cols` with values row + col / 4 (exact in binary), in the dtype asked
// for.
pk::Value positions(std::int64_t rows, std::int64_t cols, pk::DType dtype = pk::DType::kFloat64) {
  pk::NdArray a;
  a.dtype = dtype;
  a.shape = {rows, cols};
  for (std::int64_t i = 0; i < rows * cols; ++i) {
    const double v = static_cast<double>(i / cols) + static_cast<double>(i % cols) / 4.0;
    if (dtype == pk::DType::kFloat32) {
      const float f = static_cast<float>(v);
      a.data.append(reinterpret_cast<const char*>(&f), sizeof f);
    } else {
      a.data.append(reinterpret_cast<const char*>(&v), sizeof v);
    }
  }
  return pk::Value::array(std::move(a));
}

pk::Value demo(std::vector<pk::DictEntry> robot) {
  return pk::Value::dict({{pk::Value::string("robot"), pk::Value::dict(std::move(robot))}});
}

}  // namespace

TEST_CASE("a decoded D3IL demo with a structural error is one clear error naming the file",
          "[d3il]") {
  const auto des = [](pk::Value v) {
    return pk::DictEntry{pk::Value::string("des_c_pos"), std::move(v)};
  };
  const auto c = [](pk::Value v) {
    return pk::DictEntry{pk::Value::string("c_pos"), std::move(v)};
  };

  const D3ilDemo ok =
      d3il_demo_from_value(demo({des(positions(3, 3)), c(positions(3, 3))}), "ok.pkl");
  CHECK(ok.steps == 3);
  CHECK(ok.obs == std::vector<double>{0, 0.25, 0, 0.25, 1, 1.25, 1, 1.25, 2, 2.25, 2, 2.25});
  CHECK(ok.action == std::vector<double>{1, 1, 1, 1, 0, 0});

  const auto refused = [](const pk::Value& root, const std::string& text) {
    CHECK_THROWS_AS(d3il_demo_from_value(root, "env_001_00.pkl"), hcp::Error);
    CHECK_THROWS_WITH(d3il_demo_from_value(root, "env_001_00.pkl"), "env_001_00.pkl: " + text);
  };
  refused(pk::Value::list({}), "expected a dict at the top level, got list");
  refused(pk::Value::dict({{pk::Value::string("obs"), positions(3, 3)}}),
          "missing the 'robot' dict");
  refused(pk::Value::dict({{pk::Value::string("robot"), positions(3, 3)}}),
          "missing the 'robot' dict");
  refused(demo({c(positions(3, 3))}), "missing robot['des_c_pos']");
  refused(demo({des(positions(3, 3))}), "missing robot['c_pos']");
  refused(demo({des(pk::Value::list({})), c(positions(3, 3))}),
          "robot['des_c_pos'] is a list, not an array");
  refused(demo({des(positions(3, 3, pk::DType::kInt64)), c(positions(3, 3))}),
          "robot['des_c_pos'] is int64 array (3, 3), expected float64");
  refused(demo({des(positions(3, 1)), c(positions(3, 3))}),
          "robot['des_c_pos'] is float64 array (3, 1), expected a (n, 3) position array");
  refused(demo({des(positions(3, 3)), c(positions(4, 3))}), "des_c_pos has 3 rows but c_pos has 4");

  pk::Value with_nan = positions(4, 3);
  {
    pk::NdArray a = with_nan.as_array();
    const double nan = std::nan("");
    std::memcpy(a.data.data() + (2 * 3 + 1) * sizeof(double), &nan, sizeof nan);  // row 2
    with_nan = pk::Value::array(std::move(a));
  }
  refused(demo({des(positions(4, 3)), c(with_nan)}), "robot['c_pos'] has a NaN or Inf at row 2");

  // float32 positions are accepted (converted exactly)
  CHECK(d3il_demo_from_value(demo({des(positions(2, 3, pk::DType::kFloat32)), c(positions(2, 3))}),
                             "f.pkl")
            .steps == 2);
}
