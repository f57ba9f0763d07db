#include "hcp/experiment/training_inputs.h"

namespace hcp::experiment {

train::TeacherTrainInputs teacher_train_inputs(const Experiment& experiment, c10::Device device) {
  const ExperimentSettings& s = experiment.settings;
  train::TeacherTrainInputs in;
  in.dataset = s.dataset;
  in.policy = s.policy;
  in.train = s.train;
  in.device = device;
  in.seed = s.runtime.seed;
  in.config_yaml = experiment.resolved_yaml();
  return in;
}

train::DistillInputs distill_inputs(const Experiment& experiment, c10::Device device) {
  const ExperimentSettings& s = experiment.settings;
  train::DistillInputs in;
  in.dataset = s.dataset;
  in.policy = s.policy;
  in.sampler = s.sampler;
  in.distill = s.distill;
  in.device = device;
  in.seed = s.runtime.seed;
  in.config_yaml = experiment.resolved_yaml();
  return in;
}

}  // namespace hcp::experiment
