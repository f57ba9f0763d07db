// Facts about this build and machine, for `hcp version` and the log header of every run.
#pragma once

#include <string>

namespace hcp {

struct SystemInfo {
  std::string hcp_version;    ///< project version
  std::string torch_version;  ///< LibTorch version compiled against
  bool cuda_available = false;
  int cuda_devices = 0;
  std::string blas;           ///< the BLAS library actually loaded, e.g. "OpenBLAS 0.3.21 ..."
  bool reference_blas = false;  ///< true when the slow reference BLAS is in use
  int threads = 1;            ///< LibTorch intra-op threads now in effect
  int cores = 1;              ///< cores available to this process
  std::string cpu;            ///< the CPU's model name (/proc/cpuinfo), or "unknown"
};

SystemInfo system_info();

}  // namespace hcp
