// `hcp distill` and `hcp bench` as a user runs them: run folder, student.ckpt, metrics, the
// bench table and JSON, exit codes and one-line errors.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "hcp/core/runtime.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/checkpoint.h"
#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_dataset.h"
#include "test/support/toy_training.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

const fs::path kRepo = HCP_SOURCE_DIR;

// A toy experiment file and a 5-step teacher trained through the library.
struct Toy {
  TempDir dir;
  fs::path yaml, teacher;
  Toy() {
    test_dataset();
    yaml = dir.write("toy.yaml", hcp::test::tiny_teacher_yaml(dir.path() / "toy.h5") +
                                     "run: {root: '" + (dir.path() / "runs").string() + "'}\n"
                                     "distill: {steps: 4, batch_size: 16, log_every: 2, val_every: 2, val_batches: 1, jump_times: [14, 19]}\n");
    const hcp::experiment::Experiment e =
        hcp::experiment::load_experiment(yaml.string(), {"train.steps=5"});
    hcp::apply_runtime(e.settings.runtime);
    teacher = hcp::test::train_toy_teacher(e, dir.path() / "teacher");
  }
  void test_dataset() { hcp::test::write_two_mode_dataset(dir.path() / "toy.h5"); }
};

}  // namespace

TEST_CASE("hcp distill writes a student run and refuses bad input in one line", "[cli][distill]") {
  Toy toy;
  const std::string yaml = "'" + toy.yaml.string() + "'";
  const std::string teacher = "'" + toy.teacher.string() + "'";

  const auto r = run_hcp("distill " + yaml + " --teacher " + teacher, kRepo);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const fs::path run = r.out.substr(0, r.out.find('\n'));
  CHECK(fs::exists(run / "student.ckpt"));
  CHECK(fs::exists(run / "config.yaml"));
  CHECK_THAT(read_text(run / "config.yaml"), Catch::Contains("teacher: " + toy.teacher.string()));
  CHECK_THAT(read_text(run / "metrics.csv"),
             Catch::Contains("val_ode_mse_t19") && Catch::Contains("denoiser_ode_mse_t14"));

  // Resume from the run folder with the stored config, extending the run. A temporary file that a
  // killed writer left (pid 999999999 runs nowhere) is removed first.
  const fs::path stale = run / "checkpoints" / ".step_00000002.tmp-999999999-0.ckpt";
  { std::ofstream(stale) << "half a checkpoint"; }
  const auto resumed = run_hcp("distill --resume '" + run.string() + "' distill.steps=6", kRepo);
  INFO(resumed.err);
  CHECK(resumed.exit_code == 0);
  CHECK_THAT(read_text(run / "metrics.csv"), Catch::Contains("\n6,"));
  CHECK_FALSE(fs::exists(stale));
  CHECK_THAT(resumed.err, Catch::Contains("removed 1 temporary file(s) of a killed run"));

  check_one_line_error(run_hcp("distill " + yaml, kRepo), "needs --teacher");
  const auto typo = run_hcp("distill " + yaml + " --teacher " + teacher + " distill.alhpa=2", kRepo);
  CHECK(typo.exit_code == 2);
  check_one_line_error(typo, "distill.alhpa");
  // No jump times and a sampler without a jump (the toy's ddpm): nothing to train the windows on.
  check_one_line_error(run_hcp("distill " + yaml + " --teacher " + teacher + " distill.jump_times=[]", kRepo),
                       "distill.jump_times: empty, and the sampler (type 'ddpm') has no jump time");
  const auto wrong = run_hcp("distill " + yaml + " --teacher '" + (run / "student.ckpt").string() + "'", kRepo);
  CHECK(wrong.exit_code == 1);
  check_one_line_error(wrong, "not a teacher");
}

TEST_CASE("hcp train past a file-size limit fails in one line and keeps the last checkpoint",
          "[cli][train][disk]") {
  Toy toy;
  const fs::path run = toy.teacher.parent_path();
  const fs::path last = hcp::train::find_checkpoint(run);
  REQUIRE(fs::is_regular_file(last));
  const std::string before = hcp::test::read_text(last);
  REQUIRE(before.size() > 200 * 1024);  // a checkpoint cannot fit under the limit below
  // ulimit -f 200: no file may grow past 200 KiB (what a full disk does to the next write).
  const auto r = hcp::test::run_process("ulimit -f 200; '" + std::string(HCP_CLI_PATH) +
                                            "' train '" + toy.yaml.string() + "' --resume '" +
                                            run.string() + "' train.steps=10",
                                        kRepo);
  CHECK(r.exit_code == 1);
  hcp::test::check_one_line_error(r, "cannot write '");
  CHECK_THAT(r.err, Catch::Contains("File too large (disk full, or a file-size limit?)"));
  for (const auto& entry : fs::recursive_directory_iterator(run)) {
    INFO(entry.path());
    CHECK(entry.path().filename().string().find(".tmp-") == std::string::npos);
  }
  CHECK(hcp::test::read_text(last) == before);
  CHECK(hcp::train::find_checkpoint(run) == last);
  CHECK(hcp::policy::Checkpoint::open(last).info().step == 5);
}

