// Data-parallel `hcp train` and `hcp distill` over loopback Gloo, as a user runs them
// (docs/distributed.md): two ranks stay bit-identical after every step (runtime.dist_verify) and
// end where one process with the same global batch ends (to 1e-5); a resumed two-rank run is
// exact; a rank that dies stops the other within the timeout; a batch that does not divide is
// refused naming both numbers.
#include <signal.h>
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <thread>

#include "hcp/distributed/launch_env.h"
#include "hcp/distributed/process_group.h"
#include "test/support/checkpoint_weights.h"
#include "test/support/run_process.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_cli_run.h"

namespace fs = std::filesystem;
using namespace hcp::test;

// Every case needs c10d's Gloo backend (libgloo-dev, which scripts/setup.sh installs).
#define HCP_SKIP_WITHOUT_GLOO()            \
  if (!hcp::distributed::gloo_available()) \
  HCP_SKIP_UNLESS_CI("this build has no c10d Gloo (libgloo-dev; scripts/setup.sh installs it)")

namespace {

bool running(pid_t pid) {
  const std::string stat = read_text("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t close = stat.rfind(')');
  return close != std::string::npos && close + 2 < stat.size() && stat[close + 2] != 'Z';
}

}  // namespace

TEST_CASE("2 ranks train the teacher in sync, as one process does, and resume exactly",
          "[distributed][train]") {
  HCP_SKIP_WITHOUT_GLOO();
  ToyCliRun toy;
  const fs::path one = toy.run("train toy.yaml");
  const fs::path two = toy.run("train toy.yaml --nproc 2 runtime.dist_verify=true");
  CHECK(max_difference(checkpoint_weights(one / "teacher.ckpt", false),
                       checkpoint_weights(two / "teacher.ckpt", false)) < 1e-5);
  // Rank 0 wrote the folder; rank 1 only its log.
  CHECK(fs::exists(two / "log.rank1.txt"));
  CHECK_FALSE(fs::exists(two / "log.rank0.txt"));
  CHECK(read_text(two / "metrics.csv") != "");

  // Resume the 2-rank run from its step-10 checkpoint (in a copy of the folder): bit for bit.
  const fs::path copy = toy.dir.path() / "resumed";
  fs::copy(two, copy, fs::copy_options::recursive);
  fs::remove(copy / "checkpoints" / "step_00000020.ckpt");
  toy.run("train --nproc 2 --resume '" + (copy / "checkpoints" / "step_00000010.ckpt").string() +
          "'");
  CHECK(max_difference(checkpoint_weights(two / "checkpoints" / "step_00000020.ckpt", false),
                       checkpoint_weights(copy / "checkpoints" / "step_00000020.ckpt", false)) ==
        0.0);
}

TEST_CASE("a group of one (runtime.dist_group_of_one) trains as one process does, bit for bit",
          "[distributed][train]") {
  HCP_SKIP_WITHOUT_GLOO();
  ToyCliRun toy;
  const fs::path plain = toy.run("train toy.yaml train.steps=6");
  const auto r =
      run_hcp("train toy.yaml train.steps=6 runtime.dist_group_of_one=true", toy.dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("rank 0 of 1 (none, auto)"));  // the group formed
  const std::string out = r.out.substr(0, r.out.find_last_not_of('\n') + 1);
  const fs::path grouped =
      out.substr(out.rfind('\n') == std::string::npos ? 0 : out.rfind('\n') + 1);
  CHECK(max_difference(checkpoint_weights(plain / "teacher.ckpt", false),
                       checkpoint_weights(grouped / "teacher.ckpt", false)) == 0.0);
}

TEST_CASE("2 ranks distil the student as one process does", "[distributed][distill]") {
  HCP_SKIP_WITHOUT_GLOO();
  ToyCliRun toy;
  const fs::path teacher = toy.run("train toy.yaml train.steps=5") / "teacher.ckpt";
  const std::string distill = "distill toy.yaml --teacher '" + teacher.string() + "'";
  const fs::path one = toy.run(distill);
  const fs::path two = toy.run(distill + " --nproc 2 runtime.dist_verify=true");
  CHECK(max_difference(checkpoint_weights(one / "student.ckpt", true),
                       checkpoint_weights(two / "student.ckpt", true)) < 1e-5);
}

TEST_CASE("a batch that does not divide over the ranks is refused, naming both",
          "[distributed][train]") {
  HCP_SKIP_WITHOUT_GLOO();
  ToyCliRun toy;
  const auto r = run_hcp("train toy.yaml --nproc 2 train.batch_size=31", toy.dir.path());
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Contains("train.batch_size = 31 does not divide evenly over 2 ranks"));
  CHECK_FALSE(fs::exists(toy.dir.path() / "runs"));
}

TEST_CASE("a diverged 2-rank run stops on both ranks, each naming rank 0's last checkpoint",
          "[distributed][train]") {
  HCP_SKIP_WITHOUT_GLOO();
  ToyCliRun toy;
  const auto r = run_hcp(
      "train toy.yaml --nproc 2 train.lr=1e30 train.lr_schedule=constant train.warmup_steps=0 "
      "train.checkpoint_every=1",
      toy.dir.path());
  INFO(r.err);
  CHECK(r.exit_code == 1);
  // Both ranks see the same averaged loss, stop at the same step and name the same file.
  const std::string needle = "The last good checkpoint is ";
  const size_t first = r.err.find(needle);
  REQUIRE(first != std::string::npos);
  const size_t end = r.err.find('\n', first);
  const std::string line = r.err.substr(first, end - first);
  const size_t second = r.err.find(line, end);
  CHECK(second != std::string::npos);
  CHECK(fs::exists(line.substr(needle.size())));
}

TEST_CASE("when one rank dies the other stops within runtime.dist_timeout_s",
          "[distributed][train]") {
  HCP_SKIP_WITHOUT_GLOO();
  ToyCliRun toy;
  const std::string env = "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" +
                          std::to_string(hcp::distributed::free_local_port());
  const std::string train = std::string(" '") + HCP_CLI_PATH +
                            "' train toy.yaml train.steps=1000000 runtime.dist_timeout_s=20";
  // Rank 0 records its exit code; rank 1's pid is the one to kill.
  run_process("(RANK=0 " + env + train + " >r0.log 2>&1; echo $? >r0.rc) >/dev/null 2>&1 &",
              toy.dir.path());
  const auto started =
      run_process("RANK=1 " + env + train + " >r1.log 2>&1 & echo $!", toy.dir.path());
  const pid_t rank1 = std::stoi(started.out);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  // Kill rank 1 once both train (its log names the run folder rank 0 made).
  while (read_text(toy.dir.path() / "r1.log").find("run folder") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  REQUIRE(running(rank1));
  ::kill(rank1, SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  // The shell creates r0.rc before `echo` writes the code into it: wait for the whole line.
  while (read_text(toy.dir.path() / "r0.rc").find('\n') == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  const std::string log = read_text(toy.dir.path() / "r0.log");
  INFO(log);
  REQUIRE(fs::exists(toy.dir.path() / "r0.rc"));
  CHECK(read_text(toy.dir.path() / "r0.rc") == "1\n");
  CHECK(seconds < 20);
  CHECK_THAT(log, Catch::Contains("failed on rank 0 of 2"));
}
