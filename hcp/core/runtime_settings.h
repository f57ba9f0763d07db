// The `runtime:` section shared by every command: device, threads, seed.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "hcp/core/settings_io.h"

namespace hcp {

/// `auto | cpu | cuda | cuda:N`. auto picks CUDA when it is available, else the CPU.
struct DeviceSpec {
  enum class Kind { Auto, Cpu, Cuda };
  Kind kind = Kind::Auto;
  int index = -1;  ///< CUDA device index; -1 = the current device

  /// Parses the text form; std::nullopt when it is not one of the forms above.
  static std::optional<DeviceSpec> parse(const std::string& text);
  std::string str() const;
};

/// `auto | N`: intra-op threads for LibTorch and OpenBLAS. 0 means auto (all cores).
struct ThreadCount {
  int value = 0;
  std::string str() const { return value == 0 ? "auto" : std::to_string(value); }
};

struct RuntimeSettings {
  DeviceSpec device;       ///< where tensors and models live
  ThreadCount threads;     ///< intra-op threads; LibTorch would otherwise start with 1 here
  std::uint64_t seed = 0;  ///< root seed: seeds torch, every component's RNG derives from it
  /// Pass observations with NaN or Inf values to the policy's networks instead of refusing them
  /// (the actions then come out NaN). Off: predict_action names the key and the index.
  bool allow_nonfinite_obs = false;
  /// `native | portable` (numerics.h, docs/reproducibility.md): native takes this CPU's fastest
  /// kernels; portable pins every choice that changes floats between x86-64 CPUs with AVX2 and
  /// FMA, so a seed gives the same weights and table on any of them.
  std::string numerics = "native";
  /// On a CUDA device, the policy replays its sampler loop as one captured CUDA graph per batch
  /// size (hcp/policy/cuda_graph_sampler.h); the same actions for a seed. Ignored on the CPU.
  bool cuda_graph = false;
  /// Data-parallel training (docs/distributed.md): seconds a rank waits for the others in one
  /// collective (or the start) before it stops with an error naming itself.
  double dist_timeout_s = 1800;
  /// Data-parallel training: the c10d backend, auto | gloo | nccl (auto: NCCL on a CUDA device
  /// where the build has it, else Gloo).
  std::string dist_backend = "auto";
  /// Data-parallel training: form the process group for a single process too, so that its
  /// collectives run over one rank (times their cost, e.g. 1 GPU against 1 GPU + NCCL).
  bool dist_group_of_one = false;
  /// Data-parallel training: after every step the ranks compare a hash of their parameters, and
  /// stop at the first step where they differ (costs one small all-gather per step).
  bool dist_verify = false;
};

template <class V>
void visit_fields(V& v, RuntimeSettings& s) {
  v.field("device", s.device);
  v.field("threads", s.threads);
  v.field("seed", s.seed);
  v.field("allow_nonfinite_obs", s.allow_nonfinite_obs);
  v.field("numerics", s.numerics, Rule().one_of({"native", "portable"}));
  v.field("cuda_graph", s.cuda_graph);
  v.field("dist_timeout_s", s.dist_timeout_s);
  v.field("dist_backend", s.dist_backend, Rule().one_of({"auto", "gloo", "nccl"}));
  v.field("dist_group_of_one", s.dist_group_of_one);
  v.field("dist_verify", s.dist_verify);
}

template <>
struct Codec<DeviceSpec> {
  static bool decode(const YAML::Node& node, DeviceSpec& out, std::string& expected) {
    expected = "auto, cpu, cuda or cuda:N";
    if (!node || !node.IsScalar()) return false;
    const auto parsed = DeviceSpec::parse(node.Scalar());
    if (!parsed) return false;
    out = *parsed;
    return true;
  }
  static YAML::Node encode(const DeviceSpec& value) { return YAML::Node(value.str()); }
};

template <>
struct Codec<ThreadCount> {
  static bool decode(const YAML::Node& node, ThreadCount& out, std::string& expected) {
    expected = "auto or an integer >= 1";
    if (!node || !node.IsScalar()) return false;
    if (node.Scalar() == "auto") {
      out.value = 0;
      return true;
    }
    std::int64_t n = 0;
    if (!detail::decode_int64(node, n) || n < 1 || n > 1024) return false;
    out.value = static_cast<int>(n);
    return true;
  }
  static YAML::Node encode(const ThreadCount& value) { return YAML::Node(value.str()); }
};

}  // namespace hcp
