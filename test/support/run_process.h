// Runs a command line and captures its exit code, stdout and stderr (for CLI tests).
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test/support/temp_dir.h"

namespace hcp::test {

struct ProcessResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs `command` through /bin/sh in folder `cwd`.
inline ProcessResult run_process(const std::string& command, const std::filesystem::path& cwd) {
  TempDir capture;
  const auto out = capture.path() / "out";
  const auto err = capture.path() / "err";
  const std::string line = "cd '" + cwd.string() + "' && " + command + " >'" + out.string() +
                           "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(line.c_str());
  ProcessResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = read_text(out);
  result.err = read_text(err);
  return result;
}

/// Runs the hcp binary with `arguments` (already shell-quoted as needed).
inline ProcessResult run_hcp(const std::string& arguments, const std::filesystem::path& cwd) {
  return run_process(std::string("'") + HCP_CLI_PATH + "' " + arguments, cwd);
}

}  // namespace hcp::test
