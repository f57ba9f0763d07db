// `hcp run` as a user runs it: a tiny Avoiding experiment through every stage (expert demos,
// teacher, student, evaluations, report), then the cache: a rerun reuses everything and prints
// the same table, a changed distill section retrains only the student, an interrupted stage
// resumes, --force redoes a stage, and bad input fails before anything is written.
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/tiny_configs.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

const std::string kTinyExperiment = hcp::test::tiny_avoiding_pipeline_yaml(
    "tiny_pipeline",
    "description: every stage on tiny sizes\n"
    "eval: {episodes: 3, num_envs: 2, max_steps: 12, seed: 5, latency_calls: 2}\n"
    "tasks: [{name: Avoiding-Sim}]\n"
    "methods:\n"
    "  - {name: DP-ddpm, set: {sampler: {type: ddpm, num_inference_steps: 0}}}\n"
    "  - {name: DP-ddim, set: {sampler: {type: ddim, num_inference_steps: 4}}}\n"
    "  - {name: HCP, set: {sampler: {type: hcp, prefix_steps: 5}}}\n"
    "sweep: {method: HCP, sampler.prefix_steps: [0, 10]}\n");

std::string stage_state(const std::string& err, const std::string& stage) {
  const size_t at = err.rfind(stage + ": ");
  if (at == std::string::npos) return "";
  const size_t start = at + stage.size() + 2;
  return err.substr(start, err.find_first_of(" \n", start) - start);
}

}  // namespace

// The tiny experiment's first run and its rerun, once per process. Catch runs a test case once
// per SECTION, so each section below gets its own copy of this folder instead of a new run.
struct TinyRun {
  TempDir dir;
  ProcessResult first, second;
};

const TinyRun& tiny_run() {
  static const std::unique_ptr<TinyRun> run = [] {
    auto r = std::make_unique<TinyRun>();
    r->dir.write("e.yaml", kTinyExperiment);
    r->first = run_hcp("run e.yaml", r->dir.path());
    if (r->first.exit_code == 0) r->second = run_hcp("run e.yaml", r->dir.path());
    return r;
  }();
  return *run;
}

