// kill -9 anywhere, then resume: `hcp run` of a tiny experiment is SIGKILLed at ten points, in
// the order the pipeline reaches them: during the demo collection, three times in the teacher,
// during a teacher and a student checkpoint write, twice more in the student, and during each of
// the two evaluations. It is resumed after each kill, then finished. The results must equal an
// uninterrupted run's (every episode's outcome and mode, and Acc., Entropy and Mode in
// results.csv), no temporary file may remain, and every checkpoint left behind must open. The
// kill points are events (a stage folder starting, a checkpoint of a given step, a temporary
// checkpoint file), so each run is killed in the same phases.
#include <signal.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "hcp/policy/checkpoint.h"
#include "test/support/cli_checks.h"
#include "test/support/run_process.h"
#include "test/support/temp_dir.h"
#include "test/support/tiny_configs.h"

namespace fs = std::filesystem;
using namespace hcp::test;

namespace {

const std::string kBudget =
    " train.steps=120 train.checkpoint_every=20 distill.steps=60 distill.checkpoint_every=15";

bool any_file(const fs::path& root, const std::function<bool(const fs::path&)>& match) {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (match(it->path())) return true;
  }
  return false;
}

bool has(const fs::path& p, const std::string& part) {
  return p.string().find(part) != std::string::npos;
}

// Alive and not a zombie (a killed child of an exited shell may wait for a reaper).
bool running(const std::string& pid) {
  const std::string stat = read_text("/proc/" + pid + "/stat");
  if (stat.empty()) return false;
  const std::size_t close = stat.rfind(')');
  return close != std::string::npos && close + 2 < stat.size() && stat[close + 2] != 'Z';
}

// Starts `hcp run` in the background, waits for `event` (or the run's end), SIGKILLs it.
// Returns true when the kill hit a running process.
bool kill_at(const fs::path& dir, const std::function<bool()>& event) {
  const auto started = hcp::test::run_process(
      std::string("'") + HCP_CLI_PATH + "' run e.yaml" + kBudget + " >>run.log 2>&1 & echo $!",
      dir);
  const std::string pid = started.out.substr(0, started.out.find('\n'));
  REQUIRE_FALSE(pid.empty());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(180);
  while (running(pid) && !event() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const bool hit = running(pid);
  ::kill(std::stoi(pid), SIGKILL);
  while (running(pid)) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return hit;
}

// Each evaluation's episodes and metrics without the timings: stage folder name -> both.
nlohmann::json episodes_of(const fs::path& task) {
  nlohmann::json out;
  for (const auto& entry : fs::directory_iterator(task)) {
    if (!fs::is_regular_file(entry.path() / "eval.json")) continue;
    const auto eval = nlohmann::json::parse(read_text(entry.path() / "eval.json"));
    nlohmann::json episodes = nlohmann::json::array();
    for (auto episode : eval.at("episodes")) {
      episode.erase("wall_s");
      episodes.push_back(episode);
    }
    nlohmann::json metrics = eval.at("metrics");
    for (const char* timing : {"call_ms_median", "call_ms_p90", "episode_s_mean"}) {
      REQUIRE(metrics.contains(timing));
      metrics.erase(timing);
    }
    out[entry.path().filename().string()] = {{"episodes", episodes}, {"metrics", metrics}};
  }
  return out;
}

}  // namespace

TEST_CASE("hcp run killed -9 in every phase resumes to the uninterrupted run's results",
          "[cli][run][kill]") {
  hcp::test::TempDir ref_dir, dir;
  const std::string yaml = hcp::test::tiny_avoiding_pipeline_yaml(
      "kill_resume",
      "eval: {episodes: 4, num_envs: 2, max_steps: 40, seed: 5, latency_calls: 1}\n"
      "tasks: [{name: Avoiding-Sim}]\n"
      "methods:\n"
      "  - {name: DP-ddim, set: {sampler: {type: ddim, num_inference_steps: 4}}}\n"
      "  - {name: HCP, set: {sampler: {type: hcp, prefix_steps: 5}}}\n");
  ref_dir.write("e.yaml", yaml);
  dir.write("e.yaml", yaml);
  const auto reference = run_hcp("run e.yaml" + kBudget, ref_dir.path());
  INFO(reference.err);
  REQUIRE(reference.exit_code == 0);

  const fs::path runs = dir.path() / "runs";
  // The kill points, in the order the pipeline reaches them.
  const auto started = [&](const std::string& stage, int n) {  // the n-th stage of a kind began
    return [=] {
      int count = 0;
      std::error_code ec;
      for (auto it = fs::recursive_directory_iterator(runs, ec); !ec && it != fs::end(it);
           it.increment(ec)) {
        if (it->path().filename() == "started.json" && has(it->path(), "/" + stage + "-")) ++count;
      }
      return count >= n;
    };
  };
  const auto checkpoint_at = [&](const std::string& stage, int step) {
    char name[32];
    std::snprintf(name, sizeof name, "step_%08d.ckpt", step);
    return [=] {
      return any_file(runs, [&](const fs::path& p) {
        return has(p, "/" + stage + "-") && p.filename() == name;
      });
    };
  };
  const auto writing = [&](const std::string& stage) {  // a checkpoint is being written
    return [=] {
      return any_file(runs, [&](const fs::path& p) {
        return has(p, "/" + stage + "-") && has(p, ".tmp-") && p.extension() == ".ckpt";
      });
    };
  };
  int hits = 0;
  hits += kill_at(dir.path(), started("dataset", 1));         // during the demo collection
  hits += kill_at(dir.path(), checkpoint_at("teacher", 20));  // the teacher, early
  hits += kill_at(dir.path(), writing("teacher"));            // during a checkpoint write
  hits += kill_at(dir.path(), checkpoint_at("teacher", 60));
  hits += kill_at(dir.path(), checkpoint_at("teacher", 100));  // the teacher, late
  hits += kill_at(dir.path(), checkpoint_at("student", 15));   // the student, early
  hits += kill_at(dir.path(), writing("student"));
  hits += kill_at(dir.path(), checkpoint_at("student", 45));
  hits += kill_at(dir.path(), started("eval", 1));  // during the first evaluation
  hits += kill_at(dir.path(), started("eval", 2));  // during the second
  INFO(read_text(dir.path() / "run.log"));
  // The phases are a second or more long; a kill that finds the run done is no test.
  CHECK(hits >= 8);

  const auto finished = run_hcp("run e.yaml" + kBudget, dir.path());
  INFO(finished.err);
  REQUIRE(finished.exit_code == 0);
  CHECK_THAT(finished.err, Catch::Contains("resum") || Catch::Contains("cached"));

  const fs::path a = ref_dir.path() / "runs" / "kill_resume", b = runs / "kill_resume";
  CHECK(hcp::test::quality_columns(read_text(b / "results.csv")) ==
        hcp::test::quality_columns(read_text(a / "results.csv")));
  CHECK(episodes_of(b / "avoiding-sim") == episodes_of(a / "avoiding-sim"));
  CHECK_FALSE(any_file(runs, [](const fs::path& p) { return has(p, ".tmp-"); }));
  int checkpoints = 0;
  for (const auto& entry : fs::recursive_directory_iterator(runs)) {
    if (entry.path().extension() != ".ckpt") continue;
    INFO(entry.path());
    CHECK_NOTHROW(hcp::policy::Checkpoint::open(entry.path()));
    ++checkpoints;
  }
  CHECK(checkpoints > 4);
}
