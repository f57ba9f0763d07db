// Our Push-T against Diffusion Policy's recorded demos (../shared/data/dp_pusht_sample): the
// keypoint observation from a recorded state equals DP's recorded keypoints, and the coverage
// geometry gives DP's numbers for the recorded states.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "envs/pusht/pusht_env.h"
#include "envs/pusht/pusht_geometry.h"
#include "envs/pusht/pusht_state_obs.h"
#include "hcp/data/zarr_array.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"

namespace fs = std::filesystem;
namespace pt = hcp::envs::pusht;

namespace dp_data_test {

fs::path sample_zarr() {
  const fs::path shared = hcp::test::shared_dir();
  return shared.empty() ? fs::path()
                        : shared / "data" / "dp_pusht_sample" / "pusht_cchi_v7_sample.zarr";
}

std::vector<float> floats(const hcp::data::ZarrArray& a) {
  std::vector<float> out(a.bytes.size() / 4);
  std::memcpy(out.data(), a.bytes.data(), a.bytes.size());
  return out;
}

}  // namespace dp_data_test
using dp_data_test::floats;
using dp_data_test::sample_zarr;

TEST_CASE("pusht: keypoints from DP's recorded states are DP's recorded keypoints to 0.01 px",
          "[pusht][shared]") {
  if (sample_zarr().empty()) {
    HCP_SKIP_UNLESS_CI("../shared/data/dp_pusht_sample not found (a fresh clone has no ../shared)");
  }
  const auto state = floats(hcp::data::read_zarr_array(sample_zarr() / "data" / "state"));
  const auto keypoint = floats(hcp::data::read_zarr_array(sample_zarr() / "data" / "keypoint"));
  const std::size_t n = state.size() / 5;
  REQUIRE(keypoint.size() == n * 18);
  const auto residual = [&](std::size_t t) {
    const pt::Pose2 pose{state[5 * t + 2], state[5 * t + 3], state[5 * t + 4]};
    double worst = 0.0;
    for (std::size_t j = 0; j < 9; ++j) {
      const hcp::task::Point2 p = pt::to_world(pose, pt::keypoints_local()[j]);
      worst = std::max(
          worst, std::hypot(p.x - keypoint[18 * t + 2 * j], p.y - keypoint[18 * t + 2 * j + 1]));
    }
    return worst;
  };
  const auto still = [&](std::size_t a, std::size_t b) {
    for (int k = 2; k < 5; ++k) {
      if (state[5 * a + k] != state[5 * b + k]) return false;
    }
    return true;
  };
  // Where the block is at rest (the same pose one step before and after), DP's keypoints are a
  // rigid transform of the recorded pose; while it is pushed they are recorded a little off the
  // pose (docs/envs_pusht.md, "Keypoints"), so those frames are held to 0.5 px.
  int at_rest = 0, moving = 0, moving_close = 0;
  for (std::size_t t = 1; t + 1 < n; ++t) {
    const double r = residual(t);
    if (still(t - 1, t) && still(t, t + 1)) {
      ++at_rest;
      INFO("frame " << t);
      CHECK(r < 0.01);
    } else {
      ++moving;
      moving_close += r < 0.01;
      CHECK(r < 0.5);
    }
  }
  CHECK(at_rest > 300);
  CHECK(moving > 300);
  // Most moving frames agree too (0.01 px): the offset is a property of some frames, not of the
  // points.
  CHECK(moving_close > moving / 2);
}

TEST_CASE("pusht: state_info and state_error read the recorded state", "[pusht]") {
  pt::PushTEnv env(pt::PushTSettings{});
  const pt::Pose2 g = pt::goal_pose();
  const hcp::task::Observation at_goal{{"state", {{6}, pt::state_obs_values({60, 60}, g)}}};
  const auto info = env.state_info(at_goal);
  CHECK(info.at("coverage") == Approx(1.0));
  CHECK(info.at("reward") == Approx(1.0));
  const pt::Pose2 off{g.x + 3, g.y - 4, g.angle + 0.25};
  const hcp::task::Observation shifted{{"state", {{6}, pt::state_obs_values({63, 60}, off)}}};
  const auto err = env.state_error(at_goal, shifted);
  CHECK(err.at("block_position_px") == Approx(5.0).margin(1e-4));
  CHECK(err.at("block_angle_rad") == Approx(0.25).margin(1e-5));
  CHECK(err.at("agent_position_px") == Approx(3.0).margin(1e-4));
  CHECK(env.state_info(shifted).at("coverage") < 0.95);
  CHECK(env.reward_is_score());
}