TEST_CASE("hcp run: every stage of a tiny experiment, then a rerun reuses all of them",
          "[cli][run]") {
  const TinyRun& base = tiny_run();
  const ProcessResult& first = base.first;
  const ProcessResult& second = base.second;
  INFO(first.err);
  REQUIRE(first.exit_code == 0);
  REQUIRE(second.exit_code == 0);
  TempDir dir;
  fs::copy(base.dir.path(), dir.path(), fs::copy_options::recursive);
  const fs::path folder = dir.path() / "runs" / "tiny_pipeline";
  CHECK_THAT(first.err, Catch::Contains("[1/8] Avoiding-Sim: dataset"));
  CHECK_THAT(first.err, Catch::Contains("[8/8] Avoiding-Sim: eval HCP sampler.prefix_steps=10"));
  CHECK_THAT(first.out, Catch::Contains("8 stage(s) ran, 0 cached"));
  // The table names every method and the task; the sweep its values.
  for (const char* m : {"| DP-ddpm | 20 |", "| DP-ddim | 4 |", "| HCP | 6 |"}) {
    CHECK_THAT(first.out, Catch::Contains(m));
  }
  CHECK_THAT(first.out, Catch::Contains("Avoiding-Sim Acc."));
  CHECK_THAT(first.out, Catch::Contains("| sampler.prefix_steps |"));
  for (const char* f :
       {"results.csv", "results.md", "results.tex", "sweep.csv", "sweep.md", "report.md",
        "config.yaml", "log.txt", "figures/sweep_avoiding-sim.png",
        "figures/training_avoiding-sim.png", "figures/rollouts_avoiding-sim_hcp.png"}) {
    CHECK(fs::is_regular_file(folder / f));
  }
  CHECK_THAT(read_text(folder / "results.tex"), Catch::Contains("\\toprule"));
  const std::string report = read_text(folder / "report.md");
  CHECK_THAT(report, Catch::Contains("## Resolved configuration"));
  CHECK_THAT(report, Catch::Contains("figures/rollouts_avoiding-sim_dp-ddpm.png"));
  // One shared teacher and one shared student serve the five evaluations.
  int teachers = 0, students = 0, evals = 0;
  for (const auto& entry : fs::directory_iterator(folder / "avoiding-sim")) {
    const std::string name = entry.path().filename().string();
    teachers += name.rfind("teacher-", 0) == 0;
    students += name.rfind("student-", 0) == 0;
    evals += name.rfind("eval-", 0) == 0;
    CHECK(fs::is_regular_file(entry.path() / "stage.json"));
  }
  CHECK(teachers == 1);
  CHECK(students == 1);
  CHECK(evals == 5);

  CHECK_THAT(second.out, Catch::Contains("0 stage(s) ran, 8 cached"));
  // The same numbers: the table is rebuilt from the cached stage records.
  const auto table = [](const std::string& out) { return out.substr(out.find('\n')); };
  CHECK(table(second.out) == table(first.out));

  SECTION("the same seeds in a fresh folder give identical metrics") {
    const auto fresh = run_hcp("run e.yaml run.root=again", dir.path());
    REQUIRE(fresh.exit_code == 0);
    CHECK_THAT(fresh.out, Catch::Contains("8 stage(s) ran"));
    CHECK(hcp::test::quality_columns(read_text(dir.path() / "again/tiny_pipeline/results.csv")) ==
          hcp::test::quality_columns(read_text(folder / "results.csv")));
    CHECK(hcp::test::quality_columns(read_text(dir.path() / "again/tiny_pipeline/sweep.csv")) ==
          hcp::test::quality_columns(read_text(folder / "sweep.csv")));
    // Episode by episode (the actions decide each episode's steps, its final lag and contacts):
    // the same stage keys, the same folders, the same records.
    int compared = 0;
    for (const auto& entry : fs::directory_iterator(folder / "avoiding-sim")) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("eval-", 0) != 0) continue;
      const fs::path other = dir.path() / "again/tiny_pipeline/avoiding-sim" / name;
      REQUIRE(fs::is_regular_file(other / "eval.json"));
      auto a = nlohmann::json::parse(read_text(entry.path() / "eval.json"))["episodes"];
      auto b = nlohmann::json::parse(read_text(other / "eval.json"))["episodes"];
      for (auto* list : {&a, &b}) {
        for (auto& e : *list) e.erase("wall_s");
      }
      CHECK(a == b);
      ++compared;
    }
    CHECK(compared == 5);
  }
  SECTION("the evaluations side by side on 2 threads give the records of 1 thread") {
    // The training stages are cached (runtime.threads is not in their keys); the five
    // evaluations run again, two at a time, one intra-op thread each.
    const auto r = run_hcp("run e.yaml runtime.threads=2 --force eval", dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.err, Catch::Contains("5 evaluations, 2 side by side"));
    CHECK_THAT(r.out, Catch::Contains("5 stage(s) ran, 3 cached"));
    const fs::path serial = base.dir.path() / "runs" / "tiny_pipeline" / "avoiding-sim";
    int compared = 0;
    for (const auto& entry : fs::directory_iterator(folder / "avoiding-sim")) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("eval-", 0) != 0) continue;
      auto a = nlohmann::json::parse(read_text(entry.path() / "eval.json"));
      auto b = nlohmann::json::parse(read_text(serial / name / "eval.json"));
      for (auto* e : {&a, &b}) {  // times differ from run to run; nothing else may
        for (auto& episode : (*e)["episodes"]) episode.erase("wall_s");
        for (const char* timing : {"call_ms_median", "call_ms_p90", "episode_s_mean"}) {
          (*e)["metrics"].erase(timing);
        }
      }
      CHECK(a["episodes"] == b["episodes"]);
      CHECK(a["metrics"] == b["metrics"]);
      // Each stage's log.txt has its own messages only, though two stages logged at once.
      const std::string log = read_text(entry.path() / "log.txt");
      const std::string sampler = a["sampler"].get<std::string>();
      CHECK_THAT(log, Catch::Contains("sampler '" + sampler + "'"));
      for (const char* other : {"ddpm", "ddim", "hcp"}) {
        if (other != sampler)
          CHECK(log.find(std::string("sampler '") + other + "'") == std::string::npos);
      }
      ++compared;
    }
    CHECK(compared == 5);
    CHECK(hcp::test::quality_columns(read_text(folder / "results.csv")) ==
          hcp::test::quality_columns(read_text(serial.parent_path() / "results.csv")));
  }
  SECTION("a changed distill section retrains only the student and re-evaluates its methods") {
    const auto dry = run_hcp("run e.yaml distill.steps=6 --dry-run", dir.path());
    REQUIRE(dry.exit_code == 0);
    CHECK_THAT(dry.out, Catch::Contains("teacher") && Catch::Contains("would run"));
    const auto r = run_hcp("run e.yaml distill.steps=6", dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(stage_state(r.err, "Avoiding-Sim: dataset (4 avoiding expert demos)") == "cached");
    CHECK(stage_state(r.err, "Avoiding-Sim: teacher") == "cached");
    CHECK(stage_state(r.err, "Avoiding-Sim: eval DP-ddpm") == "cached");
    CHECK(stage_state(r.err, "Avoiding-Sim: eval DP-ddim") == "cached");
    CHECK_THAT(r.out, Catch::Contains("4 stage(s) ran, 4 cached"));  // student + 3 of its evals
  }
  SECTION("an interrupted student resumes from its newest checkpoint") {
    // What a kill during distillation leaves: checkpoints and started.json, no stage.json, no
    // final student.ckpt (every file is written atomically, so nothing is half-written).
    fs::path student;
    for (const auto& entry : fs::directory_iterator(folder / "avoiding-sim")) {
      if (entry.path().filename().string().rfind("student-", 0) == 0) student = entry.path();
    }
    fs::remove(student / "stage.json");
    fs::remove(student / "student.ckpt");
    fs::remove(student / "checkpoints" / "step_00000004.ckpt");
    REQUIRE(fs::is_regular_file(student / "checkpoints" / "step_00000002.ckpt"));
    const auto dry = run_hcp("run e.yaml --dry-run", dir.path());
    CHECK_THAT(dry.out, Catch::Contains("would resume from step_00000002.ckpt"));
    const auto r = run_hcp("run e.yaml", dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.err, Catch::Contains("student: resuming from step_00000002.ckpt"));
    CHECK(fs::is_regular_file(student / "student.ckpt"));
    // The student is known by what it was trained from, so its evaluations stay cached.
    CHECK_THAT(r.out, Catch::Contains("1 stage(s) ran, 7 cached"));
  }
  SECTION("--force teacher retrains only the teacher") {
    const auto r = run_hcp("run e.yaml --force teacher", dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.err, Catch::Contains("Avoiding-Sim: teacher: running"));
    CHECK_THAT(r.out, Catch::Contains("1 stage(s) ran, 7 cached"));
  }
  SECTION("a list for the swept key replaces the sweep (docs/experiments.md's form)") {
    const auto r = run_hcp("run e.yaml sampler.prefix_steps=[3] --dry-run", dir.path());
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Catch::Contains("eval HCP sampler.prefix_steps=3"));
    CHECK(r.out.find("sampler.prefix_steps=10") == std::string::npos);
  }
}

