#include "hcp/distributed/process_group.h"

#include <ATen/ATen.h>
#include <spdlog/spdlog.h>
#include <torch/cuda.h>

#include <cstring>
#include <exception>
#include <map>
#include <utility>

#include "hcp/core/digest.h"
#include "hcp/core/error.h"

#if defined(HCP_WITH_GLOO) || defined(HCP_WITH_NCCL)
#define HCP_WITH_C10D 1
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif
#ifdef HCP_WITH_GLOO
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#endif
#ifdef HCP_WITH_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

namespace hcp::distributed {

bool gloo_available() {
#ifdef HCP_WITH_GLOO
  return true;
#else
  return false;
#endif
}

bool nccl_available() {
#ifdef HCP_WITH_NCCL
  return true;
#else
  return false;
#endif
}

Backend choose_backend(const std::string& setting, bool device_is_cuda) {
  if (setting == "auto") return device_is_cuda && nccl_available() ? Backend::nccl : Backend::gloo;
  if (setting == "gloo") return Backend::gloo;
  if (setting == "nccl") {
    if (!nccl_available()) {
      throw ConfigError(
          "runtime.dist_backend: nccl needs an hcp built against a CUDA LibTorch with NCCL "
          "(this one has " +
          std::string(gloo_available() ? "Gloo only" : "no c10d backend") + ")");
    }
    if (!device_is_cuda) {
      throw ConfigError(
          "runtime.dist_backend: nccl runs on CUDA devices; runtime.device is the CPU");
    }
    return Backend::nccl;
  }
  throw ConfigError("runtime.dist_backend: '" + setting + "' is not auto, gloo or nccl");
}

GroupSettings group_settings(const RuntimeSettings& runtime, c10::Device device) {
  GroupSettings s = GroupSettings::with_timeout_s(runtime.dist_timeout_s);
  s.backend = choose_backend(runtime.dist_backend, device.is_cuda());
  s.cuda_device = device.is_cuda() && device.has_index() ? device.index() : 0;
  s.group_of_one = runtime.dist_group_of_one;
  return s;
}

c10::Device rank_device(c10::Device device, const DeviceSpec& spec, const LaunchEnv& env,
                        int cuda_devices) {
  if (!device.is_cuda() || spec.index >= 0 || !env.distributed() || cuda_devices < 1) return device;
  return c10::Device(c10::kCUDA, static_cast<c10::DeviceIndex>(env.local_rank % cuda_devices));
}

// The backend a group runs on: one of the two is set.
struct ProcessGroup::Impl {
#ifdef HCP_WITH_GLOO
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
#endif
#ifdef HCP_WITH_NCCL
  c10::intrusive_ptr<c10d::ProcessGroupNCCL> nccl;
#endif
  c10::Device device{c10::kCPU};  ///< where the collectives' own tensors are made
};

namespace {

std::string where(const LaunchEnv& env) {
  return "rank " + std::to_string(env.rank) + " of " + std::to_string(env.world_size) + " (" +
         env.master_addr + ":" + std::to_string(env.master_port) + ")";
}

// Runs a collective; a peer's death or a timeout becomes one hcp::Error line.
template <class F>
void collective(const LaunchEnv& env, const char* what, F&& run) {
  try {
    run();
  } catch (const std::exception& e) {
    std::string reason = e.what();
    const size_t newline = reason.find('\n');
    if (newline != std::string::npos) reason.resize(newline);
    throw Error("distributed " + std::string(what) + " failed on " + where(env) +
                ": another rank died or did not answer in time (" + reason + ")");
  }
}

// Groups the defined tensors into buckets of one dtype and at most `bytes` each.
std::vector<std::vector<at::Tensor>> buckets(const std::vector<at::Tensor>& tensors,
                                             std::size_t bytes) {
  std::map<c10::ScalarType, std::vector<std::vector<at::Tensor>>> by_type;
  std::map<c10::ScalarType, std::size_t> filled;
  for (const at::Tensor& t : tensors) {
    if (!t.defined()) continue;
    auto& list = by_type[t.scalar_type()];
    std::size_t& used = filled[t.scalar_type()];
    const std::size_t size = static_cast<std::size_t>(t.numel()) * t.element_size();
    if (list.empty() || (used > 0 && used + size > bytes)) {
      list.emplace_back();
      used = 0;
    }
    list.back().push_back(t);
    used += size;
  }
  std::vector<std::vector<at::Tensor>> out;
  for (auto& [type, list] : by_type) {
    for (auto& bucket : list) out.push_back(std::move(bucket));
  }
  return out;
}

// One bucket as one flat tensor, and back into its tensors (in place).
at::Tensor flatten(const std::vector<at::Tensor>& bucket) {
  std::vector<at::Tensor> parts;
  for (const auto& t : bucket) parts.push_back(t.detach().reshape({-1}));
  return at::cat(parts);
}

void unflatten(const at::Tensor& flat, const std::vector<at::Tensor>& bucket) {
  at::NoGradGuard no_grad;
  std::int64_t offset = 0;
  for (const auto& t : bucket) {
    t.detach().copy_(flat.narrow(0, offset, t.numel()).view(t.sizes()));
    offset += t.numel();
  }
}

#ifdef HCP_WITH_GLOO
// The network device this rank talks through, as torch.distributed picks it: the interface of
// GLOO_SOCKET_IFNAME when set; loopback for a single-machine job on 127.0.0.1 / localhost; else
// the address this machine's hostname resolves to.
std::shared_ptr<::gloo::transport::Device> gloo_device(const LaunchEnv& env) {
  if (const auto name = process_env("GLOO_SOCKET_IFNAME")) {
    return c10d::ProcessGroupGloo::createDeviceForInterface(*name);
  }
  if (env.master_addr == "127.0.0.1" || env.master_addr == "localhost") {
    return c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1");
  }
  return c10d::ProcessGroupGloo::createDefaultDevice();
}
#endif

}  // namespace

ProcessGroup::ProcessGroup(LaunchEnv env, GroupSettings settings, std::unique_ptr<Impl> impl)
    : env_(std::move(env)), settings_(settings), impl_(std::move(impl)) {}

ProcessGroup::~ProcessGroup() = default;

std::shared_ptr<ProcessGroup> ProcessGroup::create(const LaunchEnv& env,
                                                   const GroupSettings& settings) {
  if (!env.distributed() && !settings.group_of_one) {
    return std::shared_ptr<ProcessGroup>(new ProcessGroup(env, settings, nullptr));
  }
  const bool nccl = settings.backend == Backend::nccl;
  if (nccl ? !nccl_available() : !gloo_available()) {
    throw Error(std::string("this hcp was built without c10d's ") + (nccl ? "NCCL" : "Gloo") +
                " backend, so it cannot run " + std::to_string(env.world_size) +
                " rank(s) over it" +
                (nccl ? " (build against a CUDA LibTorch with NCCL, docs/distributed.md)"
                      : " (it needs libgloo-dev, which scripts/setup.sh installs, and "
                        "HCP_GLOO=ON, the default; then rebuild)"));
  }
#ifdef HCP_WITH_C10D
  auto impl = std::make_unique<Impl>();
  collective(env, "setup", [&] {
    c10d::TCPStoreOptions options;
    options.port = static_cast<std::uint16_t>(env.master_port);
    options.isServer = env.rank == 0 && !env.agent_store;
    options.numWorkers = static_cast<std::size_t>(env.world_size);
    options.waitWorkers = false;  // the group's own rendezvous below waits, with the timeout
    options.timeout = settings.timeout;
    auto tcp = c10::make_intrusive<c10d::TCPStore>(env.master_addr, options);
    // torch.distributed's key prefix under torchrun's agent store.
    auto store = c10::make_intrusive<c10d::PrefixStore>(
        "/worker/attempt_" + std::to_string(env.restart_count) + "/hcp", tcp);
#ifdef HCP_WITH_NCCL
    if (nccl) {
      auto options_nccl = c10d::ProcessGroupNCCL::Options::create();
      options_nccl->timeout = settings.timeout;
      impl->device = c10::Device(c10::kCUDA, static_cast<c10::DeviceIndex>(settings.cuda_device));
      impl->nccl = c10::make_intrusive<c10d::ProcessGroupNCCL>(store, env.rank, env.world_size,
                                                               options_nccl);
      return;
    }
#endif
#ifdef HCP_WITH_GLOO
    auto gloo = c10d::ProcessGroupGloo::Options::create(settings.timeout);
    gloo->devices.push_back(gloo_device(env));
    gloo->threads = 2;
    impl->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(store, env.rank, env.world_size, gloo);
#endif
  });
  return std::shared_ptr<ProcessGroup>(new ProcessGroup(env, settings, std::move(impl)));
#else
  throw Error("this hcp was built without c10d");
#endif
}

// Calls f(group) with the group's backend, ProcessGroupGloo or ProcessGroupNCCL: the same
// collectives, on c10d's interface.
template <class F>
void ProcessGroup::on_backend(F&& f) {
#ifdef HCP_WITH_NCCL
  if (impl_->nccl) return f(*impl_->nccl);
#endif
#ifdef HCP_WITH_GLOO
  if (impl_->gloo) return f(*impl_->gloo);
#endif
  (void)f;
  throw Error("a process group without a backend");
}

// Runs `reduce` on each bucket flattened, then copies the result back into its tensors.
template <class F>
void ProcessGroup::for_each_bucket(const std::vector<at::Tensor>& tensors, const char* what,
                                   F&& reduce) {
  for (const auto& bucket : buckets(tensors, settings_.bucket_bytes)) {
    std::vector<at::Tensor> flat{flatten(bucket)};
    collective(env_, what, [&] { on_backend([&](auto& group) { reduce(group, flat); }); });
    unflatten(flat[0], bucket);
  }
}

void ProcessGroup::average(const std::vector<at::Tensor>& tensors) {
  if (!impl_) return;
#ifdef HCP_WITH_C10D
  for_each_bucket(tensors, "all-reduce", [&](auto& group, std::vector<at::Tensor>& flat) {
    c10d::AllreduceOptions options;
    options.reduceOp = c10d::ReduceOp::SUM;
    group.allreduce(flat, options)->wait(settings_.timeout);
    flat[0].div_(static_cast<double>(env_.world_size));
  });
#else
  (void)tensors;
#endif
}

void ProcessGroup::broadcast(const std::vector<at::Tensor>& tensors) {
  if (!impl_) return;
#ifdef HCP_WITH_C10D
  for_each_bucket(tensors, "broadcast", [&](auto& group, std::vector<at::Tensor>& flat) {
    c10d::BroadcastOptions options;
    options.rootRank = 0;
    group.broadcast(flat, options)->wait(settings_.timeout);
  });
#else
  (void)tensors;
#endif
}

std::string ProcessGroup::broadcast_string(const std::string& text) {
  if (!impl_) return text;
  // Made on the group's device (NCCL broadcasts CUDA tensors only), read back on the CPU.
  at::Tensor size =
      at::full({1}, static_cast<std::int64_t>(text.size()), at::kLong).to(impl_->device);
  broadcast({size});
  at::Tensor bytes = at::zeros({size.item<std::int64_t>()}, at::kByte);
  if (is_main() && !text.empty()) std::memcpy(bytes.data_ptr(), text.data(), text.size());
  if (bytes.numel() > 0) {
    at::Tensor on_device = bytes.to(impl_->device);
    broadcast({on_device});
    bytes = on_device.cpu();
  }
  return std::string(static_cast<const char*>(bytes.data_ptr()),
                     static_cast<std::size_t>(bytes.numel()));
}

std::vector<std::int64_t> ProcessGroup::all_gather(std::int64_t value) {
  if (!impl_) return {value};
#ifdef HCP_WITH_C10D
  const auto on_device = at::TensorOptions().dtype(at::kLong).device(impl_->device);
  std::vector<at::Tensor> input{at::full({1}, value, on_device)};
  std::vector<std::vector<at::Tensor>> output(1);
  for (int r = 0; r < env_.world_size; ++r) output[0].push_back(at::zeros({1}, on_device));
  collective(env_, "all-gather", [&] {
    on_backend([&](auto& group) { group.allgather(output, input)->wait(settings_.timeout); });
  });
  std::vector<std::int64_t> out;
  for (const auto& t : output[0]) out.push_back(t.item<std::int64_t>());
  return out;
#else
  return {value};
#endif
}

void ProcessGroup::barrier() {
  if (!impl_) return;
#ifdef HCP_WITH_C10D
  collective(env_, "barrier",
             [&] { on_backend([&](auto& group) { group.barrier()->wait(settings_.timeout); }); });
#endif
}

RankJoin join_ranks(const RuntimeSettings& runtime, c10::Device device, LaunchEnv env) {
  RankJoin join{
      rank_device(device, runtime.device, env, static_cast<int>(torch::cuda::device_count())),
      nullptr};
  if (!env.distributed() && !runtime.dist_group_of_one) return join;
  if (!env.distributed() && env.launcher == "none") env.master_port = free_local_port();
  spdlog::info("rank {} of {} ({}, {}): joining the others at {}:{}", env.rank, env.world_size,
               env.launcher, runtime.dist_backend, env.master_addr, env.master_port);
  join.group = ProcessGroup::create(env, group_settings(runtime, join.device));
  return join;
}

std::int64_t fingerprint(const std::vector<at::Tensor>& tensors) {
  Digest digest;
  for (const at::Tensor& t : tensors) {
    if (!t.defined()) continue;
    const at::Tensor cpu = t.detach().to(at::kCPU).contiguous();
    digest.add_bytes(cpu.data_ptr(), static_cast<std::size_t>(cpu.numel()) * cpu.element_size());
  }
  return static_cast<std::int64_t>(digest.value());
}

}  // namespace hcp::distributed
