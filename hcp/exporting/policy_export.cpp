#include "hcp/exporting/policy_export.h"

#include <yaml-cpp/yaml.h>

#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "hcp/core/atomic_file.h"
#include "hcp/core/error.h"
#include "hcp/core/settings_json.h"
#include "hcp/core/system_info.h"
#include "hcp/core/text.h"
#include "hcp/exporting/script_builder.h"
#include "hcp/exporting/script_encoder.h"
#include "hcp/exporting/script_unet.h"
#include "hcp/models/torch_ops.h"
#include "hcp/policy/obs_preprocess.h"

namespace hcp::exporting {
namespace {

namespace jit = torch::jit;
using models::ObsKeySpec;
using models::ObsKeyType;

bool is_rgb(const ObsKeySpec& key) { return key.type == ObsKeyType::Rgb; }

// encoder + UNet (policy::DiffusionModel): the teacher, and the student's F.
constexpr const char* kNetwork = R"JIT(
def encode(self, obs: Dict[str, Tensor]) -> Tensor:
    return self.encoder.forward(obs)

def predict_eps(self, x: Tensor, timestep: Tensor, cond: Tensor) -> Tensor:
    return self.unet.forward(x, timestep, cond)
)JIT";

jit::Module script_network(ScriptBuilder& b, TensorSource t, const policy::PolicyShape& shape,
                           const policy::DiffusionPolicySettings& s) {
  jit::Module m = b.instance("DiffusionModel");
  jit::Module encoder =
      script_obs_encoder(b, t.under("encoder."), shape.obs, s.n_obs_steps, s.encoder);
  const std::int64_t cond_dim = encoder.attr("output_dim").toInt();
  m.register_module("encoder", encoder);
  m.register_module("unet", script_unet(b, t.under("unet."), s.unet, shape.action_dim, cond_dim));
  b.define_once(m, kNetwork);
  return m;
}

// The consistency student g(x, sigma_k, c) = x - (sigma_k - sigma_min) F(alpha_k x, k, c)
// (policy::ConsistencyModel; the paper's Eqs. 3-4 give alpha and sigma on the teacher's grid).
constexpr const char* kStudent = R"JIT(
def forward(self, x_ve: Tensor, t: int, cond: Tensor) -> Tensor:
    c_in = self.alphas[t]
    c_out = self.sigmas[t] - self.sigma_min
    timestep = x_ve.new_full([x_ve.size(0)], float(t))
    return x_ve - c_out * self.net.predict_eps(c_in * x_ve, timestep, cond)

def jump_from_vp(self, x_vp: Tensor, t: int, cond: Tensor) -> Tensor:
    return self.forward(x_vp / self.alphas[t], t, cond)
)JIT";

jit::Module script_student(ScriptBuilder& b, const policy::ConsistencyModel& student,
                           TensorSource t, const policy::DiffusionPolicySettings& s) {
  jit::Module m = b.instance("ConsistencyModel");
  m.register_module("net", script_network(b, t.under("net."), student->shape(), s));
  const diffusion::SigmaSchedule& sigmas = student->sigmas();
  std::vector<double> alphas, sigma_values;
  for (std::int64_t k = 0; k < sigmas.size(); ++k) {
    alphas.push_back(sigmas.alpha(k));
    sigma_values.push_back(sigmas.sigma(k));
  }
  add_float_list(m, "alphas", alphas);
  add_float_list(m, "sigmas", sigma_values);
  add_float(m, "sigma_min", sigmas.sigma_min());
  b.define_once(m, kStudent);
  return m;
}

