// From stored / environment observations to what the model consumes.
#pragma once

#include <ATen/core/Tensor.h>

#include <string>
#include <vector>

#include "hcp/data/dataset_file.h"
#include "hcp/data/normalizer.h"
#include "hcp/policy/diffusion_model.h"
#include "hcp/policy/policy.h"
#include "hcp/policy/policy_settings.h"

namespace hcp::policy {

/// Images stored as uint8 [B, To, H, W, C] become float [B, To, C, H, W] in [0, 1] (the Policy
/// contract); float keys pass unchanged. Only the keys in `shape` are kept.
ObsBatch to_policy_obs(const ObsBatch& stored, const PolicyShape& shape);

/// Applies the normalizer to every key of a policy-contract batch ([0,1] images -> [-1,1]).
ObsBatch normalize_obs(const ObsBatch& obs, const data::Normalizer& normalizer);

/// Checks a batch against the shape: every key present with [B, To, per-step shape...].
/// Throws hcp::Error naming the key and the expected shape.
void check_obs(const ObsBatch& obs, const PolicyShape& shape, std::int64_t n_obs_steps);

/// The shape the model is built for: shape_meta when given (checked against the dataset when one
/// is given), else the dataset's keys (all, or `obs_keys`) and action dimension.
PolicyShape resolve_policy_shape(const ShapeMetaSettings& shape_meta,
                                 const data::DatasetFile* dataset,
                                 const std::vector<std::string>& obs_keys);

/// For checkpoints: the shape as JSON, and back.
std::string policy_shape_json(const PolicyShape& shape);
PolicyShape policy_shape_from_json(const std::string& json);

}  // namespace hcp::policy
