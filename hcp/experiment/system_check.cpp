#include "hcp/experiment/system_check.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "hcp/core/progress.h"

namespace hcp {

SystemCheckResult run_system_check(const SystemCheckSettings& settings, c10::Device device,
                                   MetricsWriter& metrics) {
  torch::NoGradGuard no_grad;
  const auto options = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  const torch::Tensor a = torch::randn({settings.size, settings.size}, options);
  const torch::Tensor b = torch::randn({settings.size, settings.size}, options);
  const auto synchronize = [&] {
    if (device.is_cuda()) torch::cuda::synchronize();
  };
  for (int i = 0; i < 3; ++i) torch::mm(a, b);
  synchronize();

  std::vector<double> times_ms;
  ProgressReporter progress("system check", settings.iterations);
  for (int i = 0; i < settings.iterations; ++i) {
    const auto start = std::chrono::steady_clock::now();
    torch::Tensor c = torch::mm(a, b);
    synchronize();
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    times_ms.push_back(ms);
    metrics.append({{"step", static_cast<double>(i)}, {"matmul_ms", ms}});
    progress.update(i + 1, {{"matmul_ms", ms}});
  }
  progress.finish();

  std::nth_element(times_ms.begin(), times_ms.begin() + times_ms.size() / 2, times_ms.end());
  SystemCheckResult result;
  result.median_ms = times_ms[times_ms.size() / 2];
  const double n = settings.size;
  result.gflops = 2.0 * n * n * n / (result.median_ms * 1e6);
  return result;
}

}  // namespace hcp
