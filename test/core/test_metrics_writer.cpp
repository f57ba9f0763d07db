// metrics.csv: columns in first-seen order, late columns added, NaN kept visible.
#include <catch2/catch.hpp>

#include <cmath>

#include "hcp/core/metrics_writer.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"

TEST_CASE("metrics rows are written as CSV with a growing header", "[metrics]") {
  hcp::test::TempDir dir;
  const auto path = dir.path() / "metrics.csv";
  hcp::MetricsWriter metrics(path);
  metrics.append({{"step", 0}, {"loss", 0.5}});
  CHECK(hcp::test::read_text(path) == "step,loss\n0,0.5\n");
  metrics.append({{"step", 100}, {"loss", 0.25}, {"val_loss", 0.3}});
  metrics.append({{"step", 200}, {"loss", std::nan("")}});
  CHECK(hcp::test::read_text(path) ==
        "step,loss,val_loss\n0,0.5,\n100,0.25,0.3\n200,nan,\n");
  CHECK(metrics.rows() == 3);
}
