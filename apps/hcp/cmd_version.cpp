// hcp version: project and LibTorch versions, CUDA, the BLAS in use, threads, the CPU.
#include <iostream>

#include "command.h"
#include "hcp/core/runtime.h"
#include "hcp/core/system_info.h"
#include "hcp/models/cpu_isa.h"

namespace hcp::cli {

void add_version_command(CLI::App& root, Commands& commands) {
  CLI::App* app = root.add_subcommand("version", "Print versions, CUDA, BLAS and threads");
  commands.push_back({app, [] {
                        const int library_default = system_info().threads;
                        RuntimeSettings runtime;  // threads: auto, as every command applies it
                        runtime.device.kind = DeviceSpec::Kind::Cpu;
                        const Runtime applied = apply_runtime(runtime);
                        const SystemInfo info = system_info();
                        std::cout << "hcp " << info.hcp_version << "\n"
                                  << "LibTorch " << info.torch_version << "\n"
                                  << "CUDA: "
                                  << (info.cuda_available
                                          ? "available, " + std::to_string(info.cuda_devices) +
                                                " device(s)"
                                          : std::string("not available"))
                                  << "\n"
                                  << "BLAS: " << info.blas << "\n"
                                  << "threads: " << info.threads
                                  << " (runtime.threads: auto = " << info.cores
                                  << " available cores; LibTorch default here " << library_default
                                  << ")\n"
                                  << "CPU: " << info.cpu << "; hcp's kernels for "
                                  << models::cpu_isa_name(models::cpu_isa()) << "\n"
                                  << "CPU flags: " << applied.numerics.cpu_flags << "\n"
                                  << "numerics: " << applied.numerics.describe()
                                  << "; runtime.numerics: portable would run ATen avx2, OpenBLAS "
                                     "Haswell, hcp avx2 (docs/reproducibility.md)\n";
                        if (info.reference_blas) {
                          std::cout << "warning: the reference BLAS is ~7x slower; install "
                                       "libopenblas0-openmp (scripts/setup.sh does)\n";
                        }
                        return 0;
                      }});
}

}  // namespace hcp::cli