TEST_CASE("hcp run: bad input fails with one line before anything is written", "[cli][run]") {
  TempDir dir;
  SECTION("a wrong key inside a method") {
    std::string text = kTinyExperiment;
    text.replace(text.find("sweep:"), std::string::npos,
                 "  - {name: Bad, set: {sampler: {prefx_steps: 3}}}\n");
    dir.write("e.yaml", text);
    const auto r = run_hcp("run e.yaml", dir.path());
    CHECK(r.exit_code == 2);
    hcp::test::check_one_line_error(r, "sampler.prefx_steps");
  }
  SECTION("a dataset file that does not exist") {
    dir.write("e.yaml", kTinyExperiment);
    const auto r = run_hcp("run e.yaml dataset.path=nowhere.h5", dir.path());
    CHECK(r.exit_code == 2);
    hcp::test::check_one_line_error(r, "dataset.path: no such file 'nowhere.h5'");
  }
  SECTION("an unknown stage to force") {
    dir.write("e.yaml", kTinyExperiment);
    const auto r = run_hcp("run e.yaml --force teachr", dir.path());
    CHECK(r.exit_code == 2);
    hcp::test::check_one_line_error(
        r, "--force: expected dataset, teacher, switch_time, student, eval or all");
  }
  SECTION("a sweep of an unknown method") {
    std::string text = kTinyExperiment;
    text.replace(text.find("method: HCP"), 11, "method: HPC");
    dir.write("e.yaml", text);
    const auto r = run_hcp("run e.yaml", dir.path());
    CHECK(r.exit_code == 2);
    hcp::test::check_one_line_error(r, "sweep.method: no method 'HPC'");
  }
  CHECK_FALSE(fs::exists(dir.path() / "runs"));
}

