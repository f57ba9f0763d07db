// The launch environment of data-parallel training: torchrun's and Slurm's variables, Slurm node
// lists, and one clear error per bad value (hcp/distributed/launch_env.h).
#include <catch2/catch.hpp>
#include <map>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/distributed/launch_env.h"
#include "hcp/distributed/local_launch.h"

using hcp::distributed::first_slurm_host;
using hcp::distributed::LaunchEnv;
using hcp::distributed::read_launch_env;

namespace {

// Where a launch puts this process, as one line to compare.
std::string where(const LaunchEnv& e) {
  return "rank " + std::to_string(e.rank) + " of " + std::to_string(e.world_size) + ", local " +
         std::to_string(e.local_rank) + ", master " + e.master_addr + ":" +
         std::to_string(e.master_port);
}

LaunchEnv read(const std::map<std::string, std::string>& vars) {
  return read_launch_env([&](const std::string& name) -> std::optional<std::string> {
    const auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  });
}

std::string error_of(const std::map<std::string, std::string>& vars) {
  try {
    read(vars);
  } catch (const hcp::ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("no launcher: one process, the same code path", "[distributed]") {
  const LaunchEnv env = read({});
  CHECK(env.world_size == 1);
  CHECK(env.rank == 0);
  CHECK_FALSE(env.distributed());
  CHECK(env.launcher == "none");
}

TEST_CASE("torchrun's variables", "[distributed]") {
  const LaunchEnv env = read({{"RANK", "3"},
                              {"WORLD_SIZE", "4"},
                              {"LOCAL_RANK", "1"},
                              {"MASTER_ADDR", "node7"},
                              {"MASTER_PORT", "29555"},
                              {"TORCHELASTIC_USE_AGENT_STORE", "True"},
                              {"TORCHELASTIC_RESTART_COUNT", "2"}});
  CHECK(env.launcher == "torchrun");
  CHECK(where(env) == "rank 3 of 4, local 1, master node7:29555");
  CHECK(env.agent_store);
  CHECK(env.restart_count == 2);
  CHECK(env.distributed());
}

TEST_CASE("Slurm's variables, the master from MASTER_ADDR or the node list", "[distributed]") {
  const LaunchEnv env = read({{"SLURM_PROCID", "5"},
                              {"SLURM_NTASKS", "8"},
                              {"SLURM_LOCALID", "1"},
                              {"SLURM_JOB_NODELIST", "gpu[03-04,9],cpu1"}});
  CHECK(env.launcher == "slurm");
  CHECK(where(env) == "rank 5 of 8, local 1, master gpu03:29500");
  CHECK(read({{"SLURM_PROCID", "0"},
              {"SLURM_NTASKS", "2"},
              {"SLURM_JOB_NODELIST", "a,b"},
              {"MASTER_ADDR", "10.0.0.1"}})
            .master_addr == "10.0.0.1");
  // torchrun's variables win when both are set (torchrun inside an allocation).
  CHECK(
      read(
          {{"SLURM_NTASKS", "8"}, {"WORLD_SIZE", "2"}, {"RANK", "1"}, {"MASTER_ADDR", "127.0.0.1"}})
          .launcher == "torchrun");
}

TEST_CASE("Slurm node lists: the first host", "[distributed]") {
  CHECK(first_slurm_host("node01") == "node01");
  CHECK(first_slurm_host("a,b,c") == "a");
  CHECK(first_slurm_host("node[03-05]") == "node03");
  CHECK(first_slurm_host("node[9,11-12],gpu[1-2]") == "node9");
  CHECK(first_slurm_host("rack1-node[007-010]") == "rack1-node007");
}

TEST_CASE("bad launch variables give one line naming the variable", "[distributed]") {
  CHECK_THAT(error_of({{"WORLD_SIZE", "two"}}), Catch::Contains("WORLD_SIZE='two'"));
  CHECK_THAT(error_of({{"WORLD_SIZE", "2"}, {"RANK", "2"}, {"MASTER_ADDR", "h"}}),
             Catch::Contains("rank 2 is outside [0, 2)"));
  CHECK_THAT(error_of({{"WORLD_SIZE", "2"}, {"RANK", "0"}}), Catch::Contains("MASTER_ADDR"));
  CHECK_THAT(error_of({{"SLURM_NTASKS", "2"}}), Catch::Contains("SLURM_JOB_NODELIST"));
  CHECK_THAT(error_of({{"WORLD_SIZE", "1"}, {"MASTER_PORT", "70000"}}),
             Catch::Contains("MASTER_PORT=70000"));
}

TEST_CASE("--nproc is taken out of the arguments the ranks get", "[distributed]") {
  using hcp::distributed::without_nproc;
  CHECK(without_nproc({"train", "e.yaml", "--nproc", "2", "train.steps=3"}) ==
        std::vector<std::string>{"train", "e.yaml", "train.steps=3"});
  CHECK(without_nproc({"train", "--nproc=4", "e.yaml"}) ==
        std::vector<std::string>{"train", "e.yaml"});
  CHECK(hcp::distributed::free_local_port() > 0);
}
