#include "hcp/core/device.h"

#include <torch/torch.h>

#include "hcp/core/error.h"

namespace hcp {

c10::Device resolve_device(const DeviceSpec& spec) {
  const bool have_cuda = torch::cuda::is_available();
  switch (spec.kind) {
    case DeviceSpec::Kind::Auto:
      return have_cuda ? c10::Device(c10::kCUDA, 0) : c10::Device(c10::kCPU);
    case DeviceSpec::Kind::Cpu:
      return c10::Device(c10::kCPU);
    case DeviceSpec::Kind::Cuda: {
      if (!have_cuda) {
        throw ConfigError("runtime.device: '" + spec.str() +
                          "' requested but CUDA is not available (this LibTorch build or machine "
                          "has no GPU); use runtime.device=cpu or auto");
      }
      const int count = static_cast<int>(torch::cuda::device_count());
      const int index = spec.index < 0 ? 0 : spec.index;
      if (index >= count) {
        throw ConfigError("runtime.device: '" + spec.str() + "' requested but only " +
                          std::to_string(count) + " CUDA device(s) exist");
      }
      return c10::Device(c10::kCUDA, static_cast<c10::DeviceIndex>(index));
    }
  }
  return c10::Device(c10::kCPU);
}

}  // namespace hcp
