// FileLock (hcp run's experiment and stage locks): one holder at a time, the refused caller
// learns the holder's pid, and releasing (or the holder's death, see test_cli_run) frees it.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <string>

#include "hcp/core/file_lock.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"

TEST_CASE("a file lock has one holder, names it, and is free again once released", "[core][lock]") {
  hcp::test::TempDir dir;
  const auto path = dir.path() / "nested" / "run.lock";  // the folder is created
  const std::string me = std::to_string(::getpid());
  std::optional<hcp::FileLock> first = hcp::FileLock::try_acquire(path);
  REQUIRE(first.has_value());
  CHECK(hcp::test::read_text(path) == me + "\n");

  std::string holder;  // flock: a second open file description conflicts, even in one process
  CHECK_FALSE(hcp::FileLock::try_acquire(path, &holder).has_value());
  CHECK(holder == me);

  hcp::FileLock moved = std::move(*first);  // moving keeps the lock
  first.reset();
  CHECK_FALSE(hcp::FileLock::try_acquire(path).has_value());
  { hcp::FileLock released = std::move(moved); }
  CHECK(hcp::FileLock::try_acquire(path).has_value());
  CHECK(hcp::FileLock::acquire(path).path() == path);  // free: no wait
}

TEST_CASE("a lock file that cannot be created is one clear error", "[core][lock]") {
  hcp::test::TempDir dir;
  dir.write("file", "x");
  CHECK_THROWS_WITH(hcp::FileLock::try_acquire(dir.path() / "file" / "run.lock"),
                    Catch::StartsWith("cannot open the lock file " +
                                      (dir.path() / "file" / "run.lock").string() + ": "));
}
