// deploy_policy POLICY.pt [--steps N] [--seed S] [--threads T] [--warmup W] [--cuda]
//
// A robot-side program that runs a policy exported by `hcp export`. It links LibTorch and, for an
// archive of kind hcp_ops (the default of `hcp export`), libhcp_ops.so: hcp's kernels registered
// as TorchScript operators, the library's only content (no other hcp code). Built without it
// (CMakeLists.txt), it runs `hcp export --kernels aten` archives, and for an hcp_ops archive it
// says which library is missing. It loads the TorchScript archive, keeps the history of the last To
// observations, and at every control step calls
//     predict_action(obs: Dict[str, Tensor], noise: Optional[Tensor]) -> Tensor [B, Ta, Da]
// then prints the action chunk and the latency of the call. Replace read_sensors() with your
// robot's observations (the keys and shapes come from the archive's obs_shapes()), and send the
// chunk's Ta actions to the controller before the next call, as Diffusion Policy executes them.
//
// --seed S draws the noise on the CPU exactly as hcp does (noise_draws tensors of [B, T, Da] from
// a generator seeded S), so the result is reproducible and equals `hcp`'s eager policy for the
// same seed; without it the module draws its own noise. TorchScript's profiling executor
// specializes the graph during the first calls (here the first two took ~10x longer), so W calls
// (default 2) run before the control loop, on the first observation, with the module's own noise.
#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>
#include <torch/script.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace {

using Observation = std::map<std::string, at::Tensor>;  // one time step, per key [per-step shape]

// Stand-in for the robot's sensors: step k of a deterministic signal, 0.1 * (k + 1) in every
// entry (images 0.5: float in [0, 1]). `shapes` are the per-step shapes of the archive's keys.
Observation read_sensors(const std::map<std::string, std::vector<int64_t>>& shapes,
                         const std::vector<std::string>& image_keys, int64_t k) {
  Observation obs;
  for (const auto& [key, shape] : shapes) {
    const bool image = std::find(image_keys.begin(), image_keys.end(), key) != image_keys.end();
    obs[key] = torch::full(shape, image ? 0.5 : 0.1 * static_cast<double>(k + 1));
  }
  return obs;
}

// The history [1, To, ...] per key, oldest first, as the policy takes it.
c10::Dict<std::string, at::Tensor> batch_of(const std::deque<Observation>& history) {
  c10::Dict<std::string, at::Tensor> obs;
  for (const auto& item : history.front()) {
    std::vector<at::Tensor> steps;
    for (const Observation& o : history) steps.push_back(o.at(item.first));
    obs.insert(item.first, torch::stack(steps).unsqueeze(0));
  }
  return obs;
}

