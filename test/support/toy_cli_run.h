// A folder with the tiny two-mode experiment (toy.h5, toy.yaml: 20 teacher steps of batch 32,
// checkpoints at 10 and 20; 6 distillation steps of batch 16), for the tests that run
// `hcp train` / `hcp distill` several ways and compare the results.
#pragma once

#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/tiny_configs.h"
#include "test/support/toy_dataset.h"

namespace hcp::test {

struct ToyCliRun {
  TempDir dir;
  std::filesystem::path yaml;
  ToyCliRun() {
    write_two_mode_dataset(dir.path() / "toy.h5");
    yaml =
        dir.write("toy.yaml", tiny_teacher_yaml(dir.path() / "toy.h5") + "run: {root: '" +
                                  (dir.path() / "runs").string() +
                                  "'}\n"
                                  "distill: {steps: 6, batch_size: 16, log_every: 2, val_every: 3, "
                                  "val_batches: 1, checkpoint_every: 3, jump_times: [14, 19]}\n");
  }
  /// Runs hcp with `arguments` in the folder (it must succeed) and returns the run folder it
  /// printed last.
  std::filesystem::path run(const std::string& arguments) const {
    const auto r = run_hcp(arguments, dir.path());
    INFO(arguments << "\n" << r.err);
    REQUIRE(r.exit_code == 0);
    const std::string out = r.out.substr(0, r.out.find_last_not_of('\n') + 1);
    return out.substr(out.rfind('\n') == std::string::npos ? 0 : out.rfind('\n') + 1);
  }
};

}  // namespace hcp::test
