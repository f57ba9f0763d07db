// `hcp train --nproc N` / `hcp distill --nproc N`: N local ranks of this very binary, for users
// without torchrun or Slurm. Each child gets torchrun's variables (RANK, LOCAL_RANK, WORLD_SIZE,
// MASTER_ADDR=127.0.0.1, MASTER_PORT = a free port) and the same arguments without --nproc.
// Torch-free.
#pragma once

#include <string>
#include <vector>

namespace hcp::distributed {

/// `arguments` without "--nproc N" / "--nproc=N".
std::vector<std::string> without_nproc(const std::vector<std::string>& arguments);

/// Runs `program arguments...` as ranks 0..n-1 and waits for them. When one fails, the others
/// are stopped (SIGTERM) and its exit code is returned; 0 when all succeed.
int run_local_ranks(int n, const std::string& program, const std::vector<std::string>& arguments);

}  // namespace hcp::distributed
