#include "hcp/exporting/scripted_policy.h"

#include <torch/csrc/jit/runtime/jit_exception.h>

#include "hcp/core/error.h"
#include "hcp/core/zip_integrity.h"
#include "hcp/exporting/policy_export.h"
#include "hcp/models/torch_ops.h"
#include "hcp/policy/sampler.h"

namespace hcp::exporting {
namespace {

c10::Dict<std::string, at::Tensor> to_dict(const policy::ObsBatch& obs) {
  c10::Dict<std::string, at::Tensor> dict;
  for (const auto& [key, x] : obs) dict.insert(key, x);
  return dict;
}

// The last line of a TorchScript error: "RuntimeError: hcp policy: ...", without the traceback.
std::string last_line(const std::string& text) {
  std::string trimmed = text;
  while (!trimmed.empty() && (trimmed.back() == '\n' || trimmed.back() == ' ')) trimmed.pop_back();
  const auto pos = trimmed.rfind('\n');
  std::string line = pos == std::string::npos ? trimmed : trimmed.substr(pos + 1);
  const std::string prefix = "RuntimeError: ";
  return line.rfind(prefix, 0) == 0 ? line.substr(prefix.size()) : line;
}

}  // namespace

ScriptedPolicy ScriptedPolicy::load(const std::filesystem::path& path, c10::Device device) {
  if (!std::filesystem::is_regular_file(path)) throw Error(path.string() + ": no such file");
  try {
    verify_zip_records(path);  // torch::jit::load does not check the records' CRC-32
  } catch (const ZipError& e) {
    if (e.kind() == ZipError::Kind::corrupt_record) throw;  // else jit::load says what it is
  }
  torch::jit::ExtraFilesMap extra{{kMetadataFile, ""}};
  torch::jit::Module module;
  try {
    module = torch::jit::load(path.string(), c10::kCPU, extra);
  } catch (const std::exception& e) {
    const std::string what = e.what();
    if (what.find("hcp::") != std::string::npos) {  // "Unknown builtin op: hcp::conv1d"
      throw Error(path.string() +
                  ": an hcp_ops archive, whose operators are not registered here (" +
                  models::kTorchOpsLibrary + " is not loaded)");
    }
    throw Error(path.string() + ": not a TorchScript archive (" + last_line(what) + ")");
  }
  if (extra[kMetadataFile].empty() || !module.find_method("predict_action")) {
    throw Error(path.string() + ": not an hcp policy archive (no metadata.json or predict_action)");
  }
  archive_kernels_of(extra[kMetadataFile], path.string());  // a kind this hcp serves
  return ScriptedPolicy(module, extra[kMetadataFile], device);
}

ScriptedPolicy::ScriptedPolicy(torch::jit::Module module, std::string metadata_json,
                               c10::Device device)
    : module_(std::move(module)), metadata_json_(std::move(metadata_json)), device_(device) {
  module_.to(device_);
  module_.eval();
  noise_draws_ = module_.attr("noise_draws").toInt();
  horizon_ = module_.attr("horizon").toInt();
  action_dim_ = module_.attr("action_dim").toInt();
  n_obs_steps_ = module_.attr("n_obs_steps").toInt();
  n_action_steps_ = module_.attr("n_action_steps").toInt();
  nfe_ = static_cast<int>(module_.attr("nfe").toInt());
}

at::Tensor ScriptedPolicy::call(const policy::ObsBatch& obs, const at::Tensor& noise) {
  torch::NoGradGuard no_grad;
  try {
    return module_.get_method("predict_trajectory")(
                      {to_dict(obs), noise.defined() ? c10::IValue(noise) : c10::IValue()})
        .toTensor();
  } catch (const torch::jit::JITException& e) {
    throw Error(last_line(e.what()));
  }
}

policy::PolicyOutput ScriptedPolicy::predict_action(const policy::ObsBatch& obs,
                                                    at::Generator& generator) {
  HCP_CHECK(!obs.empty(), "ScriptedPolicy: no observations");
  const std::int64_t batch = obs.begin()->second.size(0);
  std::vector<at::Tensor> draws;
  for (std::int64_t i = 0; i < noise_draws_; ++i) {
    draws.push_back(policy::cpu_randn({batch, horizon_, action_dim_}, generator, c10::kCPU));
  }
  policy::PolicyOutput out;
  out.action_pred = call(obs, torch::stack(draws));
  out.action = out.action_pred.slice(1, n_obs_steps_ - 1, n_obs_steps_ - 1 + n_action_steps_);
  out.nfe = nfe_;
  return out;
}

}  // namespace hcp::exporting
