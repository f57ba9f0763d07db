#include "hcp/train/policy_loader.h"

#include <yaml-cpp/yaml.h>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_io.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/train/distill_settings.h"

namespace hcp::train {
namespace {

struct DistillSection {
  DistillSettings distill;
};

template <class V>
void visit_fields(V& v, DistillSection& s) {
  v.section("distill", s.distill);
}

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

policy::DiffusionPolicySettings policy_settings_of(const Checkpoint& checkpoint) {
  YAML::Node stored;
  try {
    stored = YAML::Load(checkpoint.info().config_yaml);
  } catch (const YAML::Exception&) {
    throw Error(checkpoint.path().string() + ": the stored config is not valid YAML");
  }
  YAML::Node root(YAML::NodeType::Map);
  if (stored.IsMap() && stored["policy"]) root["policy"] = stored["policy"];
  const Config config(root, {}, checkpoint.path().string() + " (stored config)");
  return parse_settings<policy::PolicySection>(config).policy;
}

std::vector<std::int64_t> untrained_jump_times(const Checkpoint& checkpoint,
                                               const std::vector<std::int64_t>& times) {
  DistillSettings d;
  try {
    const YAML::Node stored = YAML::Load(checkpoint.info().config_yaml);
    if (!stored.IsMap() || !stored["distill"]) return {};
    YAML::Node root(YAML::NodeType::Map);
    root["distill"] = stored["distill"];
    d = parse_settings<DistillSection>(Config(root, {}, checkpoint.path().string())).distill;
  } catch (const std::exception&) {
    return {};  // a config of another version: nothing to compare with
  }
  if (d.t_sampling == TimeSampling::uniform || d.jump_times.empty()) return {};
  const std::int64_t above = d.targets == DistillTargets::trajectories ? 0 : d.window_half_width;
  std::vector<std::int64_t> out;
  for (const std::int64_t t : times) {
    bool trained = false;
    for (const std::int64_t c : d.jump_times) {
      trained = trained || (t >= c - d.window_half_width && t <= c + above);
    }
    if (!trained) out.push_back(t);
  }
  return out;
}

policy::DiffusionModel load_teacher_model(Checkpoint& checkpoint, const policy::PolicyShape& shape,
                                          const policy::DiffusionPolicySettings& settings) {
  const std::string& file = checkpoint.path().string();
  if (checkpoint.info().kind != "teacher") {
    throw Error(file + ": a " + checkpoint.info().kind +
                " checkpoint, not a teacher (hcp train writes those)");
  }
  const std::string shape_json = policy::policy_shape_json(shape);
  if (checkpoint.info().shape_json != shape_json) {
    throw Error(file + ": the teacher was trained on observations/actions " +
                checkpoint.info().shape_json + " but this config and dataset give " + shape_json);
  }
  policy::DiffusionModel teacher(shape, settings);
  if (checkpoint.has_ema()) {
    checkpoint.load_ema(*teacher);
  } else {
    checkpoint.load_model(*teacher);
  }
  freeze(*teacher);
  return teacher;
}

LoadedModels load_models(const PolicyCheckpoints& paths, c10::Device device,
                         const policy::DiffusionPolicySettings* architecture) {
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
    const policy::PolicyShape shape =
        policy::policy_shape_from_json(student_file.info().shape_json);
    policy::ConsistencyModel student(shape, out.models.policy);
    if (student_file.has_ema()) {
      student_file.load_ema(*student);
    } else {
      student_file.load_model(*student);
    }
    freeze(*student);
    policy::DiffusionModel teacher(shape, out.models.policy);
    student_file.load_module("teacher", *teacher);
    freeze(*teacher);
    if (!paths.teacher.empty()) {
      Checkpoint teacher_file = Checkpoint::open(paths.teacher);
      const policy::DiffusionModel given =
          load_teacher_model(teacher_file, shape, out.models.policy);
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
    const policy::PolicyShape shape =
        policy::policy_shape_from_json(teacher_file.info().shape_json);
    out.models.teacher = load_teacher_model(teacher_file, shape, out.models.policy);
    out.normalizer = teacher_file.normalizer();
  }
  out.models.device = device;
  out.models.teacher->to(device);
  if (out.models.student) out.models.student->to(device);
  return out;
}

std::unique_ptr<policy::HybridPolicy> load_policy(
    const PolicyCheckpoints& checkpoints, const policy::SamplerSettings& sampler,
    c10::Device device, const policy::DiffusionPolicySettings* architecture) {
  if (policy::sampler_registry().needs_student(sampler.type) && checkpoints.student.empty()) {
    throw ConfigError("sampler.type: '" + sampler.type +
                      "' needs a consistency student: give a student checkpoint (hcp distill)");
  }
  LoadedModels loaded = load_models(checkpoints, device, architecture);
  return std::make_unique<policy::HybridPolicy>(std::move(loaded.models),
                                                std::move(loaded.normalizer), sampler);
}

}  // namespace hcp::train