TEST_CASE(
    "hcp run: a second run of a running experiment exits 2 naming the first's pid; a killed "
    "run's lock does not block",
    "[cli][run][lock]") {
  TempDir dir;
  dir.write("e.yaml", kTinyExperiment);
  const std::string slow = " train.steps=100000";  // the first run holds its lock for minutes
  const auto started = hcp::test::run_process(
      std::string("'") + HCP_CLI_PATH + "' run e.yaml" + slow + " >/dev/null 2>&1 & echo $!",
      dir.path());
  REQUIRE(started.exit_code == 0);
  const std::string pid = started.out.substr(0, started.out.find('\n'));
  REQUIRE_FALSE(pid.empty());
  struct KillAtExit {  // the background run must not outlive a failed check
    std::string pid;
    ~KillAtExit() { std::system(("kill -9 " + pid + " 2>/dev/null").c_str()); }
  } guard{pid};
  const fs::path lock = dir.path() / "runs" / "tiny_pipeline" / ".locks" / "run.lock";
  for (int i = 0; i < 600 && read_text(lock) != pid + "\n"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  REQUIRE(read_text(lock) == pid + "\n");

  const auto second = run_hcp("run e.yaml" + slow, dir.path());
  CHECK(second.exit_code == 2);
  hcp::test::check_one_line_error(second, "experiment 'tiny_pipeline' is already being run in ");
  CHECK_THAT(second.err, Catch::Contains("by another hcp run (pid " + pid + ")"));

  REQUIRE(hcp::test::run_process("kill -9 " + pid, dir.path()).exit_code == 0);
  // The killed process's descriptors are closed, so the lock is free although its file remains
  // (with the dead pid in it): a new run gets past it and starts its first stage.
  bool went_on = false;
  for (int attempt = 0; attempt < 50 && !went_on; ++attempt) {
    const auto real = hcp::test::run_process(
        "timeout 8 '" + std::string(HCP_CLI_PATH) + "' run e.yaml" + slow, dir.path());
    went_on = real.err.find("already being run") == std::string::npos &&
              real.err.find("Avoiding-Sim: dataset") != std::string::npos;
    if (!went_on) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  CHECK(went_on);
  CHECK(fs::is_regular_file(lock));
}

TEST_CASE("hcp run --dry-run lists the quickstart's stages from any folder", "[cli][run]") {
  TempDir dir;  // empty: the embedded quickstart and fragments are used
  const auto r = run_hcp("run --dry-run run.root=out", dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::Contains("teacher") && Catch::Contains("student") &&
                        Catch::Contains("eval DP-ddpm") && Catch::Contains("would run"));
  CHECK_FALSE(fs::exists(dir.path() / "out"));  // a dry run writes nothing
}

TEST_CASE("hcp run: another env's settings leave every Avoiding stage key; Avoiding's change them",
          "[cli][run]") {
  TempDir dir;
  dir.write("e.yaml", kTinyExperiment);
  const auto ids = [&](const std::string& extra) {
    const auto r = run_hcp("run e.yaml --dry-run" + extra, dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    std::vector<std::string> out;
    for (size_t at = r.out.find("avoiding-sim/"); at != std::string::npos;
         at = r.out.find("avoiding-sim/", at + 1)) {
      out.push_back(r.out.substr(at, r.out.find_first_of(" \n", at) - at));
    }
    return out;
  };
  const std::vector<std::string> base = ids("");
  REQUIRE(base.size() == 8);
  CHECK(ids(" env.pusht.max_steps=77") == base);
  const std::vector<std::string> changed = ids(" env.avoiding.max_steps=200");
  REQUIRE(changed.size() == base.size());
  for (size_t i = 0; i < base.size(); ++i) CHECK(changed[i] != base[i]);  // dataset and all below
}
