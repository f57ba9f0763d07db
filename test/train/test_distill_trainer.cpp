// Consistency distillation end to end on the two-mode toy task: one jump from 0.7 K lands on both
// modes (between the teacher's ODE ceiling and its denoiser floor), the jump approaches the
// teacher's ODE endpoint, exact resume, NaN handling and bad input (mismatched teacher, wrong
// kind of checkpoint, wrong key, no jump time).
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <map>
#include <sstream>

#include "hcp/core/error.h"
#include "hcp/core/runtime.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/policy/obs_preprocess.h"
#include "hcp/policy/policy_loader.h"
#include "hcp/train/distill_trainer.h"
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

train::DistillInputs toy_distill_inputs(const experiment::Experiment& e, const fs::path& teacher,
                                        const fs::path& run) {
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

std::vector<std::string> distill_metric_lines(const fs::path& run) {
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

// A teacher of the two-mode toy task (2000 steps, batch 64: its own ODE from t = 14 puts 98% of
// samples within 0.15 of a mode, 89% after 1000 steps), trained once per process: the test cases
// share it.
struct ToyTeacher {
  test::TempDir dir;
  fs::path dataset, teacher;
  ToyTeacher() {
    dataset = dir.path() / "toy.h5";
    test::write_two_mode_dataset(dataset);
    const experiment::Experiment e =
        experiment::load_experiment_text(toy_yaml(dataset), "toy.yaml",
                                         {"train.steps=2000", "train.checkpoint_every=2000",
                                          "train.log_every=100", "train.batch_size=64"});
    apply_runtime(e.settings.runtime);
    teacher = test::train_toy_teacher(e, dir.path() / "teacher");
  }
};

const ToyTeacher& toy_teacher() {
  static const ToyTeacher teacher;
  return teacher;
}


// Share of samples [N] (per-sample mean action) within 0.15 of a toy mode, and in the +0.5 one.
struct ModeShare {
  double at_mode = 0, upper = 0, lower = 0;
};
ModeShare mode_share(const torch::Tensor& action_pred) {
  const torch::Tensor m = action_pred.mean({1, 2});  // per sample; the modes are -0.5, +0.5
  const auto share = [&](const torch::Tensor& mask) { return mask.sum().item<double>() / static_cast<double>(m.numel()); };
  ModeShare out;
  out.upper = share((m - 0.5).abs() < 0.15);
  out.lower = share((m + 0.5).abs() < 0.15);
  out.at_mode = out.upper + out.lower;
  return out;
}

// Distils the toy teacher for a jump from t = 0.7 K (K = 20: t = 14, the hcp sampler after 5 of
// 20 steps) with `overrides`, and samples 512 actions through that jump and through the teacher's
// own bounds at the same t_s and seeds.
struct ToyDistillation {
  experiment::Experiment e;
  train::DistillResult result;
  ModeShare student, ode, denoiser;
};
ToyDistillation distill_toy(const ToyTeacher& toy, const fs::path& run, const std::vector<std::string>& overrides) {
  std::vector<std::string> all = {"distill.steps=400", "distill.val_every=200", "distill.checkpoint_every=400",
                                  "distill.log_every=50", "sampler.type=hcp", "sampler.prefix_steps=5"};
  all.insert(all.end(), overrides.begin(), overrides.end());
  ToyDistillation out{
      experiment::load_experiment_text(toy_yaml(toy.dataset), "toy.yaml", all), {}, {}, {}, {}};
  out.result = train::distill_student(toy_distill_inputs(out.e, toy.teacher, run));
  const auto sample = [&](const std::string& type) {
    policy::SamplerSettings s = out.e.settings.sampler;
    s.type = type;
    const auto policy = policy::load_policy({"", run / "student.ckpt"}, s, torch::kCPU);
    at::Generator g = policy::make_generator(123);
    return mode_share(policy->predict_action({{"state", torch::zeros({512, 2, 1})}}, g).action_pred);
  };
  out.student = sample("hcp");
  out.ode = sample("hcp_ode");
  out.denoiser = sample("hcp_denoise");
  return out;
}

}  // namespace

// Slow (~40 s here): a teacher whose own ODE lands on the modes takes 2000 steps on this CPU.
TEST_CASE("distillation on the two-mode toy task: one jump from 0.7 K lands on both modes",
          "[train][distill][slow]") {
  const ToyTeacher& toy = toy_teacher();
  static const fs::path run = toy.dir.path() / "student";
  static const ToyDistillation d = distill_toy(toy, run, {});
  REQUIRE(fs::exists(run / "student.ckpt"));

  SECTION("one jump from t = 14 puts >= 90% of samples within 0.15 of a mode, >= 30% in each") {
    INFO("student: " << d.student.at_mode << " at a mode (" << d.student.upper << " / " << d.student.lower
                     << "); teacher ODE (ceiling) " << d.ode.at_mode << "; denoiser (floor) " << d.denoiser.at_mode);
    CHECK(d.result.jump_times == std::vector<std::int64_t>{14});
    CHECK(d.student.at_mode >= 0.9);
    CHECK(d.student.upper >= 0.3);
    CHECK(d.student.lower >= 0.3);
    // The bounds bracket it: the teacher's own ODE from the same x_14 lands on the modes, its
    // one-step denoiser (the posterior mean) averages them.
    CHECK(d.ode.at_mode >= 0.9);
    CHECK(d.denoiser.at_mode < d.student.at_mode);
  }
  SECTION("the jump moves from the denoiser to the teacher's ODE endpoint") {
    REQUIRE(d.result.val_times == std::vector<std::int64_t>{14});
    REQUIRE(d.result.initial_val_ode_mse.size() == 1);
    REQUIRE(d.result.final_val_ode_mse.size() == 1);
    INFO("MSE to the ODE endpoint at t = 14: " << d.result.initial_val_ode_mse[0] << " -> "
                                               << d.result.final_val_ode_mse[0] << ", denoiser "
                                               << d.result.denoiser_ode_mse[0]);
    CHECK(d.result.final_val_ode_mse[0] < 0.5 * d.result.initial_val_ode_mse[0]);
    CHECK(d.result.final_val_ode_mse[0] < 0.5 * d.result.denoiser_ode_mse[0]);
    const auto lines = distill_metric_lines(run);
    CHECK_THAT(lines.front(), Catch::Contains("val_ode_mse_t14") && Catch::Contains("denoiser_ode_mse_t14") &&
                                  Catch::Contains("val_x0_mse_t14"));
    CHECK_THAT(lines.front(), Catch::Contains("loss_ctm") && Catch::Contains("loss_dsm"));
  }
  SECTION("a student checkpoint pairs only with its own teacher") {
    const experiment::Experiment& e = d.e;
    CHECK_NOTHROW(policy::load_models({toy.teacher, run / "student.ckpt"}, torch::kCPU));
    const fs::path other = test::train_toy_teacher(
        experiment::load_experiment_text(toy_yaml(toy.dataset), "toy.yaml",
                                         {"train.steps=2", "runtime.seed=5"}),
        toy.dir.path() / "other_teacher");
    CHECK_THROWS_WITH(policy::load_models({other, run / "student.ckpt"}, torch::kCPU),
                      Catch::Contains("was distilled from another teacher"));
    CHECK_THROWS_WITH(policy::load_models({run / "student.ckpt", ""}, torch::kCPU),
                      Catch::Contains("not a teacher"));
    CHECK_THROWS_WITH(policy::load_policy({toy.teacher, ""}, e.settings.sampler, torch::kCPU),
                      Catch::Contains("needs a consistency student"));
  }
}

// The distillation defaults before the consistency rework (configs/distill/ctm_dsm_old.yaml), on
// the same toy and budget: hidden (not run by ctest), kept to show that the mode test above fails
// on them: `build/test/hcp_tests "[.old_defaults]"` (docs/method.md has the figures).
TEST_CASE("the old distillation defaults fail the toy's mode test", "[.old_defaults]") {
  const ToyTeacher& toy = toy_teacher();
  const ToyDistillation d = distill_toy(
      toy, toy.dir.path() / "student_old",
      {"distill.targets=forward", "distill.beta=1", "distill.dsm_below=1",
       "distill.ctm_gradient=less_noisy", "distill.ode_steps=1", "distill.to_zero_share=0",
       "distill.max_gap=1", "distill.t_sampling=uniform", "distill.weighting=cout"});
  INFO("student: " << d.student.at_mode << " at a mode (" << d.student.upper << " / " << d.student.lower
                   << "); ceiling " << d.ode.at_mode << ", floor " << d.denoiser.at_mode);
  CHECK(d.student.at_mode >= 0.9);
  CHECK(d.student.upper >= 0.3);
  CHECK(d.student.lower >= 0.3);
}

TEST_CASE("distillation resumes exactly and refuses bad input", "[train][distill]") {
  test::TempDir dir;
  test::write_two_mode_dataset(dir.path() / "toy.h5");
  const experiment::Experiment e = experiment::load_experiment_text(
      toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
      {"train.steps=5", "distill.target_decay=0.9", "distill.solver=heun",
       "distill.to_zero_share=0.5", "distill.jump_times=[14, 19]", "distill.metric=pseudo_huber"});
  apply_runtime(e.settings.runtime);
  const fs::path teacher = test::train_toy_teacher(e, dir.path() / "teacher");

  SECTION("resume continues with exactly the losses of an uninterrupted run") {
    train::distill_student(toy_distill_inputs(e, teacher, dir.path() / "full"));
    const auto full = distill_metric_lines(dir.path() / "full");
    REQUIRE(full.size() == 22);  // header + the step-0 validation + 20 steps
    auto in = toy_distill_inputs(e, "", dir.path() / "resumed");
    in.resume_from = train::checkpoint_path(RunDir{dir.path() / "full"}, 10);
    const auto result = train::distill_student(in);
    CHECK(result.start_step == 10);
    const auto resumed = distill_metric_lines(dir.path() / "resumed");
    REQUIRE(resumed.size() == 11);  // header + steps 11..20
    for (size_t i = 1; i < resumed.size(); ++i) {
      const auto row = cells(resumed.front(), resumed[i]);
      CHECK(row.size() >= 5);  // step, loss, loss_ctm, loss_dsm, lr (+ validation at 20)
      CHECK(row == cells(full.front(), full[11 + i]));
    }
  }
  SECTION("a diverging loss stops with the last good checkpoint") {
    const experiment::Experiment bad =
        experiment::load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
                                         {"distill.lr=1e30", "distill.lr_schedule=constant",
                                          "distill.checkpoint_every=1", "distill.jump_times=[14]"});
    CHECK_THROWS_WITH(train::distill_student(toy_distill_inputs(bad, teacher, dir.path() / "nan")),
                      Catch::Contains("distillation stopped at step") &&
                          Catch::Contains("last good checkpoint is"));
  }
  SECTION("a teacher of another architecture is refused before anything is written") {
    const experiment::Experiment other = experiment::load_experiment_text(
        toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
        {"policy.unet.down_dims=[8, 16]", "distill.jump_times=[14]"});
    auto in = toy_distill_inputs(other, teacher, dir.path() / "other");
    bool opened = false;
    in.open_run = [&] { opened = true; return RunDir{dir.path() / "other"}; };
    CHECK_THROWS_WITH(train::distill_student(in), Catch::Contains("does not match the model built from the config"));
    CHECK_FALSE(opened);
  }
  SECTION("a teacher checkpoint cannot resume distillation, nor a student be a teacher") {
    auto in = toy_distill_inputs(e, "", dir.path() / "r");
    in.resume_from = teacher;
    CHECK_THROWS_WITH(train::distill_student(in), Catch::Contains("cannot resume distillation"));
    CHECK_THROWS_WITH(train::distill_student(toy_distill_inputs(e, "", dir.path() / "r")),
                      Catch::Contains("--teacher"));
  }
  SECTION("a wrong key is a ConfigError with the closest valid key") {
    CHECK_THROWS_AS(experiment::load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
                                                     {"distill.alhpa=2"}),
                    ConfigError);
    CHECK_THROWS_WITH(experiment::load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
                                                       {"distill.alhpa=2"}),
                      Catch::Contains("distill.alhpa") && Catch::Contains("alpha"));
    CHECK_THROWS_WITH(experiment::load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml",
                                                       {"distill.solver=euler"}),
                      Catch::Contains("distill.solver"));
    const experiment::Experiment no_jump =
        experiment::load_experiment_text(toy_yaml(dir.path() / "toy.h5"), "toy.yaml", {});
    CHECK_THROWS_WITH(
        train::distill_student(toy_distill_inputs(no_jump, teacher, dir.path() / "w")),
        Catch::Contains("distill.jump_times: empty"));
  }
}

