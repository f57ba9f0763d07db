#include "hcp/distributed/launch_env.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>

#include "hcp/core/error.h"

namespace hcp::distributed {
namespace {

int int_var(const EnvLookup& env, const std::string& name, int fallback) {
  const std::optional<std::string> text = env(name);
  if (!text) return fallback;
  try {
    size_t used = 0;
    const int value = std::stoi(*text, &used);
    if (used == text->size()) return value;
  } catch (const std::exception&) {
  }
  throw ConfigError("environment variable " + name + "='" + *text + "': expected an integer");
}

}  // namespace

std::optional<std::string> process_env(const std::string& name) {
  const char* value = std::getenv(name.c_str());
  if (value == nullptr || *value == '\0') return std::nullopt;
  return std::string(value);
}

std::string first_slurm_host(const std::string& nodelist) {
  // The first entry ends at the first comma outside brackets.
  size_t end = 0;
  int depth = 0;
  for (; end < nodelist.size(); ++end) {
    if (nodelist[end] == '[') ++depth;
    if (nodelist[end] == ']') --depth;
    if (nodelist[end] == ',' && depth == 0) break;
  }
  const std::string first = nodelist.substr(0, end);
  const size_t open = first.find('[');
  if (open == std::string::npos) return first;
  // "node[03-05,9]": the prefix and the first number of the range list, zero padding kept.
  const std::string prefix = first.substr(0, open);
  size_t stop = open + 1;
  while (stop < first.size() && first[stop] != '-' && first[stop] != ',' && first[stop] != ']') {
    ++stop;
  }
  return prefix + first.substr(open + 1, stop - open - 1);
}

LaunchEnv read_launch_env(const EnvLookup& env) {
  LaunchEnv out;
  if (env("WORLD_SIZE")) {
    out.launcher = "torchrun";
    out.world_size = int_var(env, "WORLD_SIZE", 1);
    out.rank = int_var(env, "RANK", 0);
    out.local_rank = int_var(env, "LOCAL_RANK", out.rank);
    out.agent_store = env("TORCHELASTIC_USE_AGENT_STORE").value_or("") == "True";
    out.restart_count = int_var(env, "TORCHELASTIC_RESTART_COUNT", 0);
    if (const auto addr = env("MASTER_ADDR")) {
      out.master_addr = *addr;
    } else if (out.world_size > 1) {
      throw ConfigError("environment variable MASTER_ADDR: required when WORLD_SIZE > 1");
    }
  } else if (env("SLURM_NTASKS")) {
    out.launcher = "slurm";
    out.world_size = int_var(env, "SLURM_NTASKS", 1);
    out.rank = int_var(env, "SLURM_PROCID", 0);
    out.local_rank = int_var(env, "SLURM_LOCALID", 0);
    if (const auto addr = env("MASTER_ADDR")) {
      out.master_addr = *addr;
    } else if (const auto nodes = env("SLURM_JOB_NODELIST")) {
      out.master_addr = first_slurm_host(*nodes);
    } else if (out.world_size > 1) {
      throw ConfigError(
          "environment variables MASTER_ADDR and SLURM_JOB_NODELIST: one is required when "
          "SLURM_NTASKS > 1");
    }
  }
  out.master_port = int_var(env, "MASTER_PORT", out.master_port);
  if (out.world_size < 1) {
    throw ConfigError("world size " + std::to_string(out.world_size) + ": expected at least 1");
  }
  if (out.rank < 0 || out.rank >= out.world_size) {
    throw ConfigError("rank " + std::to_string(out.rank) + " is outside [0, " +
                      std::to_string(out.world_size) + ")");
  }
  if (out.master_port < 1 || out.master_port > 65535) {
    throw ConfigError("environment variable MASTER_PORT=" + std::to_string(out.master_port) +
                      ": expected a port in 1..65535");
  }
  return out;
}

int free_local_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw Error("cannot open a socket to find a free port");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  ::close(fd);
  if (!ok) throw Error("cannot bind a local socket to find a free port");
  return ntohs(addr.sin_port);
}

}  // namespace hcp::distributed
