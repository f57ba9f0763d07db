#include "hcp/experiment/pipeline.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include "hcp/core/atomic_file.h"
#include "hcp/core/logging.h"
#include "hcp/core/metrics_writer.h"
#include "hcp/core/runtime.h"
#include "hcp/core/system_info.h"
#include "hcp/core/text.h"

namespace hcp {

PipelineResult run_pipeline(const Experiment& experiment) {
  const ExperimentSettings& settings = experiment.settings;
  const Runtime runtime = apply_runtime(settings.runtime);

  PipelineResult result;
  result.run = create_run_dir(settings.run, settings.name);
  std::string header = "# Resolved configuration of experiment '" + settings.name + "'\n# from " +
                       experiment.config.source();
  if (!experiment.overrides.empty()) header += " with " + join(experiment.overrides, " ");
  write_file_atomic(result.run.config(), header + "\n" + experiment.resolved_yaml());
  log_to_file(result.run.log());

  const SystemInfo info = system_info();
  spdlog::info("experiment '{}' -> {}", settings.name, result.run.path.string());
  spdlog::info("hcp {} | LibTorch {} | device {} | threads {} | seed {} | BLAS {}",
               info.hcp_version, info.torch_version, runtime.device.str(), runtime.threads,
               runtime.seed, info.blas);
  if (info.reference_blas) {
    spdlog::warn("the reference BLAS is in use (about 7x slower): install libopenblas0-openmp");
  }

  MetricsWriter metrics(result.run.metrics());
  spdlog::info("stage 1/1: system check");
  result.system_check = run_system_check(SystemCheckSettings{}, runtime.device, metrics);
  spdlog::info("system check: 256x256 float32 matmul {:.3f} ms median ({:.1f} GFLOP/s)",
               result.system_check.median_ms, result.system_check.gflops);
  spdlog::info(
      "`hcp run` does not chain stages yet (the experiment pipeline is issue 7): use `hcp import` "
      "and `hcp train` directly; the switch-time, student and evaluation stages come with issues "
      "5-9. This run checked the runtime and wrote {}",
      result.run.path.string());
  close_log_files();
  return result;
}

}  // namespace hcp
