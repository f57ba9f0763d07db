// DP's sequence sampler semantics: window starts, edge padding, obs/action slices, splits.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <vector>

#include "hcp/data/sequence_sampler.h"

using namespace hcp::data;

namespace {

// Episode e, step t: action = 100 e + t, obs = 1000 + 100 e + t (2 dims: v and -v).
Episode make_episode(int e, int n) {
  Episode episode;
  const auto t = torch::arange(n, torch::kFloat32);
  episode.actions = (100.0f * e + t).reshape({n, 1});
  const auto v = 1000.0f + 100.0f * e + t;
  episode.obs["state"] = torch::stack({v, -v}, 1);
  return episode;
}

std::vector<float> column(const at::Tensor& x) {
  const auto c = x.reshape({x.size(0), -1}).select(1, 0).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

}  // namespace

TEST_CASE("window indices follow DP's create_indices", "[sampler]") {
  // n = 10, T = 4, pad_before = 1, pad_after = 2: starts -1..8 -> 10 windows.
  const auto w = make_windows({10}, {0}, 4, 1, 2);
  REQUIRE(w.size() == 10);
  // {buffer_start, buffer_end, sample_start, sample_end} of a window
  const auto spans = [&](size_t i) {
    return std::vector<int64_t>{w[i].buffer_start, w[i].buffer_end, w[i].sample_start,
                                w[i].sample_end};
  };
  CHECK(spans(0) == std::vector<int64_t>{0, 3, 1, 4});   // s = -1: frames [0, 3) at [1, 4)
  CHECK(spans(4) == std::vector<int64_t>{3, 7, 0, 4});   // s = 3: fully inside
  CHECK(spans(9) == std::vector<int64_t>{8, 10, 0, 2});  // s = 8: frames [8, 10) at [0, 2)
}

TEST_CASE("samples repeat the first and last frame at both episode edges", "[sampler]") {
  std::vector<Episode> episodes{make_episode(0, 12), make_episode(1, 10)};
  SequenceSettings s;
  s.horizon = 6;
  s.n_obs_steps = 2;
  s.n_action_steps = 3;  // pad_before 1, pad_after 2
  const SequenceSampler sampler(episodes, {}, s);
  // Episode 0: starts -1..8 (10 windows); episode 1: -1..6 (8 windows).
  REQUIRE(sampler.size() == 18);

  const auto first = sampler.get(0);  // s = -1 in episode 0
  CHECK(column(first.action) == std::vector<float>{0, 0, 1, 2, 3, 4});
  CHECK(first.obs.at("state").sizes() == std::vector<int64_t>{2, 2});
  CHECK(column(first.obs.at("state")) == std::vector<float>{1000, 1000});
  CHECK(first.obs.at("state")[1][1].item<float>() == -1000.0f);

  const auto last0 = sampler.get(9);  // s = 8 in episode 0 (n = 12): frames 8..11, then 11, 11
  CHECK(column(last0.action) == std::vector<float>{8, 9, 10, 11, 11, 11});
  CHECK(column(last0.obs.at("state")) == std::vector<float>{1008, 1009});

  const auto first1 = sampler.get(10);  // s = -1 in episode 1: never reads episode 0
  CHECK(column(first1.action) == std::vector<float>{100, 100, 101, 102, 103, 104});
  const auto last1 = sampler.get(17);  // s = 6 in episode 1 (n = 10)
  CHECK(column(last1.action) == std::vector<float>{106, 107, 108, 109, 109, 109});
}

TEST_CASE("batches stack samples as [B, To, D] and [B, T, Da]", "[sampler]") {
  std::vector<Episode> episodes{make_episode(0, 20), make_episode(1, 20), make_episode(2, 20)};
  const SequenceSampler sampler(episodes, {0, 2}, SequenceSettings{});  // T 16, To 2, Ta 8
  // starts -1..11 per episode = 13 windows each
  REQUIRE(sampler.size() == 26);
  const auto batch = sampler.batch({0, 13, 25});
  CHECK(batch.action.sizes() == std::vector<int64_t>{3, 16, 1});
  CHECK(batch.obs.at("state").sizes() == std::vector<int64_t>{3, 2, 2});
  CHECK(batch.action[1][1][0].item<float>() == 200.0f);  // window 13 = episode 2, s = -1
  CHECK(batch.action[2][15][0].item<float>() == 219.0f);  // window 25 = episode 2, s = 11
  const auto single = sampler.get(13);
  CHECK(torch::equal(single.action, batch.action[1]));
  CHECK_THROWS(sampler.batch({26}));
}

TEST_CASE("invalid horizons are rejected", "[sampler]") {
  std::vector<Episode> episodes{make_episode(0, 20)};
  SequenceSettings s;
  s.horizon = 8;
  s.n_obs_steps = 2;
  s.n_action_steps = 8;  // To - 1 + Ta = 9 > T
  CHECK_THROWS_WITH(SequenceSampler(episodes, {}, s), Catch::Contains("To - 1 + Ta <= T"));
}

TEST_CASE("episode split: DP's validation count, disjoint, deterministic in the seed", "[sampler]") {
  const auto a = split_episodes(20, 0.1, -1, 7);
  CHECK(a.val.size() == 2);  // round(20 * 0.1)
  CHECK(a.train.size() == 18);
  for (int v : a.val) CHECK(std::find(a.train.begin(), a.train.end(), v) == a.train.end());
  const auto b = split_episodes(20, 0.1, -1, 7);
  CHECK(a.val == b.val);
  bool any_different = false;
  for (std::uint64_t seed = 8; seed < 20 && !any_different; ++seed) {
    any_different = split_episodes(20, 0.1, -1, seed).val != a.val;
  }
  CHECK(any_different);
  CHECK(split_episodes(5, 0.0, -1, 0).val.empty());
  CHECK(split_episodes(3, 0.9, -1, 0).val.size() == 2);   // at most n - 1
  CHECK(split_episodes(10, 0.01, -1, 0).val.size() == 1); // at least 1
  const auto limited = split_episodes(20, 0.1, 5, 7);
  CHECK(limited.train.size() == 5);
  CHECK(limited.val == a.val);  // max_train_episodes never moves validation episodes
}
