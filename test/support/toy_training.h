// Training a tiny teacher on the two-mode toy task (toy_dataset.h) through the library, for the
// distillation and CLI tests.
#pragma once

#include <filesystem>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/train/teacher_trainer.h"

namespace hcp::test {

/// Trains the teacher of `e` into the folder `run` (created) and returns run/teacher.ckpt.
inline std::filesystem::path train_toy_teacher(const experiment::Experiment& e,
                                               const std::filesystem::path& run) {
  std::filesystem::create_directories(run);
  train::TeacherTrainInputs inputs;
  inputs.dataset = e.settings.dataset;
  inputs.policy = e.settings.policy;
  inputs.train = e.settings.train;
  inputs.seed = e.settings.runtime.seed;
  inputs.run = RunDir{run};
  inputs.config_yaml = e.resolved_yaml();
  train::train_teacher(inputs);
  return run / "teacher.ckpt";
}

}  // namespace hcp::test