// data::Normalizer: y = x * scale + offset per key; the action's inverse.
jit::Module script_normalizer(ScriptBuilder& b, const data::Normalizer& normalizer,
                              const policy::PolicyShape& shape) {
  jit::Module m = b.instance("Normalizer");
  std::string src = "\ndef normalize_obs(self, obs: Dict[str, Tensor]) -> Dict[str, Tensor]:\n";
  src += "    out: Dict[str, Tensor] = {}\n";
  for (const auto& key : shape.obs) {
    const std::string id = "obs_" + identifier(key.name);
    const data::FieldNormalizer& field = normalizer.at(key.name);
    add_buffer(m, id + "_scale", field.scale.detach().contiguous());
    add_buffer(m, id + "_offset", field.offset.detach().contiguous());
    const std::string k = string_literal(key.name);
    src += "    out[" + k + "] = obs[" + k + "] * self." + id + "_scale + self." + id + "_offset\n";
  }
  src += "    return out\n";
  const data::FieldNormalizer& action = normalizer.at(data::Normalizer::kActionKey);
  add_buffer(m, "action_scale", action.scale.detach().contiguous());
  add_buffer(m, "action_offset", action.offset.detach().contiguous());
  src += R"JIT(
def unnormalize_action(self, y: Tensor) -> Tensor:
    return (y - self.action_offset) / self.action_scale
)JIT";
  b.define_once(m, src);
  return m;
}

// check_obs: every key present with its shape and one batch size, and (unless the policy allows
// them) no NaN or Inf in a float key; errors name key and shape, or key and index, in the words
// of the eager checks (policy/obs_preprocess.h).
std::string check_obs_source(const policy::PolicyShape& shape, std::int64_t to,
                             bool allow_nonfinite_obs) {
  std::string src = "\ndef check_obs(self, obs: Dict[str, Tensor]) -> int:\n    batch = -1\n";
  for (const auto& key : shape.obs) {
    const std::string k = string_literal(key.name);
    const std::string want = "[B, " + std::to_string(to) + ", " + dims_text(key.shape) + "]";
    std::string accepted = "float " + want;
    if (is_rgb(key)) {
      accepted += " in [0, 1] or uint8 [B, " + std::to_string(to) + ", " +
                  dims_text({key.shape[1], key.shape[2], key.shape[0]}) + "]";
    }
    src += "    if " + k + " not in obs:\n";
    src += "        raise RuntimeError(" +
           string_literal("observation key '" + key.name + "' is missing (expected " + accepted + ")") +
           ")\n";
    src += "    x = obs[" + k + "]\n";
    std::vector<std::int64_t> dims{to};
    dims.insert(dims.end(), key.shape.begin(), key.shape.end());
    auto condition = [](const std::vector<std::int64_t>& d) {
      std::string c = "x.dim() == " + std::to_string(d.size() + 1);
      for (std::size_t i = 0; i < d.size(); ++i) {
        c += " and x.size(" + std::to_string(i + 1) + ") == " + std::to_string(d[i]);
      }
      return c;
    };
    const std::string bad_shape = "        raise RuntimeError(" +
                                  string_literal("observation '" + key.name + "' has shape ") +
                                  ", x.shape, " + string_literal(", expected " + accepted) + ")\n";
    if (is_rgb(key)) {
      const std::vector<std::int64_t> hwc{to, key.shape[1], key.shape[2], key.shape[0]};
      src += "    if x.dtype == torch.uint8:\n";
      src += "        if not (" + condition(hwc) + "):\n    " + bad_shape;
      src += "    elif not (" + condition(dims) + "):\n" + bad_shape;
    } else {
      src += "    if not (" + condition(dims) + "):\n" + bad_shape;
    }
    src += "    if x.dtype != torch.uint8 and not x.is_floating_point():\n";
    src += "        raise RuntimeError(" +
           string_literal("observation '" + key.name + "' must be a float tensor, expected " + accepted) +
           ")\n";
    if (!allow_nonfinite_obs) {
      // nonfinite_obs_message(key, "[b, t, ...]"), split where the index goes.
      const std::string message = policy::nonfinite_obs_message(key.name, "@");
      const std::size_t at = message.find('@');
      src += "    if x.is_floating_point() and not bool(torch.isfinite(x).all()):\n";
      src +=
          "        index: List[int] = "
          "torch.nonzero(torch.logical_not(torch.isfinite(x)))[0].tolist()\n";
      src += "        raise RuntimeError(" + string_literal(message.substr(0, at)) +
             " + str(index) + " + string_literal(message.substr(at + 1)) + ")\n";
    }
    src += "    if batch >= 0 and x.size(0) != batch:\n";
    src += "        raise RuntimeError(" +
           string_literal("observation '" + key.name + "' has batch size ") +
           ", x.size(0), \" but the keys before it have \", batch)\n";
    src += "    batch = x.size(0)\n";
  }
  src += "    return batch\n";
  return src;
}

