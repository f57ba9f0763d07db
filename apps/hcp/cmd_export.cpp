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
#include "hcp/exporting/archive_check.h"
#include "hcp/exporting/policy_export.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/policy/policy_loader.h"
#include "hcp/policy/sampler.h"
#include "hcp/policy/sampler_fragment.h"

namespace fs = std::filesystem;

namespace hcp::cli {
namespace {

struct ExportArgs {
  std::string checkpoint;
  std::string sampler;
  std::vector<std::string> overrides;
  std::string out;
  bool allow_nonfinite_obs = false;
  std::string kernels = "hcp_ops";
  std::string weights = "fp32";
};

void add_export_options(CLI::App& app, ExportArgs& args) {
  app.add_option("checkpoint", args.checkpoint,
                 "a student checkpoint (hcp distill) or a teacher checkpoint (hcp train)")
      ->required();
  app.add_option("overrides", args.overrides, "key=value overrides of the sampler section");
  app.add_option("--sampler", args.sampler,
                 "configs/sampler/ fragment: " + join(policy::sampler_fragments(), ", ") +
                     " (default: hcp for a student checkpoint, ddpm for a teacher's)");
  app.footer("Sampler types (sampler.type):\n" + policy::sampler_registry().help());
  app.add_option("--out", args.out, "the archive to write, e.g. policy.pt")->required();
  app.add_flag("--allow-nonfinite-obs", args.allow_nonfinite_obs,
               "the archive passes NaN/Inf observations to the networks (runtime."
               "allow_nonfinite_obs); without it they are refused with the key and the index");
  app.add_option("--kernels", args.kernels,
                 "the archive's operators: hcp_ops (hcp's kernels, as fast as eager; the archive "
                 "needs libhcp_ops.so where it is loaded) or aten (LibTorch alone)")
      ->check(CLI::IsMember({"hcp_ops", "aten"}));
  app.add_option("--weights", args.weights,
                 "the precision the batch-1 kernels read the weights in: fp32 or bf16 (half the "
                 "bytes; an hcp_ops archive only; docs/benchmarks.md)")
      ->check(CLI::IsMember({"fp32", "bf16"}));
}

}  // namespace

void add_export_command(CLI::App& root, Commands& commands) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* app = root.add_subcommand(
      "export",
      "Export a trained policy with one sampler as a TorchScript archive "
      "(predict_action(obs, noise) -> [B, Ta, Da]) for C++ or Python deployment");
  add_export_options(*app, *args);
  commands.push_back({app, [args] {
    for (const auto& o : args->overrides) {
      if (!is_override(o)) {
        throw UsageError("hcp export: '" + o + "' is not a key=value override of the sampler section");
      }
    }
    // Everything that can refuse the input comes before anything is written.
    policy::Checkpoint checkpoint = policy::Checkpoint::open(args->checkpoint);
    const policy::CheckpointInfo info = checkpoint.info();
    const bool student = info.kind == "student";
    const std::string fragment = args->sampler.empty() ? (student ? "hcp" : "ddpm") : args->sampler;
    const policy::SamplerSettings sampler = policy::sampler_from_fragment(
        fragment.find('/') == std::string::npos ? "sampler/" + fragment : fragment, args->overrides);
    policy::PolicyCheckpoints sources;
    (student ? sources.student : sources.teacher) = args->checkpoint;
    const c10::Device cpu(c10::kCPU);
    const auto policy = policy::load_policy(sources, sampler, cpu);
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
    const exporting::ArchiveCheck check = exporting::check_archive(*policy, out);
    std::printf(
        "wrote %s: sampler %s (NFE %d), kernels %s, %lld trained tensors (%.2f M "
        "parameters), %.1f MB\n",
        out.string().c_str(), sampler.type.c_str(), check.nfe,
        exporting::archive_kernels_name(exported.kernels), static_cast<long long>(exported.tensors),
        static_cast<double>(check.parameters) / 1e6, static_cast<double>(fs::file_size(out)) / 1e6);
    std::printf(
        "checked: predict_action of the loaded archive equals the eager policy's on a "
        "random batch of %lld with the same noise (max |difference| %.3g)\n",
        static_cast<long long>(check.batch), check.max_difference);
    std::printf("inputs: %s; noise [%lld, B, %lld, %lld] or None\n",
                join(check.obs_keys, ", ").c_str(), static_cast<long long>(exported.noise_draws),
                static_cast<long long>(policy->models().policy.horizon),
                static_cast<long long>(policy->models().teacher->shape().action_dim));
    return 0;
  }});
}

}  // namespace hcp::cli
