// The hcp binary as a user runs it: help, version, config show, run, exit codes, one-line errors.
#include <catch2/catch.hpp>
#include <filesystem>

#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_dataset.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

const fs::path kRepo = HCP_SOURCE_DIR;

}  // namespace

TEST_CASE("hcp --help lists the subcommands", "[cli]") {
  const auto r = run_hcp("--help", kRepo);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.out,
             Catch::Contains("run") && Catch::Contains("config") && Catch::Contains("version"));
}

TEST_CASE("hcp version reports versions, CUDA, BLAS and threads", "[cli]") {
  const auto r = run_hcp("version", kRepo);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::StartsWith("hcp 0."));
  CHECK_THAT(r.out, Catch::Contains("LibTorch "));
  CHECK_THAT(r.out, Catch::Contains("CUDA: "));
  CHECK_THAT(r.out, Catch::Contains("BLAS: "));
  CHECK_THAT(r.out, Catch::Contains("threads: "));
  CHECK_THAT(r.out, Catch::Contains("CPU: ") && Catch::Contains("hcp's kernels for "));
}

TEST_CASE("HCP_MAX_CPU_ISA caps hcp's kernels; a bad value is one line before any work", "[cli]") {
  const auto capped =
      run_process(std::string("HCP_MAX_CPU_ISA=none '") + HCP_CLI_PATH + "' version", kRepo);
  REQUIRE(capped.exit_code == 0);
  CHECK_THAT(capped.out, Catch::Contains("hcp's kernels for none"));
  const auto bad =
      run_process(std::string("HCP_MAX_CPU_ISA=sse9 '") + HCP_CLI_PATH + "' version", kRepo);
  CHECK(bad.exit_code == 2);
  CHECK(bad.out.empty());
  CHECK(bad.err == "hcp: error: HCP_MAX_CPU_ISA: expected none, avx2 or avx512, got 'sse9'\n");
}

TEST_CASE("hcp config show prints the resolved config with overrides applied", "[cli]") {
  const auto r = run_hcp("config show experiments/quickstart.yaml runtime.seed=3", kRepo);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("name: quickstart"));
  CHECK_THAT(r.out, Catch::Contains("seed: 3"));
  CHECK_THAT(r.out, Catch::Contains("threads: auto"));  // from configs/runtime/default.yaml
  CHECK_THAT(r.out, Catch::Contains("root: runs"));
}

TEST_CASE("configuration errors exit 2 with one line naming file, line and key", "[cli]") {
  TempDir dir;
  dir.write("e.yaml", "name: e\nruntime:\n  thread: 2\n");
  SECTION("unknown key") {
    const auto r = run_hcp("config show e.yaml", dir.path());
    CHECK(r.exit_code == 2);
    check_one_line_error(
        r, "e.yaml:3: unknown key 'runtime.thread' (did you mean 'runtime.threads'?)");
  }
  SECTION("wrong type in an override") {
    const auto r = run_hcp("config show experiments/quickstart.yaml runtime.threads=fast", kRepo);
    CHECK(r.exit_code == 2);
    check_one_line_error(r, "runtime.threads: expected auto or an integer >= 1, got 'fast'");
  }
  SECTION("missing file") {
    const auto r = run_hcp("run nowhere.yaml", dir.path());
    CHECK(r.exit_code == 2);
    check_one_line_error(r, "'nowhere.yaml' not found");
  }
}

TEST_CASE("usage errors exit 2 with one line", "[cli]") {
  TempDir dir;
  const auto unknown = run_hcp("frobnicate", dir.path());
  CHECK(unknown.exit_code == 2);
  check_one_line_error(unknown, "frobnicate");
  const auto no_file = run_hcp("config show", dir.path());
  CHECK(no_file.exit_code == 2);
  check_one_line_error(no_file, "missing experiment file");
  const auto no_sub = run_hcp("config", dir.path());
  CHECK(no_sub.exit_code == 2);
}

TEST_CASE("hcp run with CUDA requested on a CPU-only machine exits 2", "[cli][run]") {
  TempDir dir;
  const auto r = run_hcp("run runtime.device=cuda run.root=out", dir.path());
  if (r.exit_code == 0) {
    HCP_SKIP("this machine has CUDA");
  }
  CHECK(r.exit_code == 2);
  check_one_line_error(r, "CUDA is not available");
  CHECK_FALSE(fs::exists(dir.path() / "out"));  // nothing is created before validation
}