// prepare: uint8 images to float [0, 1] CHW, everything float32 on the module's device (as
// policy::to_policy_obs and prepare_obs).
std::string prepare_obs_source(const policy::PolicyShape& shape) {
  std::string src = R"JIT(
def prepare_obs(self, obs: Dict[str, Tensor]) -> Dict[str, Tensor]:
    device = self.normalizer.action_scale.device
    out: Dict[str, Tensor] = {}
)JIT";
  for (const auto& key : shape.obs) {
    const std::string k = string_literal(key.name);
    src += "    x = obs[" + k + "]\n";
    if (is_rgb(key)) {
      src += "    if x.dtype == torch.uint8:\n";
      src += "        x = x.permute([0, 1, 4, 2, 3]).to(torch.float32).div(255.0).contiguous()\n";
    }
    src += "    out[" + k + "] = x.to(torch.float32).to(device)\n";
  }
  src += "    return self.normalizer.normalize_obs(out)\n";
  return src;
}

// The sampler loop (policy::SamplerPlan): teacher chain steps, the student's jump at t_s, the
// hcp_chain re-noisings (CTM's gamma-sampling), each scalar as the eager sampler computed it.
std::string sample_source(const policy::SamplerPlan& plan) {
  std::string src = R"JIT(
def sample(self, obs: Dict[str, Tensor], noise: Tensor) -> Tensor:
    x = noise[0]
)JIT";
  if (!plan.teacher_steps.empty()) {
    src += R"JIT(    cond = self.teacher.encode(obs)
    for i in range(len(self.step_timesteps)):
        timestep = x.new_full([x.size(0)], float(self.step_timesteps[i]))
        eps = self.teacher.predict_eps(x, timestep, cond)
        x0 = (x - self.step_eps_scale[i] * eps) / self.step_x0_divisor[i]
        if self.step_clip[i]:
            x0 = x0.clamp(-1.0, 1.0)
        carry = x
        if self.step_carry_eps[i]:
            carry = eps
        x = self.step_x0_weight[i] * x0 + self.step_carry_weight[i] * carry
        if self.step_add_noise[i]:
            x = x + self.step_noise_scale[i] * noise[i + 1]
)JIT";
  }
  if (plan.jump_timestep >= 0) {
    src += R"JIT(    cond_student = self.student.net.encode(obs)
    x0 = self.student.jump_from_vp(x, self.jump_timestep, cond_student).clamp(-1.0, 1.0)
    x_ve = x / self.student.alphas[self.jump_timestep]
    previous = self.jump_timestep
    for j in range(len(self.chain_times)):
        tau = self.chain_times[j]
        eps_det = (x_ve - x0) / self.student.sigmas[previous]
        z = noise[1 + len(self.step_timesteps) + j]
        x_ve = x0 + self.chain_det_scale[j] * eps_det + self.chain_noise_scale[j] * z
        x0 = self.student.forward(x_ve, tau, cond_student).clamp(-1.0, 1.0)
        previous = tau
    return x0
)JIT";
  } else if (plan.clamp_output) {
    src += "    return x.clamp(-1.0, 1.0)\n";
  } else {
    src += "    return x\n";
  }
  return src;
}

// obs_shapes: what predict_action takes per key, [To, per-step shape...] (float input layout).
std::string obs_shapes_source(const policy::PolicyShape& shape, std::int64_t to) {
  std::string src = R"JIT(
def obs_shapes(self) -> Dict[str, List[int]]:
    shapes: Dict[str, List[int]] = {}
)JIT";
  for (const auto& key : shape.obs) {
    std::vector<std::int64_t> dims{to};
    dims.insert(dims.end(), key.shape.begin(), key.shape.end());
    src += "    shapes[" + string_literal(key.name) + "] = " + list_literal(dims) + "\n";
  }
  return src + "    return shapes\n";
}

