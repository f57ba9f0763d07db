// The image observation path end to end on the real Push-T env: frames rendered by the env are
// stored as uint8 images, a teacher with DP's ResNet18-GN encoder trains on them for a few steps
// (tiny UNet, small frames) and its policy drives Push-T envs through the rollout runner.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "envs/pusht/pusht_env.h"
#include "envs/pusht/pusht_modes.h"
#include "hcp/core/runtime.h"
#include "hcp/data/dataset_file.h"
#include "hcp/eval/rollout_runner.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/policy_loader.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_training.h"

namespace fs = std::filesystem;
namespace pt = hcp::envs::pusht;
using namespace hcp;

namespace {

constexpr int kImage = 48;

pt::PushTSettings image_env() {
  pt::PushTSettings s;
  s.obs = "image";
  s.image_size = kImage;
  return s;
}

// One episode of the env driven towards a few targets, in the dataset layout: images
// [n, H, W, 3] uint8, agent_pos [n, 2], actions [n, 2].
data::Episode drive(std::uint64_t seed, int steps) {
  pt::PushTEnv env(image_env());
  task::Observation obs = env.reset(seed);
  std::vector<task::Observation> seen{obs};
  std::vector<float> actions;
  for (int k = 0; k < steps; ++k) {
    const auto& s = obs.at("state").data;
    const float tx = s[2] + 60.0f * std::cos(0.3f * k), ty = s[3] + 60.0f * std::sin(0.3f * k);
    actions.insert(actions.end(), {tx, ty});
    const task::StepResult r = env.step({tx, ty});
    seen.push_back(r.obs);
    if (r.done) break;
  }
  const std::int64_t n = static_cast<std::int64_t>(seen.size()) - 1;
  data::Episode e;
  e.actions = torch::from_blob(actions.data(), {n, 2}, torch::kFloat32).clone();
  torch::Tensor images = torch::empty({n, kImage, kImage, 3}, torch::kUInt8);
  torch::Tensor agent = torch::empty({n, 2});
  for (std::int64_t k = 0; k < n; ++k) {
    const auto& img = seen[static_cast<size_t>(k)].at("image");
    const torch::Tensor chw = torch::from_blob(const_cast<float*>(img.data.data()),
                                               {3, kImage, kImage}, torch::kFloat32);
    images[k] = (chw.permute({1, 2, 0}) * 255.0).round().to(torch::kUInt8);
    const auto& a = seen[static_cast<size_t>(k)].at("agent_pos").data;
    agent[k][0] = a[0];
    agent[k][1] = a[1];
  }
  e.obs["image"] = images;
  e.obs["agent_pos"] = agent;
  return e;
}

std::string image_teacher_yaml(const fs::path& dataset) {
  return "name: pusht_image_tiny\n"
         "runtime: {device: cpu, threads: 2, seed: 3}\n"
         "dataset: {path: '" + dataset.string() + "', obs_keys: [agent_pos, image]}\n"
         "policy:\n"
         "  horizon: 8\n"
         "  n_obs_steps: 2\n"
         "  n_action_steps: 4\n"
         "  unet: {down_dims: [16, 32], kernel_size: 3, n_groups: 4, step_embed_dim: 16}\n"
         "  encoder: {crop_height: 40, crop_width: 40, num_keypoints: 8}\n"
         "  noise_scheduler: {num_train_timesteps: 10}\n"
         "sampler: {type: ddpm}\n"
         "train: {steps: 3, batch_size: 4, lr: 1.0e-3, warmup_steps: 1, log_every: 1, "
         "checkpoint_every: 3}\n";
}

}  // namespace

TEST_CASE("push-t image policy: trains on rendered frames and acts through the runner",
          "[pusht][image][slow]") {
  test::TempDir dir;
  const fs::path dataset = dir.path() / "pusht_image.h5";
  data::DatasetMeta meta;
  meta.env = "pusht";
  data::write_dataset(dataset, {drive(1, 24), drive(2, 24)}, meta);
  {
    const data::DatasetFile file = data::DatasetFile::open(dataset);
    CHECK(file.obs_keys() == std::vector<std::string>{"agent_pos", "image"});
    CHECK(file.obs_info()[1].is_image());
    CHECK(file.obs_info()[1].step_shape == std::vector<std::int64_t>{kImage, kImage, 3});
  }

  const experiment::Experiment e =
      experiment::load_experiment_text(image_teacher_yaml(dataset), "tiny.yaml", {});
  apply_runtime(e.settings.runtime);
  const fs::path ckpt = test::train_toy_teacher(e, dir.path() / "teacher");
  REQUIRE(fs::exists(ckpt));

  auto policy = policy::load_policy({ckpt, {}}, e.settings.sampler, torch::kCPU);
  // one batched call on env frames: [B, Ta, Da], finite, inside a sane range of pixels
  pt::PushTEnv env(image_env());
  const task::Observation obs = env.reset(5);
  const auto& img = obs.at("image").data;
  const torch::Tensor frame =
      torch::from_blob(const_cast<float*>(img.data()), {1, 1, 3, kImage, kImage}).clone();
  const auto& a = obs.at("agent_pos").data;
  const torch::Tensor agent = torch::tensor({a[0], a[1]}).reshape({1, 1, 2});
  policy::ObsBatch batch{{"image", frame.expand({3, 2, 3, kImage, kImage})},
                         {"agent_pos", agent.expand({3, 2, 2})},
                         {"state", torch::zeros({3, 2, 5})}};  // extra keys are ignored
  at::Generator g = policy::make_generator(9);
  const policy::PolicyOutput out = policy->predict_action(batch, g);
  REQUIRE(out.action.sizes() == std::vector<std::int64_t>{3, 4, 2});
  CHECK(torch::isfinite(out.action).all().item<bool>());
  CHECK(out.nfe == 10);

  // the rollout runner feeds every key of the env, [B, To, ...], images included
  pt::PushTModeLabeller labeller;
  eval::RolloutTask task;
  task.make_env = [] { return std::make_unique<pt::PushTEnv>(image_env()); };
  task.labeller = &labeller;
  eval::RolloutSettings settings;
  settings.episodes = 2;
  settings.num_envs = 2;
  settings.max_steps = 12;
  settings.latency_calls = 0;
  const eval::RolloutResult result = eval::run_rollouts(task, *policy, {2, 4}, settings);
  REQUIRE(result.episodes.size() == 2);
  for (const auto& ep : result.episodes) {
    CHECK(ep.steps == 12);
    CHECK(ep.policy_calls == 3);
    CHECK(ep.observations.front().count("image") == 0);  // records keep low-dim keys only
    CHECK(ep.observations.front().count("state") == 1);
    for (const auto& act : ep.actions) {
      REQUIRE(act.size() == 2);
      CHECK(std::isfinite(act[0]));
      CHECK(std::isfinite(act[1]));
    }
  }
}
