// From stored / environment observations to what the model consumes, and from the sampler's
// clean trajectory back to the Policy's output.
#pragma once

#include <ATen/core/Tensor.h>
#include <c10/core/Device.h>

#include <string>
#include <vector>

#include "hcp/data/dataset_layout.h"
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

/// Checks that every floating-point key of `shape` holds only finite values. Throws hcp::Error
/// with nonfinite_obs_message for the first key with a NaN or Inf (integer keys, uint8 images,
/// cannot hold one). A NaN observation would otherwise come out as NaN actions.
void check_obs_finite(const ObsBatch& obs, const PolicyShape& shape);

/// "observation 'KEY' has a NaN or Inf value at [b, t, ...] (runtime.allow_nonfinite_obs=true
/// passes it to the networks)": the one wording of the eager check and the exported module's.
std::string nonfinite_obs_message(const std::string& key, const std::string& index_text);

/// A Policy-contract batch checked against `shape` (and, unless allow_nonfinite_obs, for NaN and
/// Inf values), moved to `device` and normalized (what the encoders consume). Throws hcp::Error
/// naming a missing, misshapen or non-finite key.
ObsBatch prepare_obs(const ObsBatch& obs, const PolicyShape& shape,
                     const DiffusionPolicySettings& settings, const data::Normalizer& normalizer,
                     c10::Device device, bool allow_nonfinite_obs = false);

/// A clean normalized trajectory x0 [B, T, Da] as the Policy's output: unnormalized, with the
/// executed chunk action_pred[:, To-1 : To-1+Ta].
PolicyOutput make_policy_output(const at::Tensor& x0, const data::Normalizer& normalizer,
                                const DiffusionPolicySettings& settings, int nfe);

/// The shape the model is built for: shape_meta when given (checked against the dataset when one
/// is given), else the dataset's keys (all, or `obs_keys`) and action dimension. `dataset` is a
/// file's layout (data::DatasetFile::layout()), or null.
PolicyShape resolve_policy_shape(const ShapeMetaSettings& shape_meta,
                                 const data::DatasetLayout* dataset,
                                 const std::vector<std::string>& obs_keys);

/// For checkpoints: the shape as JSON, and back.
std::string policy_shape_json(const PolicyShape& shape);
PolicyShape policy_shape_from_json(const std::string& json);

/// An identity normalizer for every key of `shape` (images [0,1] -> [-1,1]): for untrained
/// weights (benchmarks, tests).
data::Normalizer identity_normalizer(const PolicyShape& shape);

}  // namespace hcp::policy
