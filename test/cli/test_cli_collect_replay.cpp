// `hcp collect pusht` and `hcp replay` as a user runs them (issue 20's bad-input classes): a
// small Push-T collection that replays to success, then each kind of bad input, which is one
// line, the right exit code (2 for a bad request, 1 for a bad file) and no file written.
#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
using namespace hcp::test;

TEST_CASE("hcp collect pusht writes demonstrations that hcp replay reproduces",
          "[cli][collect][replay]") {
  hcp::test::TempDir dir;
  const auto collected = run_hcp("collect pusht --episodes 2 --seed 1 --out p.h5", dir.path());
  INFO(collected.err);
  REQUIRE(collected.exit_code == 0);
  CHECK_THAT(collected.out, Catch::Contains("collected 2 demonstrations -> p.h5"));
  CHECK_THAT(collected.out, Catch::Contains("modes: 2 of 2"));
  REQUIRE(fs::is_regular_file(dir.path() / "p.h5"));

  const auto replayed = run_hcp("replay p.h5", dir.path());
  INFO(replayed.err);
  REQUIRE(replayed.exit_code == 0);
  CHECK_THAT(replayed.out, Catch::Contains("success 2 of 2 (100.0%)"));
  CHECK_THAT(replayed.out, Catch::Contains("mode as recorded: 2 of 2"));

  SECTION("bad requests exit 2 and write nothing") {
    struct Bad {
      std::string args, fragment;
    };
    for (const Bad& b :
         {Bad{"collect pushy --episodes 2 --out q.h5", "env.type: unknown env 'pushy'"},
          Bad{"collect pusht pusht.obs=depth --episodes 2 --out q.h5",
              "env.pusht.obs: expected one of state, keypoints, image, all, got 'depth'"},
          Bad{"collect pusht --mode 7 --episodes 2 --out q.h5",
              "collect mode: expected balanced, random or a mode 0..1, got '7'"},
          Bad{"replay p.h5 pusht.nokey=1", "unknown key 'env.pusht.nokey'"},
          // A section the override makes is blamed on the command line, not on the file.
          Bad{"replay p.h5 pusht.physics.dt=abc",
              "command line 'env.pusht.physics.dt=abc': unknown key 'env.pusht.physics'"}}) {
      INFO(b.args);
      const auto r = run_hcp(b.args, dir.path());
      CHECK(r.exit_code == 2);
      check_one_line_error(r, b.fragment);
    }
    CHECK_FALSE(fs::exists(dir.path() / "q.h5"));
  }
  SECTION("bad files exit 1") {
    dir.write("cut.h5", hcp::test::read_text(dir.path() / "p.h5").substr(0, 3000));
    dir.write("junk.h5", "not hdf5\n");
    struct Bad {
      std::string args, fragment;
    };
    for (const Bad& b :
         {Bad{"replay nope.h5", "nope.h5: no such file"},
          Bad{"replay cut.h5", "cut.h5: damaged or unreadable HDF5 file"},
          Bad{"replay junk.h5", "junk.h5: not an HDF5 file"},
          Bad{"collect pusht --episodes 1 --out /proc/x.h5", "/proc/x.h5: cannot create"}}) {
      INFO(b.args);
      const auto r = run_hcp(b.args, dir.path());
      CHECK(r.exit_code == 1);
      check_one_line_error(r, b.fragment);
    }
  }
}
