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
  train::train_teacher(train::TeacherTrainInputs{e.settings.dataset, e.settings.policy, e.settings.train,
                                                 c10::kCPU, e.settings.runtime.seed, RunDir{run},
                                                 e.resolved_yaml(), {}, {}});
  return run / "teacher.ckpt";
}

}  // namespace hcp::test