TEST_CASE("hcp import d3il and hcp info dataset on the real sample", "[cli][data][shared]") {
  const fs::path sample = hcp::test::shared_dir();
  if (sample.empty()) {
    HCP_SKIP_UNLESS_CI(
        "../shared/data/d3il_avoiding_sample not found (a fresh clone has no ../shared)");
  }
  TempDir dir;
  const auto imported = run_hcp(
      "import d3il '" + (sample / "data" / "d3il_avoiding_sample").string() + "' --out d.h5",
      dir.path());
  INFO(imported.err);
  REQUIRE(imported.exit_code == 0);
  CHECK_THAT(imported.out, Catch::StartsWith("imported 8 demonstrations, 673 steps"));
  const auto info = run_hcp("info dataset d.h5", dir.path());
  REQUIRE(info.exit_code == 0);
  CHECK_THAT(info.out, Catch::Contains("episodes  8, 673 steps"));
  CHECK_THAT(info.out, Catch::Contains("min 68") && Catch::Contains("max 103"));
  CHECK_THAT(info.out, Catch::Contains("obs/state"));
}

TEST_CASE("hcp import zarr, info dataset and replay on DP's Push-T sample", "[cli][data][shared]") {
  const fs::path shared = hcp::test::shared_dir();
  if (shared.empty()) {
    HCP_SKIP_UNLESS_CI("../shared/data/dp_pusht_sample not found (a fresh clone has no ../shared)");
  }
  TempDir dir;
  const std::string zarr =
      (shared / "data" / "dp_pusht_sample" / "pusht_cchi_v7_sample.zarr").string();
  const auto imported = run_hcp("import zarr '" + zarr + "' --out d.h5", dir.path());
  INFO(imported.err);
  REQUIRE(imported.exit_code == 0);
  CHECK_THAT(imported.out, Catch::StartsWith("imported 10 demonstrations, 1280 steps -> d.h5"));
  const auto info = run_hcp("info dataset d.h5", dir.path());
  REQUIRE(info.exit_code == 0);
  CHECK_THAT(info.out, Catch::Contains("env       pusht"));
  CHECK_THAT(info.out, Catch::Contains("episodes  10, 1280 steps"));
  for (const char* key : {"obs/state       [6]", "obs/keypoints   [20]",
                          "obs/image       [96, 96, 3]", "obs/agent_pos", "obs/n_contacts"}) {
    CHECK_THAT(info.out, Catch::Contains(key));
  }
  const auto lowdim = run_hcp("import zarr '" + zarr + "' --out l.h5 --no-images", dir.path());
  REQUIRE(lowdim.exit_code == 0);
  CHECK_THAT(lowdim.out, Catch::Contains(", no images -> l.h5"));
  const auto replay = run_hcp("replay l.h5", dir.path());
  INFO(replay.err);
  REQUIRE(replay.exit_code == 0);
  CHECK_THAT(replay.out, Catch::Contains("in env 'pusht' (default settings)"));
  CHECK_THAT(replay.out, Catch::Contains("after  1 actions: block_position_px"));
  CHECK_THAT(replay.out, Catch::Contains("after 50 actions: block_angle_rad"));
  CHECK_THAT(replay.out, Catch::Contains("recorded reward    final median"));

  const auto missing = run_hcp("import zarr nowhere.zarr --out x.h5", dir.path());
  CHECK(missing.exit_code == 1);
  check_one_line_error(missing, "nowhere.zarr/.zgroup: missing zarr group header");
  CHECK_FALSE(fs::exists(dir.path() / "x.h5"));
}

