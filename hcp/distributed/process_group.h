// The data-parallel process group of a training run: c10d's ProcessGroupGloo over a TCPStore
// (PyTorch's own engine, as torch.distributed uses it), set up from a LaunchEnv. With one
// process there is no group and every collective returns its input: the same code path.
// Collectives are bucketed (tensors flattened into buckets of GroupSettings::bucket_bytes), and
// each fails with one hcp::Error naming this rank when a peer dies or GroupSettings::timeout
// passes, so no rank hangs forever.
#pragma once

#include <ATen/core/Tensor.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hcp/distributed/launch_env.h"

namespace hcp::distributed {

/// Whether this build has c10d's Gloo backend (LibTorch built with it, libgloo-dev's headers).
bool gloo_available();

struct GroupSettings {
  std::chrono::milliseconds timeout{std::chrono::minutes(30)};  ///< runtime.dist_timeout_s
  std::size_t bucket_bytes = 25u << 20;  ///< as DistributedDataParallel's default 25 MiB

  /// The defaults with every wait bounded by `seconds` (runtime.dist_timeout_s).
  static GroupSettings with_timeout_s(double seconds) {
    GroupSettings s;
    s.timeout = std::chrono::milliseconds(static_cast<std::int64_t>(seconds * 1000));
    return s;
  }
};

class ProcessGroup {
 public:
  /// Connects to the other ranks of `env` (rank 0 serves the store unless torchrun's agent does).
  /// A single process (world size 1) connects to nothing.
  static std::shared_ptr<ProcessGroup> create(const LaunchEnv& env, const GroupSettings& settings);
  ~ProcessGroup();

  int rank() const { return env_.rank; }
  int world_size() const { return env_.world_size; }
  bool is_main() const { return env_.rank == 0; }
  const LaunchEnv& env() const { return env_; }

  /// Replaces each tensor by its mean over the ranks, in place (gradients, losses). Undefined
  /// tensors are skipped (every rank has the same ones undefined).
  void average(const std::vector<at::Tensor>& tensors);
  /// Copies rank 0's values into every rank's tensors, in place.
  void broadcast(const std::vector<at::Tensor>& tensors);
  /// Rank 0's `text` on every rank.
  std::string broadcast_string(const std::string& text);
  /// Every rank's `value`, in rank order.
  std::vector<std::int64_t> all_gather(std::int64_t value);
  void barrier();

 private:
  struct Impl;
  ProcessGroup(LaunchEnv env, GroupSettings settings, std::unique_ptr<Impl> impl);
  template <class F>
  void for_each_bucket(const std::vector<at::Tensor>& tensors, const char* what, F&& reduce);
  LaunchEnv env_;
  GroupSettings settings_;
  std::unique_ptr<Impl> impl_;  ///< null with one process
};

/// A 64-bit FNV-1a hash of the bytes of `tensors` (on the CPU): equal on every rank exactly when
/// their values are equal bit for bit (runtime.dist_verify compares it after every step).
std::int64_t fingerprint(const std::vector<at::Tensor>& tensors);

}  // namespace hcp::distributed
