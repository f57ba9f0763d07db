// Atomic writes: a throwing writer leaves no file (and no temporary) behind and keeps the old one.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <ostream>
#include <stdexcept>

#include "hcp/core/atomic_file.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
using hcp::test::TempDir;

namespace {
size_t count_entries(const fs::path& dir) {
  return static_cast<size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}
}  // namespace

TEST_CASE("an atomic write creates the file with the full contents", "[atomic]") {
  TempDir dir;
  const fs::path target = dir.path() / "sub" / "a.txt";  // parent folders are created
  hcp::write_file_atomic(target, std::string("hello\n"));
  CHECK(hcp::test::read_text(target) == "hello\n");
  hcp::write_file_atomic(target, std::string("replaced\n"));
  CHECK(hcp::test::read_text(target) == "replaced\n");
  CHECK(count_entries(target.parent_path()) == 1);  // no temporary left
}

TEST_CASE("a writer that throws leaves no file behind", "[atomic]") {
  TempDir dir;
  const fs::path target = dir.path() / "result.csv";
  CHECK_THROWS_AS(hcp::write_file_atomic(target,
                                         [](std::ostream& out) {
                                           out << "half a row,";
                                           throw std::runtime_error("writer failed");
                                         }),
                  std::runtime_error);
  CHECK_FALSE(fs::exists(target));
  CHECK(count_entries(dir.path()) == 0);
}

TEST_CASE("a failed rewrite keeps the previous file intact", "[atomic]") {
  TempDir dir;
  const fs::path target = dir.path() / "model.ckpt";
  hcp::write_file_atomic(target, std::string("good"));
  CHECK_THROWS(hcp::write_path_atomic(target, [](const fs::path& temporary) {
    std::ofstream(temporary) << "partial";
    throw std::runtime_error("crash while saving");
  }));
  CHECK(hcp::test::read_text(target) == "good");
  CHECK(count_entries(dir.path()) == 1);
}

TEST_CASE("path writers get a temporary in the same folder with the same extension", "[atomic]") {
  TempDir dir;
  const fs::path target = dir.path() / "data.h5";
  fs::path seen;
  hcp::write_path_atomic(target, [&](const fs::path& temporary) {
    seen = temporary;
    std::ofstream(temporary) << "x";
  });
  CHECK(seen.parent_path() == target.parent_path());
  CHECK(seen.extension() == ".h5");
  CHECK(seen != target);
  CHECK(fs::exists(target));
  CHECK_FALSE(fs::exists(seen));
  // A path writer that forgets to write is an error, not an empty artifact.
  CHECK_THROWS_WITH(hcp::write_path_atomic(dir.path() / "none.h5", [](const fs::path&) {}),
                    Catch::Contains("produced no file"));
  CHECK_FALSE(fs::exists(dir.path() / "none.h5"));
}

TEST_CASE("the temporaries of a killed writer are removed, a running one's kept",
          "[core][atomic]") {
  hcp::test::TempDir dir;
  const std::string me = std::to_string(::getpid());
  const auto dead = dir.write("run/checkpoints/.step_00000040.tmp-99999999-3.ckpt", "partial");
  const auto mine = dir.write("run/.teacher.tmp-" + me + "-1.ckpt", "in progress");
  const auto plain = dir.write("run/notes.tmp-99999999-1.txt", "not ours: no leading dot");
  const auto named = dir.write("run/.hidden.tmp-x-1.ckpt", "no pid");
  CHECK(hcp::remove_stale_temporaries(dir.path() / "run") == 1);
  CHECK_FALSE(fs::exists(dead));
  CHECK(fs::exists(mine));
  CHECK(fs::exists(plain));
  CHECK(fs::exists(named));
  CHECK(hcp::remove_stale_temporaries(dir.path() / "absent") == 0);
}
