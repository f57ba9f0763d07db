#include "hcp/policy/obs_preprocess.h"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>

#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace hcp::policy {
namespace {

bool is_rgb(const models::ObsKeySpec& spec) { return spec.type == models::ObsKeyType::Rgb; }

std::string shape_text(const std::vector<std::int64_t>& dims) {
  std::vector<std::string> parts;
  for (auto d : dims) parts.push_back(std::to_string(d));
  return "[" + join(parts, ", ") + "]";
}

}  // namespace

ObsBatch to_policy_obs(const ObsBatch& stored, const PolicyShape& shape) {
  ObsBatch out;
  for (const auto& spec : shape.obs) {
    const auto it = stored.find(spec.name);
    if (it == stored.end()) throw Error("observation key '" + spec.name + "' is missing");
    const at::Tensor& x = it->second;
    if (is_rgb(spec) && x.scalar_type() == torch::kUInt8) {
      // [B, To, H, W, C] uint8 -> [B, To, C, H, W] float in [0, 1]
      out[spec.name] = x.permute({0, 1, 4, 2, 3}).to(torch::kFloat32).div(255.0f).contiguous();
    } else {
      out[spec.name] = x.to(torch::kFloat32);
    }
  }
  return out;
}

ObsBatch normalize_obs(const ObsBatch& obs, const data::Normalizer& normalizer) {
  ObsBatch out;
  for (const auto& [key, x] : obs) out[key] = normalizer.normalize(key, x);
  return out;
}

void check_obs(const ObsBatch& obs, const PolicyShape& shape, std::int64_t n_obs_steps) {
  std::int64_t batch = -1;
  for (const auto& spec : shape.obs) {
    std::vector<std::int64_t> expected{-1, n_obs_steps};
    expected.insert(expected.end(), spec.shape.begin(), spec.shape.end());
    const std::string want = "[B, " + std::to_string(n_obs_steps) + ", " +
                             shape_text(spec.shape).substr(1);
    const auto it = obs.find(spec.name);
    if (it == obs.end()) {
      throw Error("observation key '" + spec.name + "' is missing (expected " + want + ")");
    }
    const at::Tensor& x = it->second;
    bool ok = x.dim() == static_cast<std::int64_t>(expected.size());
    for (size_t d = 1; ok && d < expected.size(); ++d) ok = x.size(static_cast<std::int64_t>(d)) == expected[d];
    if (ok && batch >= 0) ok = x.size(0) == batch;
    if (!ok) {
      throw Error("observation '" + spec.name + "' has shape " + shape_text(x.sizes().vec()) +
                  ", expected " + want);
    }
    batch = x.size(0);
  }
}

PolicyShape resolve_policy_shape(const ShapeMetaSettings& shape_meta,
                                 const data::DatasetLayout* dataset,
                                 const std::vector<std::string>& obs_keys) {
  PolicyShape shape;
  if (!shape_meta.obs.empty()) {
    for (const auto& [name, dims] : shape_meta.obs) {
      models::ObsKeySpec spec;
      spec.name = name;
      spec.shape = dims;
      if (dims.size() == 1) {
        spec.type = models::ObsKeyType::LowDim;
      } else if (dims.size() == 3) {
        spec.type = models::ObsKeyType::Rgb;
      } else {
        throw ConfigError("policy.shape_meta.obs." + name + ": expected [D] (low-dim) or [C, H, W]"
                          " (rgb), got " + shape_text(dims));
      }
      shape.obs.push_back(spec);
    }
  }
  shape.action_dim = shape_meta.action_dim;
  if (dataset) {
    const auto& infos = dataset->obs;
    if (shape.obs.empty()) {
      for (const auto& info : infos) {
        if (!obs_keys.empty() &&
            std::find(obs_keys.begin(), obs_keys.end(), info.name) == obs_keys.end()) {
          continue;
        }
        models::ObsKeySpec spec;
        spec.name = info.name;
        if (info.is_image()) {  // stored [H, W, C] -> policy [C, H, W]
          spec.type = models::ObsKeyType::Rgb;
          spec.shape = {info.step_shape[2], info.step_shape[0], info.step_shape[1]};
        } else {
          spec.type = models::ObsKeyType::LowDim;
          std::int64_t d = 1;
          for (auto n : info.step_shape) d *= n;
          spec.shape = {d};
        }
        shape.obs.push_back(spec);
      }
      for (const auto& key : obs_keys) {
        const bool found = std::any_of(shape.obs.begin(), shape.obs.end(),
                                       [&](const models::ObsKeySpec& s) { return s.name == key; });
        if (!found) {
          throw ConfigError("dataset.obs_keys: '" + key + "' is not in " + dataset->path.string() +
                            " (it has: " + join(dataset->obs_keys(), ", ") + ")");
        }
      }
    }
    const std::int64_t data_action_dim = dataset->actions.step_shape.at(0);
    if (shape.action_dim == 0) shape.action_dim = data_action_dim;
    if (shape.action_dim != data_action_dim) {
      throw ConfigError("policy.shape_meta.action_dim is " + std::to_string(shape.action_dim) +
                        " but the dataset's actions have " + std::to_string(data_action_dim));
    }
  }
  if (shape.obs.empty()) {
    throw ConfigError("policy: no observation keys (give dataset.path or policy.shape_meta.obs)");
  }
  if (shape.action_dim < 1) {
    throw ConfigError("policy: unknown action dimension (give dataset.path or "
                      "policy.shape_meta.action_dim)");
  }
  return shape;
}

