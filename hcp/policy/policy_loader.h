// Building policies from checkpoints, for rollouts, evaluation, benchmarks and distillation:
// the teacher from a teacher checkpoint (`hcp train`), the student (and the teacher it was
// distilled from) from a student checkpoint (`hcp distill`), and any sampler of the family on top.
//
//   auto policy = policy::load_policy({teacher_ckpt, student_ckpt}, experiment.sampler, device);
//   policy::PolicyOutput out = policy->predict_action(obs, generator);   // out.nfe
#pragma once

#include <c10/core/Device.h>

#include <filesystem>
#include <memory>

#include "hcp/data/normalizer.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::policy {

/// Which checkpoints a policy is built from; at least one is needed.
struct PolicyCheckpoints {
  std::filesystem::path teacher;  ///< a teacher checkpoint; optional when `student` is given
  std::filesystem::path student;  ///< a student checkpoint (holds its teacher); optional
};

/// The networks (eval mode, on `device`) and the normalizer of a pair of checkpoints.
struct LoadedModels {
  SamplerModels models;         ///< teacher always, student when a student checkpoint was given
  data::Normalizer normalizer;  ///< the teacher's (the student was distilled with it)
};

/// The `policy:` section stored in a checkpoint's config (the architecture it was trained with).
DiffusionPolicySettings policy_settings_of(const Checkpoint& checkpoint);

/// The frozen teacher of a teacher checkpoint: its EMA weights when it has them, else its model;
/// eval mode, no gradients. Refuses a checkpoint of another kind or another observation/action
/// shape than `shape`, or one whose parameters do not match `settings` (hcp::Error).
DiffusionModel load_teacher_model(Checkpoint& checkpoint, const PolicyShape& shape,
                                  const DiffusionPolicySettings& settings);

/// Loads the checkpoints. The architecture is `architecture` when given, else the one stored in the
/// (student, else teacher) checkpoint. With a student checkpoint the sampling student is its EMA
/// when it has one, and the teacher is the one stored in it; a teacher checkpoint given as well
/// must hold exactly those weights (else hcp::Error: "distilled from another teacher").
LoadedModels load_models(const PolicyCheckpoints& checkpoints, c10::Device device,
                         const DiffusionPolicySettings* architecture = nullptr);

/// load_models + HybridPolicy for any sampler type (ConfigError for an hcp / consistency /
/// hcp_chain sampler without a student checkpoint, or an unknown type).
std::unique_ptr<HybridPolicy> load_policy(const PolicyCheckpoints& checkpoints,
                                          const SamplerSettings& sampler, c10::Device device,
                                          const DiffusionPolicySettings* architecture = nullptr);

}  // namespace hcp::policy
