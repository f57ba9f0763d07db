// The data-parallel process group of a training run: c10d's ProcessGroupGloo, or ProcessGroupNCCL
// in a CUDA build whose LibTorch has it, over a TCPStore (PyTorch's own engine, as
// torch.distributed uses it), set up from a LaunchEnv. With one process there is no group and
// every collective returns its input: the same code path (GroupSettings::group_of_one forms one
// anyway, to time the collectives on one GPU).
// Collectives are bucketed (tensors flattened into buckets of GroupSettings::bucket_bytes), and
// each fails with one hcp::Error naming this rank when a peer dies or GroupSettings::timeout
// passes, so no rank hangs forever.
#pragma once

#include <ATen/core/Tensor.h>
#include <c10/core/Device.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hcp/core/runtime_settings.h"
#include "hcp/distributed/launch_env.h"

namespace hcp::distributed {

/// Whether this build has c10d's Gloo backend (LibTorch built with it, libgloo-dev's headers).
bool gloo_available();
/// Whether this build has c10d's NCCL backend (a CUDA LibTorch built with it, nccl.h found).
bool nccl_available();

/// The c10d backend of a group: Gloo (CPU tensors, and CUDA ones where Gloo was built with
/// CUDA), or NCCL (CUDA tensors, one GPU per rank).
enum class Backend { gloo, nccl };

/// runtime.dist_backend ("auto", "gloo" or "nccl") for training on `device_is_cuda`: auto is
/// NCCL on CUDA where this build has it, else Gloo. ConfigError "runtime.dist_backend: ..." for
/// a backend this build lacks, or NCCL with the CPU.
Backend choose_backend(const std::string& setting, bool device_is_cuda);

struct GroupSettings {
  std::chrono::milliseconds timeout{std::chrono::minutes(30)};  ///< runtime.dist_timeout_s
  std::size_t bucket_bytes = 25u << 20;  ///< as DistributedDataParallel's default 25 MiB
  Backend backend = Backend::gloo;
  /// NCCL: the CUDA device of this rank, where the collectives' tensors live.
  int cuda_device = 0;
  /// Form the group for a single process too (runtime.dist_group_of_one): its collectives then
  /// run over one rank, which times their cost on one GPU. Off: one process has no group.
  bool group_of_one = false;

  /// The defaults with every wait bounded by `seconds` (runtime.dist_timeout_s).
  static GroupSettings with_timeout_s(double seconds) {
    GroupSettings s;
    s.timeout = std::chrono::milliseconds(static_cast<std::int64_t>(seconds * 1000));
    return s;
  }
};

/// A training run's group settings from its runtime section: dist_timeout_s, dist_backend
/// (choose_backend, for `device`), dist_group_of_one; NCCL's GPU is `device`'s. ConfigError for
/// a backend this build or device cannot run.
GroupSettings group_settings(const RuntimeSettings& runtime, c10::Device device);

/// This rank's device: with several ranks, a CUDA device without an index given (runtime.device
/// cuda or auto) becomes cuda:(LOCAL_RANK mod `cuda_devices`), one GPU per rank as torchrun
/// jobs set it; otherwise `device` as resolved.
c10::Device rank_device(c10::Device device, const DeviceSpec& spec, const LaunchEnv& env,
                        int cuda_devices);

class ProcessGroup {
 public:
  /// Connects to the other ranks of `env` (rank 0 serves the store unless torchrun's agent does).
  /// A single process (world size 1) connects to nothing unless settings.group_of_one.
  static std::shared_ptr<ProcessGroup> create(const LaunchEnv& env, const GroupSettings& settings);
  ~ProcessGroup();

  /// Whether collectives run (several ranks, or group_of_one); false: each returns its input.
  bool active() const { return impl_ != nullptr; }
  Backend backend() const { return settings_.backend; }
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
  template <class F>
  void on_backend(F&& f);
  LaunchEnv env_;
  GroupSettings settings_;
  std::unique_ptr<Impl> impl_;  ///< null with one process
};

/// This rank of a training run: its device and its process group.
struct RankJoin {
  c10::Device device;
  std::shared_ptr<ProcessGroup> group;  ///< null: one process, no collectives
};

/// What every training entry point does first (hcp train / distill, a stage of hcp run --only):
/// this rank's device from `device` (rank_device), and the group of `env`'s ranks when there
/// are several, or with runtime.dist_group_of_one a group of this process alone (on a free
/// local port where no launcher gives one). Logs the join.
RankJoin join_ranks(const RuntimeSettings& runtime, c10::Device device, LaunchEnv env);

/// A 64-bit FNV-1a hash of the bytes of `tensors` (on the CPU): equal on every rank exactly when
/// their values are equal bit for bit (runtime.dist_verify compares it after every step).
std::int64_t fingerprint(const std::vector<at::Tensor>& tensors);

}  // namespace hcp::distributed
