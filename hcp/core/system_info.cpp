#include "hcp/core/system_info.h"

#include <dlfcn.h>
#include <link.h>
#include <torch/torch.h>
#include <torch/version.h>

#include <climits>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "hcp/core/runtime.h"
#include "hcp/core/version.h"

namespace hcp {
namespace {

// Every loaded shared object whose name mentions "blas", resolved through symlinks (Debian's
// libblas.so.3 is an alternatives link to either the reference BLAS or OpenBLAS).
std::vector<std::string> loaded_blas_libraries() {
  std::vector<std::string> found;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* data) {
        const std::string name = info->dlpi_name ? info->dlpi_name : "";
        if (name.find("blas") != std::string::npos) {
          char resolved[PATH_MAX];
          auto* out = static_cast<std::vector<std::string>*>(data);
          out->push_back(realpath(name.c_str(), resolved) ? std::string(resolved) : name);
        }
        return 0;
      },
      &found);
  return found;
}

std::string cpu_model_name() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      return line.substr(line.find(':') + 2);
    }
  }
  return "unknown";
}

}  // namespace

SystemInfo system_info() {
  SystemInfo info;
  info.hcp_version = HCP_VERSION;
  info.torch_version = TORCH_VERSION;
  info.cuda_available = torch::cuda::is_available();
  info.cuda_devices = info.cuda_available ? static_cast<int>(torch::cuda::device_count()) : 0;
  info.threads = worker_threads();
  info.cores = available_cores();
  info.cpu = cpu_model_name();

  using ConfigFn = char* (*)();
  if (auto* config = reinterpret_cast<ConfigFn>(dlsym(RTLD_DEFAULT, "openblas_get_config"))) {
    info.blas = std::string("OpenBLAS (") + config() + ")";
  }
  const std::vector<std::string> libraries = loaded_blas_libraries();
  for (const auto& path : libraries) {
    const bool reference = path.find("/blas/") != std::string::npos;  // Debian's netlib BLAS
    if (reference && info.blas.empty()) {
      info.blas = "reference BLAS (" + path + ")";
      info.reference_blas = true;
    }
  }
  if (info.blas.empty()) {
    info.blas = libraries.empty() ? "none loaded (LibTorch's own kernels)" : libraries.front();
  }
  return info;
}

}  // namespace hcp
