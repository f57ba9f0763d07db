// The trainers' inputs from an experiment: what `hcp train`, `hcp distill` and the pipeline's
// teacher and student stages hand the trainers (hcp/train). The caller adds the run folder, the
// teacher and any checkpoint to resume from.
#pragma once

#include <c10/core/Device.h>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/train/distill_trainer.h"
#include "hcp/train/teacher_trainer.h"

namespace hcp::experiment {

/// dataset, policy, train, the seed and the resolved config (stored in every checkpoint).
train::TeacherTrainInputs teacher_train_inputs(const Experiment& experiment, c10::Device device);

/// dataset, policy, sampler, distill, the seed and the resolved config.
train::DistillInputs distill_inputs(const Experiment& experiment, c10::Device device);

}  // namespace hcp::experiment
