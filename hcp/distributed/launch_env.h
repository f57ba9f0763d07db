// Where this process stands in a data-parallel job, read from its environment: torchrun's
// RANK / WORLD_SIZE / LOCAL_RANK / MASTER_ADDR / MASTER_PORT, or Slurm's SLURM_PROCID /
// SLURM_NTASKS / SLURM_LOCALID with the master host taken from MASTER_ADDR or the first host of
// SLURM_JOB_NODELIST (docs/distributed.md). Torch-free: the process group is process_group.h.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace hcp::distributed {

struct LaunchEnv {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  std::string launcher = "none";  ///< "none", "torchrun" or "slurm": who set the variables
  /// torchrun's elastic agent already serves the TCPStore on MASTER_PORT (every rank is then a
  /// client, under the prefix /worker/attempt_<restart_count>/).
  bool agent_store = false;
  int restart_count = 0;

  bool distributed() const { return world_size > 1; }
};

/// Reads a variable; std::nullopt when it is unset or empty. The default reads the process's
/// environment; tests pass their own.
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;
std::optional<std::string> process_env(const std::string& name);

/// The launch environment: torchrun's variables when WORLD_SIZE is set, else Slurm's when
/// SLURM_NTASKS is, else a single process. Throws hcp::ConfigError naming the variable for a
/// value that is not a number, a rank outside [0, world), or a missing master address.
LaunchEnv read_launch_env(const EnvLookup& env = process_env);

/// The first host of a Slurm node list: "node[03-05,9],gpu1" -> "node03", "a,b" -> "a".
std::string first_slurm_host(const std::string& nodelist);

/// A local port that is free now (bound to port 0 and released): for `hcp train --nproc N`.
int free_local_port();

}  // namespace hcp::distributed
