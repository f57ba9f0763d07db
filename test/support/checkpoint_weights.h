// The trained weights of a checkpoint, for the tests that compare two training runs (data
// parallelism over ranks, gradient shards over threads).
#pragma once

#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <vector>

#include "hcp/policy/checkpoint.h"
#include "hcp/policy/policy_loader.h"

namespace hcp::test {

/// The EMA weights, then the model's, of a teacher or student checkpoint.
inline std::vector<torch::Tensor> checkpoint_weights(const std::filesystem::path& checkpoint,
                                                     bool student) {
  policy::PolicyCheckpoints files;
  (student ? files.student : files.teacher) = checkpoint;
  policy::LoadedModels loaded = policy::load_models(files, c10::kCPU);
  torch::nn::Module& ema = student ? static_cast<torch::nn::Module&>(*loaded.models.student)
                                   : static_cast<torch::nn::Module&>(*loaded.models.teacher);
  std::vector<torch::Tensor> out;
  for (const auto& p : ema.parameters()) out.push_back(p.detach().clone());
  policy::Checkpoint::open(checkpoint).load_model(ema);
  for (const auto& p : ema.parameters()) out.push_back(p.detach().clone());
  return out;
}

/// The largest absolute difference of two weight lists of the same layout.
inline double max_difference(const std::vector<torch::Tensor>& a,
                             const std::vector<torch::Tensor>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst = std::max(worst, (a[i] - b[i]).abs().max().item<double>());
  }
  return worst;
}

}  // namespace hcp::test
