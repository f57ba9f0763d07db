#include "hcp/experiment/training_inputs.h"

#include <optional>

#include "hcp/data/dataset_file.h"

namespace hcp::experiment {

policy::PolicyShape experiment_policy_shape(const ExperimentSettings& s) {
  std::optional<data::DatasetLayout> layout;
  const bool complete = !s.policy.shape_meta.obs.empty() && s.policy.shape_meta.action_dim != 0;
  if (!complete && !s.dataset.path.empty()) {
    layout = data::DatasetFile::open(s.dataset.path).layout();
  }
  return policy::resolve_policy_shape(s.policy.shape_meta, layout ? &*layout : nullptr,
                                      s.dataset.obs_keys);
}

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
