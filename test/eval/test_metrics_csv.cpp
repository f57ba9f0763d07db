// Reading metrics.csv: a file written by hcp::MetricsWriter round-trips (late columns, empty
// cells, nan/inf), malformed files are rejected with the path and line number.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/core/metrics_writer.h"
#include "hcp/eval/metrics_csv.h"
#include "test/support/temp_dir.h"

using Catch::Matchers::Contains;

namespace {

/// The message of the hcp::Error that `f` throws, or a marker that it threw none.
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const hcp::Error& e) {
    return e.what();
  }
  return "<no hcp::Error thrown>";
}

}  // namespace

TEST_CASE("metrics_csv: round-trips a file written by MetricsWriter", "[metrics_csv]") {
  hcp::test::TempDir dir;
  const auto path = dir.path() / "metrics.csv";
  const double inf = std::numeric_limits<double>::infinity();
  {
    hcp::MetricsWriter writer(path);
    writer.append({{"step", 0}, {"loss", 0.5}});
    writer.append({{"step", 100}, {"loss", 0.123456789012}, {"val_loss", 0.3}});
    writer.append({{"step", 200}, {"loss", std::nan("")}});
    writer.append({{"step", 300}, {"val_loss", -inf}, {"lr", 1e-4}});
  }
  const hcp::eval::MetricsTable table = hcp::eval::read_metrics_csv(path);
  CHECK(table.columns == std::vector<std::string>{"step", "loss", "val_loss", "lr"});
  REQUIRE(table.rows.size() == 4);
  for (const auto& row : table.rows) CHECK(row.size() == 4);

  CHECK(table.column("step") == std::vector<double>{0, 100, 200, 300});
  const std::vector<double> loss = table.column("loss");
  CHECK(loss[0] == 0.5);
  CHECK(loss[1] == Approx(0.123456789012).epsilon(1e-9));  // written with 10 significant digits
  CHECK(std::isnan(loss[2]));                              // "nan"
  CHECK(std::isnan(loss[3]));                              // empty
  const std::vector<double> val = table.column("val_loss");
  CHECK(std::isnan(val[0]));  // the column did not exist yet: empty cell
  CHECK(val[1] == 0.3);
  CHECK(std::isnan(val[2]));
  CHECK(val[3] == -inf);
  CHECK(table.column("lr")[3] == 1e-4);
  CHECK(table.has("lr"));
  CHECK_FALSE(table.has("accuracy"));
}

TEST_CASE("metrics_csv: a missing column names the columns there are", "[metrics_csv]") {
  hcp::test::TempDir dir;
  const auto path = dir.write("metrics.csv", "step,loss\n0,1\n");
  const auto table = hcp::eval::read_metrics_csv(path);
  CHECK_THAT(error_of([&] { table.column("val_loss"); }),
             Contains("'val_loss'") && Contains("step, loss") && Contains(path.string()));
}

TEST_CASE("metrics_csv: tolerates CRLF, blank lines, short rows and inf", "[metrics_csv]") {
  hcp::test::TempDir dir;
  const auto path = dir.write("m.csv", "step,loss,acc\r\n\r\n1,inf,\r\n2\r\n\n3, 0.25 ,1\r\n");
  const auto table = hcp::eval::read_metrics_csv(path);
  CHECK(table.columns == std::vector<std::string>{"step", "loss", "acc"});
  REQUIRE(table.rows.size() == 3);
  CHECK(table.rows[0][1] == std::numeric_limits<double>::infinity());
  CHECK(std::isnan(table.rows[0][2]));
  CHECK(std::isnan(table.rows[1][1]));  // a short row is padded
  CHECK(table.rows[2][1] == 0.25);
}

TEST_CASE("metrics_csv: a header-only file has columns and no rows", "[metrics_csv]") {
  hcp::test::TempDir dir;
  const auto table = hcp::eval::read_metrics_csv(dir.write("m.csv", "step,loss\n"));
  CHECK(table.columns.size() == 2);
  CHECK(table.rows.empty());
  CHECK(table.column("loss").empty());
}

TEST_CASE("metrics_csv: rejects missing files and malformed lines", "[metrics_csv]") {
  hcp::test::TempDir dir;
  const auto missing = dir.path() / "nope.csv";
  CHECK_THAT(error_of([&] { hcp::eval::read_metrics_csv(missing); }),
             Contains(missing.string() + ": "));
  CHECK_THAT(error_of([&] { hcp::eval::read_metrics_csv(dir.path()); }),
             Contains(dir.path().string() + ": "));  // a folder
  CHECK_THAT(error_of([&] { hcp::eval::read_metrics_csv(dir.write("empty.csv", "")); }),
             Contains("no header"));

  // Line 4 has one cell more than the header.
  const auto wide = dir.write("wide.csv", "step,loss\n0,1\n1,2\n2,3,4\n");
  CHECK_THAT(error_of([&] { hcp::eval::read_metrics_csv(wide); }),
             Contains(wide.string() + ": line 4:") && Contains("3 cells") && Contains("2 columns"));

  const auto text = dir.write("text.csv", "step,loss\n0,1\n1,fast\n");
  CHECK_THAT(error_of([&] { hcp::eval::read_metrics_csv(text); }),
             Contains(text.string() + ": line 3:") && Contains("'loss'") && Contains("'fast'"));
}