std::string predict_source(std::int64_t to, std::int64_t ta) {
  return R"JIT(
def predict_trajectory(self, obs: Dict[str, Tensor], noise: Optional[Tensor] = None) -> Tensor:
    batch = self.check_obs(obs)
    normalized = self.prepare_obs(obs)
    device = self.normalizer.action_scale.device
    if noise is None:
        draws = torch.randn([self.noise_draws, batch, self.horizon, self.action_dim], dtype=torch.float32, device=device)
    else:
        if not (noise.dim() == 4 and noise.size(0) == self.noise_draws and noise.size(1) == batch and noise.size(2) == self.horizon and noise.size(3) == self.action_dim):
            raise RuntimeError("noise has shape ", noise.shape, ", expected [", self.noise_draws, ", ", batch, ", ", self.horizon, ", ", self.action_dim, "] (draws, B, T, Da)")
        draws = noise.to(torch.float32).to(device)
    return self.normalizer.unnormalize_action(self.sample(normalized, draws))

def predict_action(self, obs: Dict[str, Tensor], noise: Optional[Tensor] = None) -> Tensor:
    return self.predict_trajectory(obs, noise).narrow(1, )JIT" +
         std::to_string(to - 1) + ", " + std::to_string(ta) + ")\n";
}

nlohmann::ordered_json metadata(const policy::HybridPolicy& policy, const policy::SamplerPlan& plan,
                                const ExportProvenance& provenance, ArchiveKernels kernels,
                                models::WeightPrecision weights) {
  const policy::SamplerModels& models = policy.models();
  const policy::DiffusionPolicySettings& s = models.policy;
  const policy::PolicyShape& shape = models.teacher->shape();
  const policy::SamplerSettings& sampler = policy.sampler_settings();
  const policy::SamplerNfe nfe = policy.nfe();
  nlohmann::ordered_json j;
  j["format"] = "hcp-policy";
  j["format_version"] = 1;
  j["entry_point"] =
      "predict_action(obs: Dict[str, Tensor], noise: Optional[Tensor] = None) -> Tensor";
  j["kernels"] = archive_kernels_name(kernels);
  j["weights"] = enum_name(weights);
  if (kernels == ArchiveKernels::hcp_ops) {
    j["kernel_library"] = models::kTorchOpsLibrary;
    j["kernel_library_load"] = std::string("Python: torch.ops.load_library(\"") +
                               models::kTorchOpsLibrary + "\"); C++: link or dlopen it";
  }
  j["obs"] = nlohmann::ordered_json::array();
  for (const auto& key : shape.obs) {
    nlohmann::ordered_json o;
    o["name"] = key.name;
    o["type"] = is_rgb(key) ? "rgb" : "low_dim";
    o["shape"] = key.shape;
    std::vector<std::int64_t> input{-1, s.n_obs_steps};
    input.insert(input.end(), key.shape.begin(), key.shape.end());
    o["input_shape"] = input;
    o["dtype"] = is_rgb(key) ? "float32 in [0, 1] (or uint8 [B, To, H, W, C])" : "float32";
    j["obs"].push_back(o);
  }
  j["allow_nonfinite_obs"] = policy.allow_nonfinite_obs();
  j["n_obs_steps"] = s.n_obs_steps;
  j["n_action_steps"] = s.n_action_steps;
  j["horizon"] = s.horizon;
  j["action_dim"] = shape.action_dim;
  j["action_shape"] = {-1, s.n_action_steps, shape.action_dim};
  nlohmann::ordered_json sm;
  sm["type"] = sampler.type;
  sm["num_inference_steps"] = policy::resolved_inference_steps(sampler, s.noise_scheduler);
  sm["teacher_steps"] = plan.teacher_steps.size();
  sm["jump_timestep"] = plan.jump_timestep;
  sm["chain_times"] = plan.chain_times;
  SettingsWriter options;  // the type's own keys (ddim: eta; hcp_chain: chain_times, gamma)
  policy::sampler_registry().sections().write_fields(options, sampler.type, sampler.sections);
  const nlohmann::json own = yaml_to_json(options.node());
  for (const auto& [key, value] : own.items()) {
    if (!sm.contains(key)) sm[key] = value;
  }
  j["sampler"] = sm;
  j["nfe"] = {{"teacher", nfe.teacher}, {"student", nfe.student}, {"total", nfe.total()}};
  j["noise_shape"] = {plan.noise_draws(), -1, s.horizon, shape.action_dim};
  j["noise_order"] = "x_T, then one draw per teacher step, then one per chain time";
  const SystemInfo info = system_info();
  j["hcp_version"] = info.hcp_version;
  j["torch_version"] = info.torch_version;
  j["source"] = {{"checkpoint", provenance.checkpoint},
                 {"kind", provenance.kind},
                 {"step", provenance.step}};
  return j;
}

