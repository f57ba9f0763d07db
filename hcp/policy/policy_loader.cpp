#include "hcp/policy/policy_loader.h"

#include <yaml-cpp/yaml.h>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/policy/obs_preprocess.h"

namespace hcp::policy {
namespace {

void freeze(torch::nn::Module& module) {
  module.eval();
  for (auto& p : module.parameters()) p.set_requires_grad(false);
}

bool same_weights(const torch::nn::Module& a, const torch::nn::Module& b) {
  const auto pa = a.named_parameters(true);
  const auto pb = b.named_parameters(true);
  if (pa.size() != pb.size()) return false;
  for (const auto& p : pa) {
    const torch::Tensor* q = pb.find(p.key());
    if (!q || !q->sizes().equals(p.value().sizes()) || !torch::equal(p.value().cpu(), q->cpu())) {
      return false;
    }
  }
  return true;
}

}  // namespace

DiffusionPolicySettings policy_settings_of(const Checkpoint& checkpoint) {
  YAML::Node stored;
  try {
    stored = YAML::Load(checkpoint.info().config_yaml);
  } catch (const YAML::Exception&) {
    throw Error(checkpoint.path().string() + ": the stored config is not valid YAML");
  }
  if (!stored.IsMap()) stored = YAML::Node(YAML::NodeType::Map);
  const Config config(stored, {}, checkpoint.path().string() + " (stored config)");
  return parse_section<DiffusionPolicySettings>(config, "policy");
}

DiffusionModel load_teacher_model(Checkpoint& checkpoint, const PolicyShape& shape,
                                  const DiffusionPolicySettings& settings) {
  const std::string& file = checkpoint.path().string();
  if (checkpoint.info().kind != "teacher") {
    throw Error(file + ": a " + checkpoint.info().kind +
                " checkpoint, not a teacher (hcp train writes those)");
  }
  const std::string shape_json = policy_shape_json(shape);
  if (checkpoint.info().shape_json != shape_json) {
    throw Error(file + ": the teacher was trained on observations/actions " +
                checkpoint.info().shape_json + " but this config and dataset give " + shape_json);
  }
  DiffusionModel teacher(shape, settings);
  if (checkpoint.has_ema()) {
    checkpoint.load_ema(*teacher);
  } else {
    checkpoint.load_model(*teacher);
  }
  freeze(*teacher);
  return teacher;
}

LoadedModels load_models(const PolicyCheckpoints& paths, c10::Device device,
                         const DiffusionPolicySettings* architecture) {
  if (paths.teacher.empty() && paths.student.empty()) {
    throw UsageError("a policy needs a teacher checkpoint, a student checkpoint, or both");
  }
  LoadedModels out;
  if (!paths.student.empty()) {
    Checkpoint student_file = Checkpoint::open(paths.student);
    if (student_file.info().kind != "student") {
      throw Error(paths.student.string() + ": a " + student_file.info().kind +
                  " checkpoint, not a student (hcp distill writes those)");
    }
    out.models.policy = architecture ? *architecture : policy_settings_of(student_file);
    const PolicyShape shape = policy_shape_from_json(student_file.info().shape_json);
    ConsistencyModel student(shape, out.models.policy);
    if (student_file.has_ema()) {
      student_file.load_ema(*student);
    } else {
      student_file.load_model(*student);
    }
    freeze(*student);
    DiffusionModel teacher(shape, out.models.policy);
    student_file.load_module("teacher", *teacher);
    freeze(*teacher);
    if (!paths.teacher.empty()) {
      Checkpoint teacher_file = Checkpoint::open(paths.teacher);
      const DiffusionModel given = load_teacher_model(teacher_file, shape, out.models.policy);
      if (!same_weights(*given, *teacher)) {
        throw Error(paths.student.string() + " was distilled from another teacher than " +
                    paths.teacher.string() + " (their weights differ); give only the student");
      }
    }
    out.models.teacher = teacher;
    out.models.student = student;
    out.normalizer = student_file.normalizer();
  } else {
    Checkpoint teacher_file = Checkpoint::open(paths.teacher);
    out.models.policy = architecture ? *architecture : policy_settings_of(teacher_file);
    const PolicyShape shape = policy_shape_from_json(teacher_file.info().shape_json);
    out.models.teacher = load_teacher_model(teacher_file, shape, out.models.policy);
    out.normalizer = teacher_file.normalizer();
  }
  out.models.device = device;
  out.models.teacher->to(device);
  if (out.models.student) out.models.student->to(device);
  return out;
}

std::unique_ptr<HybridPolicy> load_policy(const PolicyCheckpoints& checkpoints,
                                          const SamplerSettings& sampler, c10::Device device,
                                          const DiffusionPolicySettings* architecture) {
  check_student_given(sampler.type, !checkpoints.student.empty());
  LoadedModels loaded = load_models(checkpoints, device, architecture);
  return std::make_unique<HybridPolicy>(std::move(loaded.models), std::move(loaded.normalizer),
                                        sampler);
}

}  // namespace hcp::policy
