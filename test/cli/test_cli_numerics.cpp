// runtime.numerics: portable as a user meets it (docs/reproducibility.md): the whole pipeline of
// experiments/numerics_pin.yaml (collect, teacher, switch time, student, two evaluations) gives
// the pinned digest of its weights, episodes and results.csv on this CPU, with 1 thread and with
// 2; the run's config, log and report say which numerics ran on which CPU; bad values fail in
// one line.
//
// The pin was made on an AMD EPYC (Zen 4, AVX-512) on 2026-12-21. A deliberate change of the
// numerics (a kernel's summation order, the pipeline's sizes, a seed) changes it: update
// kPinnedDigest in the same commit and give the reason in its message.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "hcp/core/numerics.h"
#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

constexpr const char* kPinnedDigest = "5c29eed9ffba568a";

std::string pin_experiment() {
  return (fs::path(HCP_SOURCE_DIR) / "experiments" / "numerics_pin.yaml").string();
}

}  // namespace

TEST_CASE("portable numerics: the tiny pipeline gives the pinned digest on 1 and 2 threads",
          "[cli][numerics]") {
  TempDir dir;
  const std::string flags = hcp::cpu_simd_flags();
  if (!hcp::missing_portable_flags(flags).empty()) {
    // Without AVX2 or FMA portable numerics refuses to run, in one line naming the flag.
    const auto r = run_hcp("run '" + pin_experiment() + "'", dir.path());
    CHECK(r.exit_code == 2);
    check_one_line_error(r,
                         "runtime.numerics: portable needs a CPU with AVX2 and FMA; this one "
                         "lacks " +
                             hcp::missing_portable_flags(flags));
    return;
  }
  for (const char* threads : {"1", "2"}) {
    const std::string root = std::string("t") + threads;
    const auto r =
        run_hcp("run '" + pin_experiment() + "' runtime.threads=" + threads + " run.root=" + root,
                dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    const fs::path folder = dir.path() / root / "numerics_pin";
    const auto digest = nlohmann::json::parse(read_text(folder / "digest.json"));
    INFO("threads " << threads << ": digest " << digest["pipeline"].get<std::string>()
                    << ", pinned " << kPinnedDigest << "; CPU " << digest["cpu"].get<std::string>()
                    << " (" << digest["cpu_flags"].get<std::string>() << "), numerics "
                    << digest["numerics_detail"].get<std::string>() << "\n"
                    << digest.dump(2));
    CHECK(digest["pipeline"] == kPinnedDigest);
    CHECK(digest["numerics"] == "portable");
    CHECK(digest["weights"].size() == 2);   // the teacher and the student
    CHECK(digest["episodes"].size() == 2);  // the two evaluations
    CHECK_THAT(r.err,
               Catch::Contains(std::string("digest ") + digest["pipeline"].get<std::string>()));
    // Where the run says which numerics it ran and on which CPU.
    CHECK_THAT(read_text(folder / "config.yaml"),
               Catch::Contains("numerics: portable") &&
                   Catch::Contains("# numerics portable (ATen avx2, OpenBLAS ") &&
                   Catch::Contains(flags));
    CHECK_THAT(read_text(folder / "report.md"),
               Catch::Contains("numerics portable (ATen avx2") && Catch::Contains(flags));
    CHECK_THAT(read_text(folder / "log.txt"), Catch::Contains("numerics portable"));
  }
}

TEST_CASE("portable numerics: bad values fail in one line before anything runs",
          "[cli][numerics]") {
  TempDir dir;
  SECTION("an unknown mode") {
    const auto r = run_hcp("run '" + pin_experiment() + "' runtime.numerics=fast", dir.path());
    CHECK(r.exit_code == 2);
    check_one_line_error(r, "runtime.numerics");
    CHECK_THAT(r.err, Catch::Contains("native") && Catch::Contains("portable"));
  }
  SECTION("a method that asks for other numerics than its experiment") {
    dir.write("e.yaml", read_text(pin_experiment()) +
                            "  - {name: native row, set: {runtime: {numerics: native}}}\n");
    const auto r = run_hcp("run e.yaml --dry-run", dir.path());
    CHECK(r.exit_code == 2);
    check_one_line_error(r, "method 'native row': runtime.numerics is one per run");
  }
  CHECK_FALSE(fs::exists(dir.path() / "runs"));
}