void expect_all_taken(const TensorSource& source, const std::string& what) {
  const std::vector<std::string> left = source.untaken();
  if (!left.empty()) {
    throw Error("export: " + std::to_string(left.size()) + " tensors of the " + what +
                " have no place in the TorchScript module (first: " + left.front() + ")");
  }
}

// Refuses observation keys that map to one TorchScript identifier.
void check_obs_identifiers(const policy::PolicyShape& shape) {
  // names become attributes: two keys must not map to one identifier
  std::set<std::string> ids;
  for (const auto& key : shape.obs) {
    if (!ids.insert(identifier(key.name)).second) {
      throw Error("export: observation keys '" + key.name +
                  "' and another one map to the same "
                  "TorchScript name '" +
                  identifier(key.name) + "'");
    }
  }
}

// The normalizer, the teacher and (when the plan jumps) the student as submodules of `m`;
// returns how many trained tensors they took.
std::size_t register_policy_networks(ScriptBuilder& b, jit::Module& m,
                                     const policy::HybridPolicy& policy,
                                     const policy::SamplerPlan& plan) {
  const policy::SamplerModels& models = policy.models();
  const policy::DiffusionPolicySettings& s = models.policy;
  const policy::PolicyShape& shape = models.teacher->shape();
  std::size_t tensors = 0;
  m.register_module("normalizer", script_normalizer(b, policy.normalizer(), shape));
  // The teacher on the CPU (the archive is device-independent; .to(device) moves it).
  TensorSource teacher_tensors(*models.teacher);
  m.register_module("teacher", script_network(b, teacher_tensors, shape, s));
  expect_all_taken(teacher_tensors, "teacher");
  tensors += teacher_tensors.size();
  if (plan.jump_timestep >= 0) {
    HCP_CHECK(models.student, "export: the sampler jumps but the policy has no student");
    TensorSource student_tensors(*models.student);
    jit::Module student = script_student(b, models.student, student_tensors, s);
    expect_all_taken(student_tensors, "student");
    tensors += student_tensors.size();
    m.register_module("student", student);
  }
  return tensors;
}

// The sizes, the noise draws, the NFE, the sampler type and the image keys as attributes of `m`.
void add_policy_attributes(jit::Module& m, const policy::HybridPolicy& policy,
                           const policy::SamplerPlan& plan) {
  const policy::DiffusionPolicySettings& s = policy.models().policy;
  const policy::PolicyShape& shape = policy.models().teacher->shape();
  add_int(m, "n_obs_steps", s.n_obs_steps);
  add_int(m, "n_action_steps", s.n_action_steps);
  add_int(m, "horizon", s.horizon);
  add_int(m, "action_dim", shape.action_dim);
  add_int(m, "noise_draws", plan.noise_draws());
  add_int(m, "nfe", policy.nfe().total());
  add_str(m, "sampler_type", policy.sampler_settings().type);
  {
    c10::List<std::string> images;
    for (const auto& key : shape.obs) {
      if (is_rgb(key)) images.push_back(key.name);
    }
    m.register_attribute("image_keys", c10::ListType::ofStrings(), images);
  }
}

// The plan as attributes of `m`: one list per teacher-step coefficient, the jump, the chain.
void add_plan_attributes(jit::Module& m, const policy::SamplerPlan& plan) {
  std::vector<std::int64_t> timesteps;
  std::vector<double> eps_scale, x0_divisor, x0_weight, carry_weight, noise_scale;
  std::vector<bool> clip, carry_eps, add_noise;
  for (const auto& c : plan.teacher_steps) {
    timesteps.push_back(c.timestep);
    eps_scale.push_back(c.eps_scale);
    x0_divisor.push_back(c.x0_divisor);
    x0_weight.push_back(c.x0_weight);
    carry_weight.push_back(c.carry_weight);
    noise_scale.push_back(c.noise_scale);
    clip.push_back(c.clip);
    carry_eps.push_back(c.carry_eps);
    add_noise.push_back(c.add_noise);
  }
  add_int_list(m, "step_timesteps", timesteps);
  add_float_list(m, "step_eps_scale", eps_scale);
  add_float_list(m, "step_x0_divisor", x0_divisor);
  add_float_list(m, "step_x0_weight", x0_weight);
  add_float_list(m, "step_carry_weight", carry_weight);
  add_float_list(m, "step_noise_scale", noise_scale);
  add_bool_list(m, "step_clip", clip);
  add_bool_list(m, "step_carry_eps", carry_eps);
  add_bool_list(m, "step_add_noise", add_noise);
  add_int(m, "jump_timestep", plan.jump_timestep);
  add_int_list(m, "chain_times", plan.chain_times);
  add_float_list(m, "chain_det_scale", plan.chain_det_scale);
  add_float_list(m, "chain_noise_scale", plan.chain_noise_scale);
}

