// `hcp export` as a user runs it: a student checkpoint becomes policy.pt for each sampler, checked
// against the eager policy; a teacher checkpoint exports ddpm / ddim; bad input gets one line and
// writes nothing.
#include <catch2/catch.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "hcp/core/runtime.h"
#include "hcp/experiment/experiment_settings.h"
#include "hcp/exporting/scripted_policy.h"
#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/toy_dataset.h"
#include "test/support/toy_training.h"

namespace fs = std::filesystem;
using namespace hcp::test;

TEST_CASE("hcp export writes a checked TorchScript policy and refuses bad input", "[cli][export]") {
  const fs::path repo = HCP_SOURCE_DIR;
  TempDir dir;
  hcp::test::write_two_mode_dataset(dir.path() / "toy.h5");
  const fs::path yaml = dir.write("toy.yaml", hcp::test::tiny_teacher_yaml(dir.path() / "toy.h5") +
                                                  "run: {root: '" + (dir.path() / "runs").string() + "'}\n"
                                                  "distill: {steps: 2, batch_size: 16, log_every: 1, val_every: 2, val_batches: 1, jump_times: [14, 19]}\n");
  const hcp::experiment::Experiment e =
      hcp::experiment::load_experiment(yaml.string(), {"train.steps=3"});
  hcp::apply_runtime(e.settings.runtime);
  const fs::path teacher = hcp::test::train_toy_teacher(e, dir.path() / "teacher");
  const auto distilled = run_hcp("distill '" + yaml.string() + "' --teacher '" + teacher.string() + "'", repo);
  INFO(distilled.err);
  REQUIRE(distilled.exit_code == 0);
  const fs::path student = fs::path(distilled.out.substr(0, distilled.out.find('\n'))) / "student.ckpt";
  REQUIRE(fs::exists(student));

  const std::string out = (dir.path() / "policy.pt").string();
  const auto r = run_hcp("export '" + student.string() + "' --sampler hcp prefix_steps=5 --out '" + out + "'", repo);
  INFO(r.out << r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("wrote " + out + ": sampler hcp (NFE 6)"));
  CHECK_THAT(r.out, Catch::Contains("equals the eager policy's on a random batch"));
  CHECK(fs::exists(out));
  // The default for a student is hcp; a teacher checkpoint exports its own chain.
  const auto chain = run_hcp(
      "export '" + student.string() +
          "' --sampler hcp_chain prefix_steps=5 hcp_chain.chain_times=[10,3] --out '" + out + "'",
      repo);
  CHECK(chain.exit_code == 0);
  const auto from_teacher = run_hcp("export '" + teacher.string() + "' --sampler ddim num_inference_steps=4 --out '" +
                                    (dir.path() / "teacher.pt").string() + "'", repo);
  INFO(from_teacher.err);
  CHECK(from_teacher.exit_code == 0);
  CHECK_THAT(from_teacher.out, Catch::Contains("sampler ddim (NFE 4)"));
  // --allow-nonfinite-obs: the archive passes NaN observations on (metadata says so).
  const fs::path allowing = dir.path() / "allowing.pt";
  const auto allow = run_hcp("export '" + student.string() +
                                 "' --sampler hcp prefix_steps=5 --allow-nonfinite-obs --out '" +
                                 allowing.string() + "'",
                             repo);
  INFO(allow.err);
  REQUIRE(allow.exit_code == 0);
  CHECK(nlohmann::json::parse(hcp::exporting::ScriptedPolicy::load(allowing)
                                  .metadata_json())["allow_nonfinite_obs"] == true);
  CHECK(nlohmann::json::parse(
            hcp::exporting::ScriptedPolicy::load(out).metadata_json())["allow_nonfinite_obs"] ==
        false);

  // Bad input: one line, exit 2 for a bad request, 1 for a bad file; nothing written.
  const std::string fresh = (dir.path() / "fresh.pt").string();
  struct Bad {
    std::string args;
    int exit_code;
    std::string fragment;
  };
  const std::string s = "'" + student.string() + "'";
  const std::vector<Bad> bad{
      {"'" + teacher.string() + "' --sampler hcp", 2, "needs a consistency student"},
      {s + " prefix_steps=auto", 2, "prefix_steps: auto"},
      {s + " --sampler fast", 2, "sampler/fast"},
      {s + " prefix_step=3", 2, "prefix_step"},
      {"'" + (dir.path() / "gone.ckpt").string() + "'", 1, "gone.ckpt"}};
  for (const Bad& b : bad) {
    const auto result = run_hcp("export " + b.args + " --out '" + fresh + "'", repo);
    INFO(b.args);
    CHECK(result.exit_code == b.exit_code);
    check_one_line_error(result, b.fragment);
  }
  CHECK_FALSE(fs::exists(fresh));
  // As every artifact, the archive's folder is made when missing.
  const auto new_folder = run_hcp("export '" + student.string() + "' prefix_steps=5 --out '" +
                                  (dir.path() / "deploy" / "p.pt").string() + "'", repo);
  CHECK(new_folder.exit_code == 0);
  CHECK(fs::exists(dir.path() / "deploy" / "p.pt"));
}
