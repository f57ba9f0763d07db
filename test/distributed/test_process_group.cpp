// The c10d process group (hcp/distributed/process_group.h) with two ranks in two threads of one
// process over loopback Gloo: bucketed averages of mixed dtypes, broadcasts, strings, all-gather,
// and runtime.dist_verify's check, which must stop both ranks when their parameters differ.
#include <torch/torch.h>

#include <array>
#include <catch2/catch.hpp>
#include <chrono>
#include <string>
#include <thread>

#include "hcp/core/error.h"
#include "hcp/distributed/process_group.h"
#include "hcp/train/data_parallel.h"
#include "test/support/skip.h"

using hcp::distributed::LaunchEnv;
using hcp::distributed::ProcessGroup;

namespace {

struct RankOutcome {
  torch::Tensor averaged_float, averaged_double, broadcast;
  std::string text;
  std::vector<std::int64_t> gathered;
  std::string in_sync_error, out_of_sync_error, failure;
};

void run_rank(int rank, int port, RankOutcome& out) {
  try {
    LaunchEnv env;
    env.rank = rank;
    env.world_size = 2;
    env.master_port = port;
    hcp::distributed::GroupSettings settings;
    settings.timeout = std::chrono::seconds(30);
    settings.bucket_bytes = 8;  // several buckets: each tensor alone, flattened and put back
    const auto group = ProcessGroup::create(env, settings);
    const double r = rank;
    out.averaged_float = torch::full({3}, 1.0 + r, torch::kFloat);
    out.averaged_double = torch::full({2, 2}, 10.0 * (1.0 + r), torch::kDouble);
    group->average({out.averaged_float, torch::Tensor(), out.averaged_double});
    out.broadcast = rank == 0 ? torch::arange(5, torch::kFloat) : torch::zeros({5});
    group->broadcast({out.broadcast});
    out.text = group->broadcast_string(rank == 0 ? "runs/2026/folder" : "");
    out.gathered = group->all_gather(100 + rank);

    hcp::train::DataParallel parallel{group, /*verify=*/true};
    hcp::train::TrainingLoopHooks same, differ;
    parallel.install(same, {torch::ones({4})});
    parallel.install(differ, {torch::full({4}, rank == 1 ? 1.0f + 1e-7f : 1.0f)});
    try {
      same.check_in_sync(6);
    } catch (const hcp::Error& e) {
      out.in_sync_error = e.what();
    }
    try {
      differ.check_in_sync(6);
    } catch (const hcp::Error& e) {
      out.out_of_sync_error = e.what();
    }
  } catch (const std::exception& e) {
    out.failure = e.what();
  }
}

}  // namespace

TEST_CASE("two ranks average, broadcast and check that they agree", "[distributed]") {
  if (!hcp::distributed::gloo_available()) {
    HCP_SKIP_UNLESS_CI("this build has no c10d Gloo (libgloo-dev; scripts/setup.sh installs it)");
  }
  const int port = hcp::distributed::free_local_port();
  std::array<RankOutcome, 2> outcome;
  std::thread zero(run_rank, 0, port, std::ref(outcome[0]));
  std::thread one(run_rank, 1, port, std::ref(outcome[1]));
  zero.join();
  one.join();
  for (const RankOutcome& o : outcome) {
    INFO(o.failure);
    REQUIRE(o.failure.empty());
    CHECK(torch::equal(o.averaged_float, torch::full({3}, 1.5, torch::kFloat)));
    CHECK(torch::equal(o.averaged_double, torch::full({2, 2}, 15.0, torch::kDouble)));
    CHECK(torch::equal(o.broadcast, torch::arange(5, torch::kFloat)));
    CHECK(o.text == "runs/2026/folder");
    CHECK(o.gathered == std::vector<std::int64_t>{100, 101});
    CHECK(o.in_sync_error.empty());
    CHECK(o.out_of_sync_error ==
          "runtime.dist_verify: after step 7 rank 1's parameters differ from rank 0's");
  }
}