TEST_CASE("bad dataset input exits 1 with one line and writes nothing", "[cli][data]") {
  TempDir dir;
  dir.write("notes.h5", "this is not HDF5\n");
  const auto not_hdf5 = run_hcp("info dataset notes.h5", dir.path());
  CHECK(not_hdf5.exit_code == 1);
  check_one_line_error(not_hdf5, "notes.h5");
  const auto missing = run_hcp("info dataset none.h5", dir.path());
  CHECK(missing.exit_code == 1);
  check_one_line_error(missing, "none.h5");
  fs::create_directories(dir.path() / "demos");
  fs::copy_file(kRepo / "test/data/pickle/forbidden_global.pkl", dir.path() / "demos/a.pkl");
  const auto evil = run_hcp("import d3il demos --out out.h5", dir.path());
  CHECK(evil.exit_code == 1);
  check_one_line_error(evil, "os.system");
  CHECK_FALSE(fs::exists(dir.path() / "out.h5"));
  const auto usage = run_hcp("import d3il demos", dir.path());  // --out is required
  CHECK(usage.exit_code == 2);
}

TEST_CASE("hcp info model reports Diffusion Policy's exact parameter counts", "[cli][models]") {
  const auto low = run_hcp("info model experiments/reference/dp_pusht_lowdim.yaml", kRepo);
  INFO(low.err);
  REQUIRE(low.exit_code == 0);
  CHECK_THAT(low.out, Catch::Contains("unet ") && Catch::Contains("65,783,298"));
  const auto image = run_hcp("info model experiments/reference/dp_pusht_image.yaml", kRepo);
  REQUIRE(image.exit_code == 0);
  CHECK_THAT(image.out, Catch::Contains("251,511,938"));  // the UNet
  CHECK_THAT(image.out, Catch::Contains("11,197,088"));   // the camera encoder
}

TEST_CASE("hcp info schedule prints the noise schedule as CSV", "[cli][diffusion]") {
  const auto r = run_hcp("info schedule experiments/teacher_d3il_avoiding.yaml", kRepo);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::StartsWith("t,beta,alphas_cumprod,alpha,sigma\n0,"));
  CHECK(std::count(r.out.begin(), r.out.end(), '\n') == 81);  // header + K = 80 rows
}

TEST_CASE("hcp train, resume, and a refused resume that changes nothing", "[cli][train]") {
  TempDir dir;
  hcp::test::write_two_mode_dataset(dir.path() / "toy.h5");
  dir.write("toy.yaml",
            hcp::test::tiny_teacher_yaml(dir.path() / "toy.h5") + "run: {root: runs}\n");
  const auto trained = run_hcp("train toy.yaml train.steps=10", dir.path());
  INFO(trained.err);
  REQUIRE(trained.exit_code == 0);
  const fs::path run = dir.path() / fs::path(trained.out.substr(0, trained.out.find('\n')));
  CHECK(fs::exists(run / "teacher.ckpt"));
  CHECK(fs::exists(run / "checkpoints" / "step_00000010.ckpt"));
  CHECK_THAT(read_text(run / "metrics.csv"), Catch::StartsWith("step,loss,lr,steps_per_s\n1,"));
  const std::string config = read_text(run / "config.yaml");
  CHECK_THAT(config, Catch::Contains("steps: 10"));

  const auto resumed = run_hcp("train --resume '" + run.string() + "' train.steps=15", dir.path());
  INFO(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  CHECK(fs::exists(run / "checkpoints" / "step_00000015.ckpt"));
  const std::string metrics = read_text(run / "metrics.csv");
  CHECK(std::count(metrics.begin(), metrics.end(), '\n') == 16);  // header + steps 1..15
  const std::string config_after = read_text(run / "config.yaml");
  CHECK_THAT(config_after, Catch::Contains("steps: 15"));

  const auto refused = run_hcp(
      "train --resume '" + run.string() + "' 'policy.unet.down_dims=[8, 16]' train.steps=20",
      dir.path());
  CHECK(refused.exit_code == 1);
  check_one_line_error(refused, "does not match the model built from the config");
  CHECK(read_text(run / "config.yaml") == config_after);  // the refused resume wrote nothing
  CHECK(read_text(run / "metrics.csv") == metrics);

  // A missing dataset is one error, and no run folder is created for it.
  const auto missing = run_hcp("train toy.yaml dataset.path=nope.h5 run.root=other", dir.path());
  CHECK(missing.exit_code == 1);
  check_one_line_error(missing, "nope.h5");
  CHECK_FALSE(fs::exists(dir.path() / "other"));
}