std::string policy_shape_json(const PolicyShape& shape) {
  nlohmann::json obs = nlohmann::json::array();
  for (const auto& spec : shape.obs) {
    obs.push_back({{"name", spec.name},
                   {"type", is_rgb(spec) ? "rgb" : "low_dim"},
                   {"shape", spec.shape}});
  }
  return nlohmann::json{{"action_dim", shape.action_dim}, {"obs", obs}}.dump();
}

PolicyShape policy_shape_from_json(const std::string& text) {
  try {
    const auto json = nlohmann::json::parse(text);
    PolicyShape shape;
    shape.action_dim = json.at("action_dim").get<std::int64_t>();
    for (const auto& item : json.at("obs")) {
      models::ObsKeySpec spec;
      spec.name = item.at("name").get<std::string>();
      spec.type = item.at("type").get<std::string>() == "rgb" ? models::ObsKeyType::Rgb
                                                               : models::ObsKeyType::LowDim;
      spec.shape = item.at("shape").get<std::vector<std::int64_t>>();
      shape.obs.push_back(spec);
    }
    return shape;
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("invalid policy shape record: ") + e.what());
  }
}

namespace {

ObsBatch to_device(const ObsBatch& obs, c10::Device device) {
  ObsBatch out;
  for (const auto& [key, x] : obs) out[key] = x.to(device);
  return out;
}

}  // namespace

std::string nonfinite_obs_message(const std::string& key, const std::string& index_text) {
  return "observation '" + key + "' has a NaN or Inf value at " + index_text +
         " (runtime.allow_nonfinite_obs=true passes it to the networks)";
}

void check_obs_finite(const ObsBatch& obs, const PolicyShape& shape) {
  for (const auto& spec : shape.obs) {
    const auto it = obs.find(spec.name);
    if (it == obs.end() || !it->second.is_floating_point()) continue;
    const at::Tensor bad = at::isfinite(it->second).logical_not();
    if (!bad.any().item<bool>()) continue;  // one host sync per key and action sequence
    const at::Tensor first = at::nonzero(bad)[0].cpu();
    std::vector<std::int64_t> index(first.data_ptr<std::int64_t>(),
                                    first.data_ptr<std::int64_t>() + first.numel());
    throw Error(nonfinite_obs_message(spec.name, shape_text(index)));
  }
}

ObsBatch prepare_obs(const ObsBatch& obs, const PolicyShape& shape,
                     const DiffusionPolicySettings& settings, const data::Normalizer& normalizer,
                     c10::Device device, bool allow_nonfinite_obs) {
  check_obs(obs, shape, settings.n_obs_steps);
  if (!allow_nonfinite_obs) check_obs_finite(obs, shape);
  return normalize_obs(to_device(to_policy_obs(obs, shape), device), normalizer);
}

PolicyOutput make_policy_output(const torch::Tensor& x0, const data::Normalizer& normalizer,
                                const DiffusionPolicySettings& settings, int nfe) {
  PolicyOutput out;
  out.action_pred = normalizer.unnormalize(data::Normalizer::kActionKey, x0);
  const std::int64_t start = settings.n_obs_steps - 1;
  out.action = out.action_pred.slice(1, start, start + settings.n_action_steps);
  out.nfe = nfe;
  return out;
}

data::Normalizer identity_normalizer(const PolicyShape& shape) {
  data::Normalizer normalizer;
  for (const auto& spec : shape.obs) {
    if (spec.type == models::ObsKeyType::Rgb) {
      normalizer.set(spec.name, data::FieldNormalizer::image_range());
    } else {
      normalizer.set(spec.name,
                     data::FieldNormalizer{torch::ones(spec.shape), torch::zeros(spec.shape)});
    }
  }
  normalizer.set(
      data::Normalizer::kActionKey,
      data::FieldNormalizer{torch::ones({shape.action_dim}), torch::zeros({shape.action_dim})});
  return normalizer;
}

}  // namespace hcp::policy
