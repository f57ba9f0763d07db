// The trainers' inputs from an experiment: what `hcp train`, `hcp distill` and the pipeline's
// teacher and student stages hand the trainers (hcp/train). The caller adds the run folder, the
// teacher and any checkpoint to resume from.
#pragma once

#include <c10/core/Device.h>

#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/train/distill_trainer.h"
#include "hcp/train/teacher_trainer.h"

namespace hcp::experiment {

/// The shape the policy is built for: policy.shape_meta when it names the observations and the
/// action dimension, else completed from dataset.path's layout (the file is opened only then).
policy::PolicyShape experiment_policy_shape(const ExperimentSettings& s);

/// dataset, policy, train, the seed and the resolved config (stored in every checkpoint).
train::TeacherTrainInputs teacher_train_inputs(const Experiment& experiment, c10::Device device);

/// dataset, policy, sampler, distill, the seed and the resolved config.
train::DistillInputs distill_inputs(const Experiment& experiment, c10::Device device);

}  // namespace hcp::experiment
