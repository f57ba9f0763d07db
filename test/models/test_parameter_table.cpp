// Text tables of parameter counts (no torch needed).
#include <catch2/catch.hpp>

#include "hcp/models/parameter_table.h"

using hcp::models::format_parameter_table;
using hcp::models::with_thousands_separators;

TEST_CASE("thousands separators", "[parameter_table]") {
  CHECK(with_thousands_separators(0) == "0");
  CHECK(with_thousands_separators(999) == "999");
  CHECK(with_thousands_separators(1000) == "1,000");
  CHECK(with_thousands_separators(65783298) == "65,783,298");
  CHECK(with_thousands_separators(251511938) == "251,511,938");
  CHECK(with_thousands_separators(-1234567) == "-1,234,567");
}

TEST_CASE("parameter tables align names left and counts right", "[parameter_table]") {
  const std::string table =
      format_parameter_table({{"backbone", 11176512}, {"linear", 4160}, {"total", 11180672}});
  CHECK(table ==
        "component  parameters\n"
        "backbone   11,176,512\n"
        "linear          4,160\n"
        "total      11,180,672\n");
}
