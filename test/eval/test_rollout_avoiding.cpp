// The rollout runner on the real Avoiding env (MuJoCo): a hand-written policy that steers right
// of every cylinder must succeed in mode 23 (R1-R R2-R R3-3), one that goes straight up must
// collide with the first cylinder; figures and videos of the run are written.
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include "envs/env_registry.h"
#include "hcp/eval/rollout_metrics.h"
#include "hcp/eval/rollout_runner.h"
#include "hcp/policy/policy.h"
#ifdef HCP_WITH_OPENCV
#include <opencv2/imgcodecs.hpp>

#include "hcp/eval/rollout_figures.h"
#include "test/support/temp_dir.h"
#endif

namespace {

// Moves the commanded position toward x = lane (at most 0.0125 m per step and axis), and
// upwards once within 0.02 m of the lane. Acts on the newest observation of the history.
class LanePolicy : public hcp::policy::Policy {
 public:
  LanePolicy(double lane, int ta) : lane_(lane), ta_(ta) {}
  hcp::policy::PolicyOutput predict_action(const hcp::policy::ObsBatch& obs,
                                           at::Generator&) override {
    const torch::Tensor state = obs.at("state");  // [B, To, 4] = des_x, des_y, c_x, c_y
    REQUIRE(state.dim() == 3);
    REQUIRE(state.size(2) == 4);
    const std::int64_t B = state.size(0);
    torch::Tensor action = torch::zeros({B, ta_, 2});
    for (std::int64_t b = 0; b < B; ++b) {
      double x = state[b][-1][0].item<double>();
      for (int k = 0; k < ta_; ++k) {
        const double dx = std::clamp(lane_ - x, -0.0125, 0.0125);
        x += dx;
        action[b][k][0] = dx;
        action[b][k][1] = std::abs(lane_ - x) < 0.02 ? 0.0125 : 0.0;
      }
    }
    hcp::policy::PolicyOutput out;
    out.action = action;
    out.action_pred = action;
    out.nfe = 1;
    return out;
  }

 private:
  double lane_;
  int ta_;
};

}  // namespace

TEST_CASE("rollout runner on Avoiding: success and mode of a scripted lane, collision",
          "[eval][rollout][avoiding]") {
  const hcp::envs::EnvSettings env_settings;  // type avoiding, D3IL's defaults
  const auto labeller = hcp::envs::make_labeller(env_settings);
  hcp::eval::RolloutTask task;
  task.make_env = [&] { return hcp::envs::make_env(env_settings); };
  task.labeller = labeller.get();
  hcp::eval::RolloutSettings settings;
  settings.episodes = 3;
  settings.num_envs = 2;
  settings.video_episodes = {1};

  SECTION("right of every cylinder: mode 23") {
    LanePolicy policy(0.72, 8);
    const auto result = hcp::eval::run_rollouts(task, policy, {2, 8}, settings);
    const auto metrics = hcp::eval::summarize_rollouts(result, labeller->num_modes());
    CHECK(metrics.success_rate == 1.0);
    CHECK(metrics.diversity.distinct_modes == 1);
    CHECK(metrics.diversity.histogram[23] == 3);
    CHECK(metrics.diversity.entropy_bits == 0.0);
    for (const auto& e : result.episodes) {
      CHECK(e.mode.mode == 23);
      CHECK(e.trace.size() == static_cast<std::size_t>(e.steps) + 1);
      CHECK(e.trace.back().y > 0.35);  // past the finish line
    }
    CHECK(result.episodes[1].frames.size() == static_cast<std::size_t>(result.episodes[1].steps) + 1);
    CHECK(result.episodes[0].frames.empty());
#ifdef HCP_WITH_OPENCV
    hcp::test::TempDir dir;
    const auto env = task.make_env();
    hcp::eval::write_rollout_figure(dir.path() / "rollouts.png", *env, result, 256);
    const cv::Mat figure = cv::imread((dir.path() / "rollouts.png").string());
    CHECK(figure.cols == 256);
    const auto videos = hcp::eval::write_rollout_videos(dir.path() / "videos", result, 10.0);
    REQUIRE(videos.size() == 1);
    CHECK(videos[0].filename() == "episode_1.mp4");
    CHECK(std::filesystem::file_size(videos[0]) > 1000);
#endif
  }

  SECTION("straight up from the start: the first cylinder stops every episode") {
    LanePolicy policy(0.525, 8);
    const auto result = hcp::eval::run_rollouts(task, policy, {2, 8}, settings);
    for (const auto& e : result.episodes) {
      CHECK_FALSE(e.success);
      CHECK_FALSE(e.timed_out);
      CHECK(e.last_info.at("collision") == 1.0);
      CHECK(e.steps < 30);  // the cylinder at y = -0.10 is 0.18 m away
    }
    CHECK(hcp::eval::summarize_rollouts(result, 24).diversity.episodes == 0);
  }
}
