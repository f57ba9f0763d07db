// CTM + DSM distillation end to end on the two-mode toy task: the one-jump x0 error falls, the
// hybrid sampler from the middle of the chain keeps both modes, exact resume, NaN handling and
// bad input (mismatched teacher, wrong kind of checkpoint, wrong key).
#include <catch2/catch.hpp>

#include <torch/torch.h>

#include <map>
#include <sstream>

#include "hcp/core/error.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/diffusion_policy.h"
#include "hcp/train/distill_trainer.h"
#include "hcp/train/policy_loader.h"
#include "hcp/train/teacher_trainer.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_dataset.h"
#include "test/support/toy_training.h"

namespace fs = std::filesystem;
using namespace hcp;

namespace {

// tiny_teacher_yaml plus a small distill section.
std::string toy_yaml(const fs::path& dataset) {
  return test::tiny_teacher_yaml(dataset) +
         "distill:\n"
         "  steps: 20\n"
         "  batch_size: 32\n"
         "  lr: 1.0e-3\n"
         "  warmup_steps: 0\n"
         "  log_every: 1\n"
         "  val_every: 10\n"
         "  val_batches: 2\n"
         "  checkpoint_every: 10\n";
}

train::DistillInputs distill_inputs(const Experiment& e, const fs::path& teacher, const fs::path& run) {
  train::DistillInputs in;
  in.dataset = e.settings.dataset;
  in.policy = e.settings.policy;
  in.sampler = e.settings.sampler;
  in.distill = e.settings.distill;
  in.seed = e.settings.runtime.seed;
  in.teacher = teacher;
  in.run = RunDir{run};
  fs::create_directories(run);
  in.config_yaml = e.resolved_yaml();
  return in;
}

std::vector<std::string> metric_lines(const fs::path& run) {
  std::istringstream text(test::read_text(run / "metrics.csv"));
  std::vector<std::string> rows;
  for (std::string row; std::getline(text, row);) rows.push_back(row);
  return rows;
}

// A metrics.csv row as column -> cell, without the wall-clock steps_per_s and empty cells (the
// column order depends on which metric came first, e.g. the step-0 validation of a fresh run).
std::map<std::string, std::string> cells(const std::string& header, const std::string& line) {
  const auto split = [](const std::string& text) {
    std::vector<std::string> out;
    std::stringstream s(text);
    for (std::string c; std::getline(s, c, ',');) out.push_back(c);
    return out;
  };
  const auto names = split(header);
  const auto values = split(line);
  std::map<std::string, std::string> out;
  for (size_t i = 0; i < names.size() && i < values.size(); ++i) {
    if (names[i] != "steps_per_s" && !values[i].empty()) out[names[i]] = values[i];
  }
  return out;
}

// The teacher of test_teacher_trainer.cpp's two-mode test (1000 steps, batch 64: both modes,
// ~96 % of DDPM samples within 0.15 of one), trained once per process: the sections share it.
struct ToyTeacher {
  test::TempDir dir;
  fs::path dataset, teacher;
  ToyTeacher() {
    dataset = dir.path() / "toy.h5";
    test::write_two_mode_dataset(dataset);
    const Experiment e = load_experiment_text(
        toy_yaml(dataset), "toy.yaml",
        {"train.steps=1000", "train.checkpoint_every=1000", "train.log_every=100", "train.batch_size=64"});
    apply_runtime(e.settings.runtime);
    teacher = test::train_toy_teacher(e, dir.path() / "teacher");
  }
};

const ToyTeacher& toy_teacher() {
  static const ToyTeacher teacher;
  return teacher;
}

}  // namespace