int usage() {
  std::fprintf(stderr,
               "usage: deploy_policy POLICY.pt [--steps N] [--seed S] [--threads T] [--warmup W] [--cuda]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string path = argv[1];
  int steps = 3, threads = 1, warmup = 2;
  long long seed = -1;
  bool cuda = false;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--steps" && i + 1 < argc) steps = std::atoi(argv[++i]);
    else if (a == "--seed" && i + 1 < argc) seed = std::atoll(argv[++i]);
    else if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (a == "--warmup" && i + 1 < argc) warmup = std::atoi(argv[++i]);
    else if (a == "--cuda") cuda = true;
    else return usage();
  }
  at::set_num_threads(threads);
  const c10::Device device = cuda ? c10::Device(c10::kCUDA) : c10::Device(c10::kCPU);

  torch::jit::Module policy;
  std::unordered_map<std::string, std::string> extra{{"metadata.json", ""}};
  try {
    policy = torch::jit::load(path, device, extra);
  } catch (const std::exception& e) {
    if (std::string(e.what()).find("hcp::") != std::string::npos) {  // Unknown builtin op: hcp::...
      std::fprintf(stderr,
                   "deploy_policy: %s is an hcp_ops archive and libhcp_ops.so is not linked: "
                   "configure with -DHCP_OPS_LIBRARY=/path/to/libhcp_ops.so, or export it with "
                   "`hcp export --kernels aten`\n",
                   path.c_str());
      return 1;
    }
    std::fprintf(stderr, "deploy_policy: cannot load %s: %s\n", path.c_str(), e.what());
    return 1;
  }
  policy.eval();
  torch::NoGradGuard no_grad;  // inference only

  // What the archive wants: per key [To, ...], To, Ta, Da and the noise layout.
  std::map<std::string, std::vector<int64_t>> shapes;
  for (const auto& item : policy.run_method("obs_shapes").toGenericDict()) {
    std::vector<int64_t> dims = item.value().toIntVector();
    shapes[item.key().toStringRef()] = std::vector<int64_t>(dims.begin() + 1, dims.end());
  }
  std::vector<std::string> image_keys;
  for (const auto& key : policy.attr("image_keys").toListRef()) image_keys.push_back(key.toStringRef());
  const int64_t to = policy.attr("n_obs_steps").toInt();
  const int64_t ta = policy.attr("n_action_steps").toInt();
  const int64_t horizon = policy.attr("horizon").toInt();
  const int64_t da = policy.attr("action_dim").toInt();
  const int64_t draws = policy.attr("noise_draws").toInt();
  std::printf("loaded %s: sampler %s, NFE %lld, To %lld, Ta %lld, Da %lld, metadata %zu bytes\n",
              path.c_str(), policy.attr("sampler_type").toStringRef().c_str(),
              static_cast<long long>(policy.attr("nfe").toInt()), static_cast<long long>(to),
              static_cast<long long>(ta), static_cast<long long>(da), extra["metadata.json"].size());

  auto milliseconds_since = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  // The noise of one call: drawn as hcp draws it with --seed, else None (the module draws it).
  auto noise_from = [&](at::Generator& g) -> c10::IValue {
    if (seed < 0) return c10::IValue();
    std::vector<at::Tensor> n;
    for (int64_t i = 0; i < draws; ++i) n.push_back(torch::randn({1, horizon, da}, g));
    return torch::stack(n);
  };
  {  // warm-up before the control loop, with the loop's kind of noise argument: the executor
     // specializes the graph on the first calls (and again when the arguments' types change)
    at::Generator scratch = at::detail::createCPUGenerator(0);
    const std::deque<Observation> first(static_cast<size_t>(to), read_sensors(shapes, image_keys, 0));
    std::printf("warm-up:");
    for (int i = 0; i < warmup; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      try {
        policy.get_method("predict_action")({batch_of(first), noise_from(scratch)});
      } catch (const std::exception& e) {
        std::fprintf(stderr, "deploy_policy: predict_action failed: %s\n", e.what());
        return 1;
      }
      std::printf(" %.1f ms", milliseconds_since(t0));
    }
    std::printf("\n");
  }

  at::Generator generator = at::detail::createCPUGenerator(seed >= 0 ? static_cast<uint64_t>(seed) : 0);
  std::deque<Observation> history;
  for (int64_t k = 0; k < steps; ++k) {
    history.push_back(read_sensors(shapes, image_keys, k));
    while (static_cast<int64_t>(history.size()) < to) history.push_front(history.front());  // pad at start
    while (static_cast<int64_t>(history.size()) > to) history.pop_front();

    const c10::IValue noise = noise_from(generator);
    const auto t0 = std::chrono::steady_clock::now();
    at::Tensor action;
    try {
      action = policy.get_method("predict_action")({batch_of(history), noise}).toTensor().cpu();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "deploy_policy: predict_action failed: %s\n", e.what());
      return 1;
    }
    const double ms = milliseconds_since(t0);
    std::printf("step %lld: action chunk [1, %lld, %lld] in %.2f ms\n", static_cast<long long>(k),
                static_cast<long long>(action.size(1)), static_cast<long long>(action.size(2)), ms);
    for (int64_t i = 0; i < action.size(1); ++i) {
      std::printf("  a[%lld] =", static_cast<long long>(i));
      for (int64_t j = 0; j < action.size(2); ++j) std::printf(" %.9g", action[0][i][j].item<double>());
      std::printf("\n");
    }
  }
  return 0;
}