TEST_CASE("one process has no group: every collective returns its input", "[distributed]") {
  const auto group = ProcessGroup::create(LaunchEnv{}, {});
  torch::Tensor t = torch::full({2}, 3.0);
  group->average({t});
  group->broadcast({t});
  CHECK(torch::equal(t, torch::full({2}, 3.0)));
  CHECK(group->broadcast_string("x") == "x");
  CHECK(group->all_gather(7) == std::vector<std::int64_t>{7});
  CHECK(group->is_main());
  CHECK(hcp::distributed::fingerprint({t}) == hcp::distributed::fingerprint({t.clone()}));
  CHECK(hcp::distributed::fingerprint({t}) != hcp::distributed::fingerprint({t + 1e-6}));
}

TEST_CASE("a group of one runs its collectives over one rank and changes no value",
          "[distributed]") {
  if (!hcp::distributed::gloo_available()) {
    HCP_SKIP_UNLESS_CI("this build has no c10d Gloo (libgloo-dev; scripts/setup.sh installs it)");
  }
  LaunchEnv env;
  env.master_port = hcp::distributed::free_local_port();
  hcp::distributed::GroupSettings settings = hcp::distributed::GroupSettings::with_timeout_s(30);
  CHECK_FALSE(ProcessGroup::create(env, settings)->active());
  settings.group_of_one = true;
  const auto group = ProcessGroup::create(env, settings);
  REQUIRE(group->active());
  CHECK(group->backend() == hcp::distributed::Backend::gloo);
  torch::Tensor t = torch::tensor({0.1f, -2.5f, 3.0f});
  const torch::Tensor before = t.clone();
  group->average({t});
  group->broadcast({t});
  CHECK(torch::equal(t, before));
  CHECK(group->broadcast_string("runs/x") == "runs/x");
  CHECK(group->all_gather(5) == std::vector<std::int64_t>{5});
  group->barrier();
}

TEST_CASE("runtime.dist_backend picks Gloo or NCCL and refuses what this build cannot run",
          "[distributed]") {
  using hcp::distributed::Backend;
  using hcp::distributed::choose_backend;
  CHECK(choose_backend("auto", false) == Backend::gloo);
  CHECK(choose_backend("gloo", true) == Backend::gloo);
  CHECK(choose_backend("auto", true) ==
        (hcp::distributed::nccl_available() ? Backend::nccl : Backend::gloo));
  if (hcp::distributed::nccl_available()) {
    CHECK_THROWS_WITH(choose_backend("nccl", false), Catch::Contains("nccl runs on CUDA devices"));
  } else {
    CHECK_THROWS_WITH(
        choose_backend("nccl", true),
        Catch::Contains("runtime.dist_backend: nccl needs an hcp built against a CUDA "
                        "LibTorch with NCCL"));
  }
  CHECK_THROWS_WITH(choose_backend("mpi", false),
                    Catch::Contains("'mpi' is not auto, gloo or nccl"));

  hcp::RuntimeSettings runtime;
  runtime.dist_timeout_s = 2.5;
  runtime.dist_group_of_one = true;
  const auto s = hcp::distributed::group_settings(runtime, c10::Device(c10::kCPU));
  CHECK(s.timeout == std::chrono::milliseconds(2500));
  CHECK(s.backend == Backend::gloo);
  CHECK(s.group_of_one);
}

TEST_CASE("each rank of a multi-GPU job takes the GPU of its local rank", "[distributed]") {
  using hcp::distributed::rank_device;
  LaunchEnv four;
  four.world_size = 4;
  four.rank = 3;
  four.local_rank = 3;
  const c10::Device cuda0(c10::kCUDA, 0);
  hcp::DeviceSpec cuda;  // runtime.device: cuda (no index)
  cuda.kind = hcp::DeviceSpec::Kind::Cuda;
  hcp::DeviceSpec cuda1 = cuda;
  cuda1.index = 1;  // runtime.device: cuda:1, as given
  CHECK(rank_device(cuda0, cuda, four, 2) == c10::Device(c10::kCUDA, 1));
  CHECK(rank_device(cuda0, cuda, four, 4) == c10::Device(c10::kCUDA, 3));
  CHECK(rank_device(c10::Device(c10::kCUDA, 1), cuda1, four, 4) == c10::Device(c10::kCUDA, 1));
  CHECK(rank_device(c10::Device(c10::kCPU), hcp::DeviceSpec{}, four, 0) == c10::Device(c10::kCPU));
  CHECK(rank_device(cuda0, cuda, LaunchEnv{}, 4) == cuda0);  // one process
}
