// Teacher training end to end on a toy two-mode task: both modes generated, exact resume,
// NaN handling, bad checkpoints.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <fstream>
#include <limits>

#include "hcp/core/error.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/checkpoint.h"
#include "hcp/policy/hybrid_policy.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/train/teacher_trainer.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_dataset.h"
#include "test/support/toy_training.h"
#include "test/support/zip_bytes.h"

namespace fs = std::filesystem;
using namespace hcp;

namespace {

// The tiny teacher experiment on the two-mode toy dataset `dir`/toy.h5 (written when absent),
// with `overrides`; its runtime settings applied.
experiment::Experiment toy_teacher(const fs::path& dir, const std::vector<std::string>& overrides) {
  if (!fs::exists(dir / "toy.h5")) test::write_two_mode_dataset(dir / "toy.h5");
  experiment::Experiment e = experiment::load_experiment_text(
      test::tiny_teacher_yaml(dir / "toy.h5"), "toy.yaml", overrides);
  apply_runtime(e.settings.runtime);
  return e;
}

std::vector<std::string> metric_lines(const fs::path& run) {
  std::ifstream in(run / "metrics.csv");
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Drops the steps_per_s column (wall-clock) so rows can be compared exactly.
std::string without_rate(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream s(line);
  for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
  return cells.size() >= 3 ? cells[0] + "," + cells[1] + "," + cells[2] : line;
}

}  // namespace

TEST_CASE("a tiny teacher learns both modes of a two-mode toy task", "[train][slow]") {
  test::TempDir dir;
  const experiment::Experiment e =
      toy_teacher(dir.path(), {"train.steps=1000", "train.checkpoint_every=1000",
                               "train.log_every=100", "train.batch_size=64"});
  const auto result = train::train_teacher(hcp::test::toy_teacher_inputs(e, dir.path() / "run"));
  REQUIRE(fs::exists(dir.path() / "run" / "teacher.ckpt"));
  CHECK(result.steps == 1000);

  policy::Checkpoint checkpoint = policy::Checkpoint::open(dir.path() / "run" / "teacher.ckpt");
  const policy::PolicyShape shape = policy::policy_shape_from_json(checkpoint.info().shape_json);
  policy::DiffusionModel model(shape, e.settings.policy);
  checkpoint.load_ema(*model);
  policy::SamplerModels models;
  models.teacher = model;
  models.policy = e.settings.policy;
  policy::HybridPolicy teacher(models, checkpoint.normalizer(), e.settings.sampler);
  at::Generator g = policy::make_generator(123);
  const auto out = teacher.predict_action({{"state", torch::zeros({512, 2, 1})}}, g);
  CHECK(out.nfe == 20);
  REQUIRE(out.action.sizes() == std::vector<int64_t>{512, 4, 1});
  CHECK(out.action_pred.sizes() == std::vector<int64_t>{512, 8, 1});
  const auto mean = out.action_pred.mean({1, 2});
  const double upper = (mean > 0).to(torch::kFloat64).mean().item<double>();
  const double near_a_mode = ((mean.abs() - 0.5).abs() < 0.15).to(torch::kFloat64).mean().item<double>();
  INFO("share of samples in the +0.5 mode: " << upper << ", near a mode: " << near_a_mode);
  CHECK(upper >= 0.25);
  CHECK(upper <= 0.75);
  CHECK(near_a_mode >= 0.8);
}

TEST_CASE("resuming from a checkpoint continues with exactly the same losses", "[train]") {
  test::TempDir dir;
  const experiment::Experiment e = toy_teacher(dir.path(), {});
  train::train_teacher(hcp::test::toy_teacher_inputs(e, dir.path() / "full"));
  const auto full = metric_lines(dir.path() / "full");
  REQUIRE(full.size() == 21);  // header + 20 steps

  auto in = hcp::test::toy_teacher_inputs(e, dir.path() / "resumed");
  in.resume_from = train::checkpoint_path(RunDir{dir.path() / "full"}, 10);
  REQUIRE(fs::exists(in.resume_from));
  const auto result = train::train_teacher(in);
  CHECK(result.start_step == 10);
  const auto resumed = metric_lines(dir.path() / "resumed");
  REQUIRE(resumed.size() == 11);  // header + steps 11..20
  for (size_t i = 1; i < resumed.size(); ++i) {
    CHECK(without_rate(resumed[i]) == without_rate(full[10 + i]));
  }
  // keep_last = 2: only the two newest checkpoints remain.
  CHECK(fs::exists(train::checkpoint_path(RunDir{dir.path() / "full"}, 20)));
  CHECK(fs::exists(train::checkpoint_path(RunDir{dir.path() / "full"}, 10)));
}

TEST_CASE("a diverging loss stops training and keeps the last good checkpoint", "[train]") {
  test::TempDir dir;
  const experiment::Experiment e =
      toy_teacher(dir.path(), {"train.lr=1e30", "train.lr_schedule=constant",
                               "train.warmup_steps=0", "train.checkpoint_every=1"});
  const fs::path run = dir.path() / "run";
  try {
    train::train_teacher(hcp::test::toy_teacher_inputs(e, run));
    FAIL("expected training to stop");
  } catch (const Error& error) {
    const std::string message = error.what();
    INFO(message);
    CHECK_THAT(message, Catch::Contains("training stopped at step") && Catch::Contains("the loss is"));
    CHECK_THAT(message, Catch::Contains("last good checkpoint is"));
    const auto last = train::find_checkpoint(run);
    CHECK_THAT(message, Catch::Contains(last.string()));
    // The kept checkpoint is readable and finite.
    policy::Checkpoint checkpoint = policy::Checkpoint::open(last);
    policy::DiffusionModel model(policy::policy_shape_from_json(checkpoint.info().shape_json),
                                 e.settings.policy);
    checkpoint.load_model(*model);
    for (const auto& p : model->parameters()) CHECK(torch::isfinite(p).all().item<bool>());
  }
}

TEST_CASE("bad checkpoints are refused with what is wrong", "[train][checkpoint]") {
  test::TempDir dir;
  const experiment::Experiment e = toy_teacher(dir.path(), {"train.steps=10"});
  train::train_teacher(hcp::test::toy_teacher_inputs(e, dir.path() / "run"));
  const fs::path good = dir.path() / "run" / "teacher.ckpt";

  SECTION("a model of another size") {
    const experiment::Experiment other = toy_teacher(dir.path(), {"policy.unet.down_dims=[8, 16]"});
    auto in = hcp::test::toy_teacher_inputs(other, dir.path() / "other");
    in.resume_from = good;
    CHECK_THROWS_WITH(train::train_teacher(in),
                      Catch::Contains("does not match the model built from the config") &&
                          Catch::Contains("has shape"));
  }
  SECTION("a truncated file") {
    const auto size = fs::file_size(good);
    fs::copy_file(good, dir.path() / "cut.ckpt");
    fs::resize_file(dir.path() / "cut.ckpt", size / 2);
    CHECK_THROWS_WITH(policy::Checkpoint::open(dir.path() / "cut.ckpt"),
                      Catch::Contains("cut.ckpt: not a readable checkpoint"));
  }
  SECTION("not a checkpoint") {
    const auto junk = dir.write("junk.ckpt", "hello");
    CHECK_THROWS_WITH(policy::Checkpoint::open(junk), Catch::Contains("junk.ckpt"));
    CHECK_THROWS_WITH(policy::Checkpoint::open(dir.path() / "none.ckpt"),
                      Catch::Contains("not found"));
  }
  SECTION("NaN weights") {
    torch::nn::Linear saved(3, 2), loaded(3, 2);
    {
      torch::NoGradGuard no_grad;
      saved->weight[1][2] = std::numeric_limits<float>::quiet_NaN();
    }
    policy::PolicyShape shape;
    shape.obs.push_back({"state", models::ObsKeyType::LowDim, {3}});
    shape.action_dim = 2;
    const data::Normalizer normalizer = policy::identity_normalizer(shape);
    policy::CheckpointContents contents;
    contents.model = saved.get();
    contents.normalizer = &normalizer;
    policy::save_checkpoint(dir.path() / "nan.ckpt", contents, {});
    auto checkpoint = policy::Checkpoint::open(dir.path() / "nan.ckpt");
    const torch::Tensor before = loaded->weight.clone();
    CHECK_THROWS_WITH(checkpoint.load_model(*loaded),
                      (dir.path() / "nan.ckpt").string() +
                          ": 'model.weight' hold NaN or Inf values: the file is corrupt or was "
                          "saved from a diverged run");
    CHECK(torch::equal(loaded->weight, before));  // the NaN never reached the model
  }
  SECTION("a valid zip whose tensor data is corrupted") {
    // Flip bytes in the middle of the largest tensor record, leaving the zip structure intact
    // (LibTorch's reader does not check the records' CRC-32, so only our digests notice).
    const std::string bytes = test::read_text(good);
    const std::size_t target = test::middle_of_largest_record(bytes, "/data/");
    REQUIRE(target != std::string::npos);
    const auto bad = dir.write("flipped.ckpt", test::flipped(bytes, target));
    const experiment::Experiment same = toy_teacher(dir.path(), {"train.steps=12"});
    auto in = hcp::test::toy_teacher_inputs(same, dir.path() / "resumed");
    in.resume_from = bad;
    CHECK_THROWS_WITH(train::train_teacher(in),
                      Catch::Contains("flipped.ckpt: ") && Catch::Contains("corrupt"));
  }
  SECTION("resuming from a run folder picks its newest checkpoint") {
    CHECK(train::find_checkpoint(dir.path() / "run") ==
          train::checkpoint_path(RunDir{dir.path() / "run"}, 10));
  }
}