TEST_CASE("hcp bench times every sampler and writes bench.json", "[cli][bench]") {
  TempDir dir;
  const std::string small =
      " policy.unet.down_dims=[16,32] policy.unet.kernel_size=3 policy.unet.n_groups=4"
      " policy.unet.step_embed_dim=16 bench.calls=3 bench.warmup=1 runtime.threads=1"
      " run.root='" + (dir.path() / "runs").string() + "'";
  const auto r = run_hcp("bench experiments/bench.yaml" + small, kRepo);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("sampler/ddpm") && Catch::Contains("sampler/consistency"));
  CHECK_THAT(r.out, Catch::Contains("speed-up") && Catch::Contains("vs eager"));
  CHECK_THAT(r.out, Catch::Contains("eager") && Catch::Contains("torchscript"));
  const std::string last = r.out.substr(r.out.rfind('\n', r.out.size() - 2) + 1);
  const fs::path run = last.substr(0, last.size() - 1);
  const std::string json = read_text(run / "bench.json");
  CHECK_THAT(json, Catch::Contains("\"nfe\": 80") && Catch::Contains("\"nfe\": 26") &&
                       Catch::Contains("\"nfe\": 6") && Catch::Contains("\"nfe\": 1,"));
  CHECK_THAT(json, Catch::Contains("\"batch\": 8"));
  CHECK_THAT(json, Catch::Contains("\"runtime\": \"torchscript\""));
  CHECK_THAT(json, Catch::Contains("\"runtime\": \"torchscript-aten\""));

  const auto unknown = run_hcp("bench experiments/bench.yaml" + small + " bench.samplers=[sampler/nope]", kRepo);
  CHECK(unknown.exit_code == 2);
  check_one_line_error(unknown, "sampler/nope");
  const auto bad_type = run_hcp("bench experiments/bench.yaml" + small + " \"bench.samplers=['sampler/hcp type=fast']\"", kRepo);
  CHECK(bad_type.exit_code == 2);
  check_one_line_error(bad_type, "unknown sampler 'fast'");

  // Without a DDPM row there is no baseline: time/base and speed-up print "-", not 0.
  const auto no_base = run_hcp("bench experiments/bench.yaml" + small +
                                   " bench.samplers=[sampler/hcp] bench.torchscript=false",
                               kRepo);
  INFO(no_base.err);
  REQUIRE(no_base.exit_code == 0);
  const std::string hcp_line = no_base.out.substr(no_base.out.find("\nsampler/hcp") + 1);
  CHECK_THAT(hcp_line.substr(0, hcp_line.find('\n')), Catch::Contains("  -  ") && !Catch::Contains("0.0x"));
}

TEST_CASE("hcp bench times each network under every conv_impl beside its floor", "[cli][bench]") {
  TempDir dir;
  const std::string args =
      " \"bench.networks=['policy/unet_small down_dims=[16,32] kernel_size=3 n_groups=4 step_embed_dim=16']\""
      " bench.network_batch_sizes=[1,2] bench.train_batch_sizes=[4] bench.calls=2 bench.warmup=0"
      " bench.train_calls=1 bench.distill_ode_steps=2 runtime.threads=1"
      " run.root='" + (dir.path() / "runs").string() + "'";
  const auto r = run_hcp("bench experiments/bench_networks.yaml" + args, kRepo);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("GB/s streaming read") && Catch::Contains("GFLOP/s sgemm"));
  CHECK_THAT(r.out, Catch::Contains("floor ms") && Catch::Contains("vs aten"));
  for (const char* impl : {"  aten  ", "  gemm  ", "  auto  "}) {
    INFO(impl);
    CHECK_THAT(r.out, Catch::Contains(std::string(impl) + "forward") &&
                          Catch::Contains(std::string(impl) + "teacher step") &&
                          Catch::Contains(std::string(impl) + "distill step"));
  }
  const std::string last = r.out.substr(r.out.rfind('\n', r.out.size() - 2) + 1);
  const std::string json = read_text(fs::path(last.substr(0, last.size() - 1)) / "bench.json");
  CHECK_THAT(json, Catch::Contains("\"networks\"") && Catch::Contains("\"conv_impl\": \"gemm\"") &&
                       Catch::Contains("\"kind\": \"distill step\"") && Catch::Contains("\"read_gb_s\""));

  const auto bad = run_hcp("bench experiments/bench_networks.yaml bench.networks=[policy/nope] run.root='" +
                               (dir.path() / "runs").string() + "'",
                           kRepo);
  CHECK(bad.exit_code == 2);
  check_one_line_error(bad, "policy/nope");
  const auto bad_impl = run_hcp("bench experiments/bench_networks.yaml bench.conv_impls=[fast]", kRepo);
  CHECK(bad_impl.exit_code == 2);
  check_one_line_error(bad_impl, "one of auto, aten, gemm");
}
