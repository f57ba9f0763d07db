#include "hcp/distributed/process_group.h"

#include <ATen/ATen.h>

#include <cstring>
#include <exception>
#include <map>
#include <utility>

#include "hcp/core/error.h"

#ifdef HCP_WITH_GLOO
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

namespace hcp::distributed {

bool gloo_available() {
#ifdef HCP_WITH_GLOO
  return true;
#else
  return false;
#endif
}

#ifdef HCP_WITH_GLOO
struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};
#else
struct ProcessGroup::Impl {};
#endif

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
  if (!env.distributed()) {
    return std::shared_ptr<ProcessGroup>(new ProcessGroup(env, settings, nullptr));
  }
#ifdef HCP_WITH_GLOO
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
    auto gloo = c10d::ProcessGroupGloo::Options::create(settings.timeout);
    gloo->devices.push_back(gloo_device(env));
    gloo->threads = 2;
    impl->group =
        c10::make_intrusive<c10d::ProcessGroupGloo>(store, env.rank, env.world_size, gloo);
  });
  return std::shared_ptr<ProcessGroup>(new ProcessGroup(env, settings, std::move(impl)));
#else
  throw Error("this hcp was built without c10d's Gloo backend, so it cannot run " +
              std::to_string(env.world_size) +
              " ranks (install libgloo-dev, e.g. with scripts/setup.sh, and rebuild)");
#endif
}

// Runs `reduce` on each bucket flattened, then copies the result back into its tensors.
template <class F>
void ProcessGroup::for_each_bucket(const std::vector<at::Tensor>& tensors, const char* what,
                                   F&& reduce) {
  for (const auto& bucket : buckets(tensors, settings_.bucket_bytes)) {
    std::vector<at::Tensor> flat{flatten(bucket)};
    collective(env_, what, [&] { reduce(flat); });
    unflatten(flat[0], bucket);
  }
}

void ProcessGroup::average(const std::vector<at::Tensor>& tensors) {
  if (!impl_) return;
#ifdef HCP_WITH_GLOO
  for_each_bucket(tensors, "all-reduce", [&](std::vector<at::Tensor>& flat) {
    c10d::AllreduceOptions options;
    options.reduceOp = c10d::ReduceOp::SUM;
    impl_->group->allreduce(flat, options)->wait(settings_.timeout);
    flat[0].div_(static_cast<double>(env_.world_size));
  });
#endif
}

void ProcessGroup::broadcast(const std::vector<at::Tensor>& tensors) {
  if (!impl_) return;
#ifdef HCP_WITH_GLOO
  for_each_bucket(tensors, "broadcast", [&](std::vector<at::Tensor>& flat) {
    c10d::BroadcastOptions options;
    options.rootRank = 0;
    impl_->group->broadcast(flat, options)->wait(settings_.timeout);
  });
#endif
}

std::string ProcessGroup::broadcast_string(const std::string& text) {
  if (!impl_) return text;
  at::Tensor size = at::full({1}, static_cast<std::int64_t>(text.size()), at::kLong);
  broadcast({size});
  at::Tensor bytes = at::zeros({size.item<std::int64_t>()}, at::kByte);
  if (is_main() && !text.empty()) std::memcpy(bytes.data_ptr(), text.data(), text.size());
  if (bytes.numel() > 0) broadcast({bytes});
  return std::string(static_cast<const char*>(bytes.data_ptr()),
                     static_cast<std::size_t>(bytes.numel()));
}

std::vector<std::int64_t> ProcessGroup::all_gather(std::int64_t value) {
  if (!impl_) return {value};
#ifdef HCP_WITH_GLOO
  std::vector<at::Tensor> input{at::full({1}, value, at::kLong)};
  std::vector<std::vector<at::Tensor>> output(1);
  for (int r = 0; r < env_.world_size; ++r) output[0].push_back(at::zeros({1}, at::kLong));
  collective(env_, "all-gather",
             [&] { impl_->group->allgather(output, input)->wait(settings_.timeout); });
  std::vector<std::int64_t> out;
  for (const auto& t : output[0]) out.push_back(t.item<std::int64_t>());
  return out;
#else
  return {value};
#endif
}

void ProcessGroup::barrier() {
  if (!impl_) return;
#ifdef HCP_WITH_GLOO
  collective(env_, "barrier", [&] { impl_->group->barrier()->wait(settings_.timeout); });
#endif
}

std::int64_t fingerprint(const std::vector<at::Tensor>& tensors) {
  std::uint64_t hash = 1469598103934665603ull;
  for (const at::Tensor& t : tensors) {
    if (!t.defined()) continue;
    const at::Tensor cpu = t.detach().to(at::kCPU).contiguous();
    const auto* bytes = static_cast<const unsigned char*>(cpu.data_ptr());
    const std::size_t n = static_cast<std::size_t>(cpu.numel()) * cpu.element_size();
    for (std::size_t i = 0; i < n; ++i) {
      hash ^= bytes[i];
      hash *= 1099511628211ull;
    }
  }
  return static_cast<std::int64_t>(hash);
}

}  // namespace hcp::distributed
