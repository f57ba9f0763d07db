// The tiny experiment files the training and CLI tests share: one policy block (horizon 8, To 2,
// Ta 4, UNet [16, 32], K = 20) and the train / distill budgets that keep a run to seconds.
// Torch-free.
#pragma once

#include <filesystem>
#include <string>

namespace hcp::test {

/// The `policy:` block of every tiny experiment.
inline std::string tiny_policy_yaml() {
  return "policy:\n"
         "  horizon: 8\n"
         "  n_obs_steps: 2\n"
         "  n_action_steps: 4\n"
         "  unet: {down_dims: [16, 32], kernel_size: 3, n_groups: 4, step_embed_dim: 16}\n"
         "  noise_scheduler: {num_train_timesteps: 20}\n";
}

/// A tiny teacher config on `dataset`.
inline std::string tiny_teacher_yaml(const std::filesystem::path& dataset, const std::string& extra = "") {
  return "name: tiny\n"
         "runtime: {device: cpu, threads: 1, seed: 1}\n"
         "dataset: {path: '" + dataset.string() + "'}\n" +
         tiny_policy_yaml() +
         "train:\n"
         "  steps: 20\n"
         "  batch_size: 32\n"
         "  lr: 3.0e-3\n"
         "  warmup_steps: 5\n"
         "  log_every: 1\n"
         "  checkpoint_every: 10\n" + extra;
}

/// A tiny `hcp run` experiment on Avoiding (4 expert demos, 6 teacher and 4 distillation steps,
/// run folders under ./runs); `rest` adds its eval, tasks, methods (and sweep), last.
inline std::string tiny_avoiding_pipeline_yaml(const std::string& name, const std::string& rest) {
  return "name: " + name + "\n"
         "runtime: {device: cpu, threads: 1, seed: 1}\n"
         "run: {root: runs}\n"
         "env: {type: avoiding}\n"
         "collect: {episodes: 4, seed: 3}\n"
         "dataset: {obs_keys: [state]}\n" +
         tiny_policy_yaml() +
         "train: {steps: 6, batch_size: 16, lr: 3.0e-3, warmup_steps: 2, log_every: 1, "
         "checkpoint_every: 3}\n"
         "distill: {steps: 4, batch_size: 16, warmup_steps: 1, log_every: 1, val_every: 2, "
         "checkpoint_every: 2}\n" + rest;
}

}  // namespace hcp::test