// config.json of the archive: the checkpoint's config as JSON ("{}" without one).
std::string export_config_json(const ExportProvenance& provenance) {
  try {
    return provenance.config_yaml.empty()
               ? "{}\n"
               : yaml_to_json(YAML::Load(provenance.config_yaml)).dump(2) + "\n";
  } catch (const YAML::Exception& e) {
    throw Error(std::string("export: the checkpoint's config is not valid YAML: ") + e.what());
  }
}

}  // namespace

ExportedPolicy export_policy(const policy::HybridPolicy& policy, const ExportProvenance& provenance,
                             ArchiveKernels kernels, models::WeightPrecision weights) {
  const policy::SamplerModels& models = policy.models();
  const policy::DiffusionPolicySettings& s = models.policy;
  const policy::PolicyShape& shape = models.teacher->shape();
  const policy::SamplerPlan plan = policy.plan();
  check_obs_identifiers(shape);
  torch::NoGradGuard no_grad;
  if (weights != models::WeightPrecision::fp32 && kernels != ArchiveKernels::hcp_ops) {
    throw Error(
        "export: weights bf16 needs an hcp_ops archive (aten's operators read float32 "
        "weights only)");
  }
  ScriptBuilder b(kernels, weights);
  jit::Module m = b.instance("HcpPolicy");
  ExportedPolicy out;

  out.tensors += register_policy_networks(b, m, policy, plan);

  add_policy_attributes(m, policy, plan);
  add_plan_attributes(m, plan);

  b.define_once(m, check_obs_source(shape, s.n_obs_steps, policy.allow_nonfinite_obs()) +
                       prepare_obs_source(shape) + sample_source(plan) +
                       obs_shapes_source(shape, s.n_obs_steps) +
                       predict_source(s.n_obs_steps, s.n_action_steps));
  m.eval();
  out.module = m;
  out.noise_draws = plan.noise_draws();
  out.kernels = b.uses_hcp_ops() ? ArchiveKernels::hcp_ops : ArchiveKernels::aten;
  if (weights != models::WeightPrecision::fp32 && !b.uses_hcp_ops()) {
    throw Error("export: weights bf16 needs hcp's kernels, and policy.unet.conv_impl is aten");
  }
  out.metadata_json = metadata(policy, plan, provenance, out.kernels, weights).dump(2) + "\n";
  out.config_json = export_config_json(provenance);
  return out;
}

ArchiveKernels archive_kernels_of(const std::string& metadata_json, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(metadata_json);
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": metadata.json is not JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("kernels")) return ArchiveKernels::aten;
  const std::string kind =
      j["kernels"].is_string() ? j["kernels"].get<std::string>() : j["kernels"].dump();
  for (const ArchiveKernels k : {ArchiveKernels::hcp_ops, ArchiveKernels::aten}) {
    if (kind == archive_kernels_name(k)) return k;
  }
  throw Error(where + ": the archive's kernels are '" + kind +
              "', which this hcp cannot serve (it runs hcp_ops and aten archives)");
}

void save_exported_policy(const ExportedPolicy& exported, const std::filesystem::path& path) {
  const torch::jit::ExtraFilesMap extra{{kMetadataFile, exported.metadata_json},
                                        {kConfigFile, exported.config_json}};
  write_stream_atomic(path, [&](std::ostream& out) { exported.module.save(out, extra); });
}

}  // namespace hcp::exporting