// The one-step row on the toy (K = 20): x_19 ~ N(0, I) is relabelled along the top of the ODE to
// t_c = 14 (one teacher step: its x0_hat is the mean of the ray), then one student jump, distilled
// on the teacher's trajectories from exactly those relabelled starts.
TEST_CASE("one jump from t = K - 1 through the relabel lands on both toy modes",
          "[train][distill][slow]") {
  const ToyTeacher& toy = toy_teacher();
  const fs::path run = toy.dir.path() / "student_top";
  const experiment::Experiment e = experiment::load_experiment_text(
      toy_yaml(toy.dataset), "toy.yaml",
      {"distill.steps=400", "distill.val_every=200", "distill.checkpoint_every=400",
       "distill.log_every=50", "sampler.type=consistency", "sampler.relabel_to=14"});
  const train::DistillResult result =
      train::distill_student(toy_distill_inputs(e, toy.teacher, run));
  CHECK(result.jump_times == std::vector<std::int64_t>{14});
  CHECK(result.trajectories == 4096);
  const auto sample = [&](const std::string& type, std::int64_t relabel_to) {
    policy::SamplerSettings s = e.settings.sampler;
    s.type = type;
    s.prefix_steps.steps = 0;
    s.relabel_to = relabel_to;
    const auto policy = policy::load_policy({"", run / "student.ckpt"}, s, torch::kCPU);
    at::Generator g = policy::make_generator(321);
    return std::make_pair(
        policy->nfe().total(),
        mode_share(policy->predict_action({{"state", torch::zeros({512, 2, 1})}}, g).action_pred));
  };
  const auto [nfe, student] = sample("consistency", 14);
  const auto ceiling = sample("hcp_ode", -1).second;     // the teacher's DDIM from x_19
  const auto relabelled = sample("hcp_ode", 14).second;  // ... from the relabelled x_14
  const auto floor = sample("hcp_denoise", -1).second;   // its x0_hat at t = 19
  INFO("student " << student.at_mode << " (" << student.upper << " / " << student.lower
                  << "), ceiling " << ceiling.at_mode << ", relabelled ceiling "
                  << relabelled.at_mode << ", floor " << floor.at_mode);
  CHECK(nfe == 2);  // the relabel's teacher step and the jump
  CHECK(student.at_mode >= 0.9);
  CHECK(student.upper >= 0.3);
  CHECK(student.lower >= 0.3);
  CHECK(relabelled.at_mode >= 0.9);
  CHECK(floor.at_mode < 0.5);

  SECTION("a sampler that jumps from times the student was not trained for is named") {
    const policy::Checkpoint ckpt = policy::Checkpoint::open(run / "student.ckpt");
    CHECK(train::untrained_jump_times(ckpt.info().config_yaml, "student.ckpt", {14, 11, 19, 5}) ==
          std::vector<std::int64_t>{19, 5});
  }
}

TEST_CASE("distillation's new settings are range-checked", "[train][distill]") {
  const auto load = [](const std::string& o) {
    return experiment::load_experiment_text(toy_yaml("toy.h5"), "toy.yaml", {o});
  };
  CHECK_THROWS_WITH(load("distill.trajectories=0"), Catch::Contains("distill.trajectories"));
  CHECK_THROWS_WITH(load("distill.trajectory_batch=0"),
                    Catch::Contains("distill.trajectory_batch"));
  CHECK_THROWS_WITH(load("distill.targets=cached"), Catch::Contains("distill.targets"));
  CHECK_THROWS_WITH(load("sampler.relabel_to=-2"), Catch::Contains("sampler.relabel_to"));
  const experiment::Experiment no_loss = load("distill.alpha=0");
  CHECK_THROWS_WITH(train::validate_distill_settings(no_loss.settings.distill, 20),
                    Catch::Contains("distill.alpha"));
}