// Slow (~30 s here, like the teacher's two-mode test): a teacher good enough to show both modes
// takes 1000 steps on this CPU.
TEST_CASE("distillation on the two-mode toy task", "[train][distill][slow]") {
  const ToyTeacher& toy = toy_teacher();
  const Experiment e = load_experiment_text(
      toy_yaml(toy.dataset), "toy.yaml",
      {"distill.steps=200", "distill.val_every=200", "distill.checkpoint_every=200", "distill.log_every=50",
       "distill.val_times=[5, 10, 15]", "sampler.type=hcp", "sampler.prefix_steps=12"});
  static const fs::path run = toy.dir.path() / "student";
  static train::DistillResult result;
  if (!fs::exists(run / "student.ckpt")) result = train::distill_student(distill_inputs(e, toy.teacher, run));
  REQUIRE(fs::exists(run / "student.ckpt"));

  SECTION("the one-jump x0 error against the ground truth falls where the hybrid sampler jumps") {
    // t = 5 and 10 bracket t_s (7 here). Higher up, L_CTM pulls the jump towards one mode and
    // away from the posterior mean that minimises this error, so it need not fall there
    // (docs/method.md, Validation); it is reported, not checked.
    REQUIRE(result.initial_val_x0_mse.size() == 3);
    REQUIRE(result.final_val_x0_mse.size() == 3);
    for (size_t j = 0; j < 3; ++j) {
      INFO("t = " << result.val_times[j] << ": " << result.initial_val_x0_mse[j] << " -> "
                  << result.final_val_x0_mse[j]);
      if (result.val_times[j] <= 10) CHECK(result.final_val_x0_mse[j] < result.initial_val_x0_mse[j]);
    }
    const auto lines = metric_lines(run);
    CHECK_THAT(lines.front(), Catch::Contains("val_x0_mse_t5") && Catch::Contains("teacher_x0_mse_t15"));
    CHECK_THAT(lines.front(), Catch::Contains("loss_ctm") && Catch::Contains("loss_dsm"));
  }
  SECTION("the hybrid sampler from the middle of the chain still produces both modes") {
    const auto policy = train::load_policy({"", run / "student.ckpt"}, e.settings.sampler, torch::kCPU);
    CHECK(policy->nfe().teacher == 12);
    CHECK(policy->nfe().student == 1);
    at::Generator g = policy::make_generator(123);
    const auto out = policy->predict_action({{"state", torch::zeros({512, 2, 1})}}, g);
    CHECK(out.nfe == 13);
    const torch::Tensor m = out.action_pred.mean({1, 2});  // per sample; the modes are -0.5, +0.5
    const double share_up = (m > 0).sum().item<double>() / static_cast<double>(m.numel());
    const double at_mode = ((m - 0.5).abs() < 0.15).logical_or((m + 0.5).abs() < 0.15).sum().item<double>() /
                           static_cast<double>(m.numel());
    INFO("share in the +0.5 mode " << share_up << ", within 0.15 of a mode " << at_mode);
    CHECK(share_up >= 0.25);
    CHECK(share_up <= 0.75);
    CHECK(at_mode >= 0.8);
  }
  SECTION("a student checkpoint pairs only with its own teacher") {
    CHECK_NOTHROW(train::load_models({toy.teacher, run / "student.ckpt"}, torch::kCPU));
    const fs::path other = test::train_toy_teacher(
        load_experiment_text(toy_yaml(toy.dataset), "toy.yaml", {"train.steps=2", "runtime.seed=5"}),
        toy.dir.path() / "other_teacher");
    CHECK_THROWS_WITH(train::load_models({other, run / "student.ckpt"}, torch::kCPU),
                      Catch::Contains("was distilled from another teacher"));
    CHECK_THROWS_WITH(train::load_models({run / "student.ckpt", ""}, torch::kCPU),
                      Catch::Contains("not a teacher"));
    CHECK_THROWS_WITH(train::load_policy({toy.teacher, ""}, e.settings.sampler, torch::kCPU),
                      Catch::Contains("needs a consistency student"));
  }
}

TEST_CASE("distillation resumes exactly and refuses bad input", "[train][distill]") {
  test::TempDir dir;
  test::write_two_mode_dataset(dir.path() / "toy.h5");
  const Experiment e = load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
                                            {"train.steps=5", "distill.target_decay=0.9", "distill.solver=heun"});
  apply_runtime(e.settings.runtime);
  const fs::path teacher = test::train_toy_teacher(e, dir.path() / "teacher");

  SECTION("resume continues with exactly the losses of an uninterrupted run") {
    train::distill_student(distill_inputs(e, teacher, dir.path() / "full"));
    const auto full = metric_lines(dir.path() / "full");
    REQUIRE(full.size() == 22);  // header + the step-0 validation + 20 steps
    auto in = distill_inputs(e, "", dir.path() / "resumed");
    in.resume_from = train::checkpoint_path(RunDir{dir.path() / "full"}, 10);
    const auto result = train::distill_student(in);
    CHECK(result.start_step == 10);
    const auto resumed = metric_lines(dir.path() / "resumed");
    REQUIRE(resumed.size() == 11);  // header + steps 11..20
    for (size_t i = 1; i < resumed.size(); ++i) {
      const auto row = cells(resumed.front(), resumed[i]);
      CHECK(row.size() >= 5);  // step, loss, loss_ctm, loss_dsm, lr (+ validation at 20)
      CHECK(row == cells(full.front(), full[11 + i]));
    }
  }
  SECTION("a diverging loss stops with the last good checkpoint") {
    const Experiment bad = load_experiment_text(
        toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
        {"distill.lr=1e30", "distill.lr_schedule=constant", "distill.checkpoint_every=1"});
    CHECK_THROWS_WITH(train::distill_student(distill_inputs(bad, teacher, dir.path() / "nan")),
                      Catch::Contains("distillation stopped at step") &&
                          Catch::Contains("last good checkpoint is"));
  }
  SECTION("a teacher of another architecture is refused before anything is written") {
    const Experiment other = load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
                                                  {"policy.unet.down_dims=[8, 16]"});
    auto in = distill_inputs(other, teacher, dir.path() / "other");
    bool opened = false;
    in.open_run = [&] { opened = true; return RunDir{dir.path() / "other"}; };
    CHECK_THROWS_WITH(train::distill_student(in), Catch::Contains("does not match the model built from the config"));
    CHECK_FALSE(opened);
  }
  SECTION("a teacher checkpoint cannot resume distillation, nor a student be a teacher") {
    auto in = distill_inputs(e, "", dir.path() / "r");
    in.resume_from = teacher;
    CHECK_THROWS_WITH(train::distill_student(in), Catch::Contains("cannot resume distillation"));
    CHECK_THROWS_WITH(train::distill_student(distill_inputs(e, "", dir.path() / "r")),
                      Catch::Contains("--teacher"));
  }
  SECTION("a wrong key is a ConfigError with the closest valid key") {
    CHECK_THROWS_AS(load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml", {"distill.alhpa=2"}),
                    ConfigError);
    CHECK_THROWS_WITH(load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml", {"distill.alhpa=2"}),
                      Catch::Contains("distill.alhpa") && Catch::Contains("alpha"));
    CHECK_THROWS_WITH(load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml", {"distill.solver=euler"}),
                      Catch::Contains("distill.solver"));
    const Experiment window = load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
                                                   {"distill.t_sampling=window"});
    CHECK_THROWS_WITH(train::distill_student(distill_inputs(window, teacher, dir.path() / "w")),
                      Catch::Contains("distill.switch_t"));
  }
}
