// hcp export CKPT [--sampler NAME] [key=value ...] --out policy.pt: one TorchScript archive of the
// trained policy with that sampler (hcp/exporting/policy_export.h), loadable by torch::jit::load in
// C++ and torch.jit.load in Python without hcp. CKPT is a student checkpoint (hcp distill, holds
// its teacher: any sampler) or a teacher checkpoint (hcp train: ddpm, ddim, hcp_ode, hcp_denoise).
// The sampler is a configs/sampler/ fragment (the help lists them, and the registry's types) with
// overrides of its section, e.g. `--sampler hcp prefix_steps=30`. After writing, the archive is
// loaded back and checked against the eager policy on a random observation batch with the same
// noise. --kernels picks the archive kind (docs/export.md): hcp_ops (default) runs hcp's own
// kernels through libhcp_ops.so, aten runs on LibTorch alone.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "command.h"
#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/text.h"
#include "hcp/exporting/policy_export.h"
#include "hcp/exporting/scripted_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/sampler.h"
#include "hcp/policy/sampler_fragment.h"
#include "hcp/train/checkpoint.h"
#include "hcp/train/policy_loader.h"

namespace fs = std::filesystem;

namespace hcp::cli {
namespace {

// Observations spread over the normalizer's range (the data's [min, max]); images in [0, 1].
policy::ObsBatch random_obs(const policy::HybridPolicy& p, std::int64_t batch) {
  torch::manual_seed(0);
  policy::ObsBatch obs;
  const std::int64_t to = p.models().policy.n_obs_steps;
  for (const auto& key : p.models().teacher->shape().obs) {
    std::vector<std::int64_t> sizes{batch, to};
    sizes.insert(sizes.end(), key.shape.begin(), key.shape.end());
    if (key.type == models::ObsKeyType::Rgb) {
      obs[key.name] = torch::rand(sizes);
    } else {
      obs[key.name] = p.normalizer().unnormalize(key.name, torch::rand(sizes) * 2.0 - 1.0);
    }
  }
  return obs;
}

}  // namespace

void add_export_command(CLI::App& root, Commands& commands) {
  struct Args {
    std::string checkpoint;
    std::string sampler;
    std::vector<std::string> overrides;
    std::string out;
    bool allow_nonfinite_obs = false;
    std::string kernels = "hcp_ops";
    std::string weights = "fp32";
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "export", "Export a trained policy with one sampler as a TorchScript archive "
                "(predict_action(obs, noise) -> [B, Ta, Da]) for C++ or Python deployment");
  app->add_option("checkpoint", args->checkpoint,
                  "a student checkpoint (hcp distill) or a teacher checkpoint (hcp train)")
      ->required();
  app->add_option("overrides", args->overrides, "key=value overrides of the sampler section");
  app->add_option("--sampler", args->sampler,
                  "configs/sampler/ fragment: " + join(policy::sampler_fragments(), ", ") +
                      " (default: hcp for a student checkpoint, ddpm for a teacher's)");
  app->footer("Sampler types (sampler.type):\n" + policy::sampler_registry().help());
  app->add_option("--out", args->out, "the archive to write, e.g. policy.pt")->required();
  app->add_flag("--allow-nonfinite-obs", args->allow_nonfinite_obs,
                "the archive passes NaN/Inf observations to the networks (runtime."
                "allow_nonfinite_obs); without it they are refused with the key and the index");
  app->add_option("--kernels", args->kernels,
                  "the archive's operators: hcp_ops (hcp's kernels, as fast as eager; the archive "
                  "needs libhcp_ops.so where it is loaded) or aten (LibTorch alone)")
      ->check(CLI::IsMember({"hcp_ops", "aten"}));
  app->add_option("--weights", args->weights,
                  "the precision the batch-1 kernels read the weights in: fp32 or bf16 (half the "
                  "bytes; an hcp_ops archive only; docs/benchmarks.md)")
      ->check(CLI::IsMember({"fp32", "bf16"}));
  commands.push_back({app, [args] {
    for (const auto& o : args->overrides) {
      if (!is_override(o)) {
        throw UsageError("hcp export: '" + o + "' is not a key=value override of the sampler section");
      }
    }
    // Everything that can refuse the input comes before anything is written.
    train::Checkpoint checkpoint = train::Checkpoint::open(args->checkpoint);
    const train::CheckpointInfo info = checkpoint.info();
    const bool student = info.kind == "student";
    const std::string fragment = args->sampler.empty() ? (student ? "hcp" : "ddpm") : args->sampler;
    const policy::SamplerSettings sampler = policy::sampler_from_fragment(
        fragment.find('/') == std::string::npos ? "sampler/" + fragment : fragment, args->overrides);
    train::PolicyCheckpoints sources;
    (student ? sources.student : sources.teacher) = args->checkpoint;
    const c10::Device cpu(c10::kCPU);
    const auto policy = train::load_policy(sources, sampler, cpu);
    policy->set_allow_nonfinite_obs(args->allow_nonfinite_obs);
    const models::WeightPrecision weights =
        args->weights == "bf16" ? models::WeightPrecision::bf16 : models::WeightPrecision::fp32;
    policy::set_weight_precision(policy->models(), weights);  // the eager side of the check

    const exporting::ExportedPolicy exported = exporting::export_policy(
        *policy, {fs::absolute(args->checkpoint).string(), info.kind, info.step, info.config_yaml},
        args->kernels == "aten" ? exporting::ArchiveKernels::aten
                                : exporting::ArchiveKernels::hcp_ops,
        weights);
    const fs::path out = args->out;
    exporting::save_exported_policy(exported, out);

    // The archive as a deployment loads it, against the eager policy, same noise.
    exporting::ScriptedPolicy loaded = exporting::ScriptedPolicy::load(out);
    const policy::ObsBatch obs = random_obs(*policy, 4);
    at::Generator g1 = policy::make_generator(1), g2 = policy::make_generator(1);
    const at::Tensor eager = policy->predict_action(obs, g1).action;
    const at::Tensor scripted = loaded.predict_action(obs, g2).action;
    const double diff = (eager - scripted).abs().max().item<double>();
    if (!(diff <= 1e-4)) {
      throw Error("export: " + out.string() + " differs from the eager policy by " +
                  std::to_string(diff) + " on a random batch (a bug: please report it)");
    }
    std::int64_t parameters = 0;
    for (const auto& p : loaded.module().parameters()) parameters += p.numel();
    std::printf("wrote %s: sampler %s (NFE %d), kernels %s, %lld trained tensors (%.2f M "
                "parameters), %.1f MB\n",
                out.string().c_str(), sampler.type.c_str(), loaded.nfe(),
                exporting::archive_kernels_name(exported.kernels),
                static_cast<long long>(exported.tensors), static_cast<double>(parameters) / 1e6,
                static_cast<double>(fs::file_size(out)) / 1e6);
    std::printf("checked: predict_action of the loaded archive equals the eager policy's on a "
                "random batch of 4 with the same noise (max |difference| %.3g)\n",
                diff);
    std::printf("inputs: %s; noise [%lld, B, %lld, %lld] or None\n",
                join([&] {
                  std::vector<std::string> keys;
                  for (const auto& k : policy->models().teacher->shape().obs) keys.push_back(k.name);
                  return keys;
                }(), ", ").c_str(),
                static_cast<long long>(exported.noise_draws),
                static_cast<long long>(policy->models().policy.horizon),
                static_cast<long long>(policy->models().teacher->shape().action_dim));
    return 0;
  }});
}

}  // namespace hcp::cli
