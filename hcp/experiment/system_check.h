// The one stage `hcp run` has before the pipeline stages land (issues 3-9): it times a float32
// matrix product on the configured device and thread count, which shows at a glance whether
// OpenBLAS and the thread setting are in effect (the reference BLAS is ~7x slower).
#pragma once

#include <c10/core/Device.h>

#include "hcp/core/metrics_writer.h"

namespace hcp {

struct SystemCheckSettings {
  int size = 256;        ///< square matrix side
  int iterations = 20;   ///< timed products (after 3 warm-up ones)
};

struct SystemCheckResult {
  double median_ms = 0.0;  ///< median time of one product
  double gflops = 0.0;     ///< 2 n^3 / median time
};

/// Runs the check, appending {step, matmul_ms} rows to `metrics` and showing progress.
SystemCheckResult run_system_check(const SystemCheckSettings& settings, c10::Device device,
                                   MetricsWriter& metrics);

}  // namespace hcp
