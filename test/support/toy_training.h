// Training a tiny teacher on the two-mode toy task (toy_dataset.h) through the library, for the
// distillation and CLI tests.
#pragma once

#include <filesystem>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/train/teacher_trainer.h"

namespace hcp::test {

/// The teacher inputs of `e` writing into the folder `run` (created).
inline train::TeacherTrainInputs toy_teacher_inputs(const experiment::Experiment& e,
                                                    const std::filesystem::path& run) {
  train::TeacherTrainInputs in;
  in.dataset = e.settings.dataset;
  in.policy = e.settings.policy;
  in.train = e.settings.train;
  in.seed = e.settings.runtime.seed;
  in.run = RunDir{run};
  std::filesystem::create_directories(run);
  in.config_yaml = e.resolved_yaml();
  return in;
}

/// Trains the teacher of `e` into the folder `run` (created) and returns run/teacher.ckpt.
inline std::filesystem::path train_toy_teacher(const experiment::Experiment& e,
                                               const std::filesystem::path& run) {
  train::train_teacher(toy_teacher_inputs(e, run));
  return run / "teacher.ckpt";
}

}  // namespace hcp::test
