// Stage keys (hcp/experiment/stage_key.h): the text each part adds, and the keys of the
// quickstart's stages pinned, so that no change renames the cached stages of every experiment
// unnoticed. A deliberate change updates the pins here in the same commit, says so in its
// message and reruns the quickstart (its results cannot come from the cache any more).
#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <string>
#include <vector>

#include "envs/avoiding/avoiding_settings.h"
#include "envs/env_registry.h"
#include "envs/pusht/pusht_settings.h"
#include "hcp/core/digest.h"
#include "hcp/experiment/stage_key.h"
#include "test/support/run_process.h"
#include "test/support/skip.h"
#include "test/support/temp_dir.h"

using hcp::experiment::RunIdentity;
using hcp::experiment::StageKey;

TEST_CASE("a stage key is the digest of its parts' text, in the order they are added",
          "[experiment]") {
  StageKey key("teacher");
  key.upstream("0123abcd").value("chain", "80").run({7, "cpu", "native"});
  CHECK(key.str() == "teacher\n0123abcd\nchain: 80\nseed: 7\ndevice: cpu\n");
  CHECK(key.digest() == hcp::digest_text(key.str()));
  CHECK(StageKey("").text("x").str() == "x");
  // Native numerics adds nothing (the keys of runs from before the option); portable a line.
  CHECK(StageKey("eval").run({7, "cpu", "portable"}).str() ==
        "eval\nseed: 7\ndevice: cpu\nnumerics: portable\n");

  // The dataset part leaves out the file's path (its content is an input of its own).
  hcp::data::DatasetSettings a, b;
  a.path = "one.h5";
  b.path = "two.h5";
  CHECK(StageKey("t").dataset(a).str() == StageKey("t").dataset(b).str());
  CHECK(StageKey("t").dataset(a).str().find("one.h5") == std::string::npos);
  b.val_ratio = a.val_ratio + 0.01;
  CHECK(StageKey("t").dataset(a).str() != StageKey("t").dataset(b).str());
}

TEST_CASE("the env part keys on the chosen type's section alone", "[experiment]") {
  hcp::envs::EnvSettings avoiding;
  avoiding.type = "avoiding";
  const std::string key = StageKey("").env(avoiding).digest();
  hcp::envs::EnvSettings other_pusht = avoiding;
  other_pusht.section<hcp::envs::pusht::PushTSettings>("pusht").max_steps += 1;
  CHECK(StageKey("").env(other_pusht).digest() == key);
  hcp::envs::EnvSettings other_avoiding = avoiding;
  other_avoiding.section<hcp::envs::avoiding::AvoidingSettings>("avoiding").max_steps += 1;
  CHECK(StageKey("").env(other_avoiding).digest() != key);
}

TEST_CASE("the quickstart's stage keys are pinned", "[experiment]") {
  const std::vector<std::string> types = hcp::envs::env_types();
  if (std::find(types.begin(), types.end(), "avoiding") == types.end()) {
    HCP_SKIP("this build has no Avoiding env (MuJoCo)");
  }
  hcp::test::TempDir dir;
  // The plan as `hcp run --dry-run` lists it: one row per stage, its id last.
  const hcp::test::ProcessResult r =
      hcp::test::run_hcp(std::string("run ") + HCP_SOURCE_DIR +
                             "/experiments/quickstart.yaml --dry-run runtime.device=cpu",
                         dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  INFO(r.out);
  INFO(
      "a pinned key changed: every cached stage of its kind is rerun. If that is meant, update "
      "the pin, say so in the commit and rerun the quickstart.");
  for (const char* id :
       {"avoiding-sim/dataset-e212d03d9302", "avoiding-sim/teacher-a2033acfccda",
        "avoiding-sim/switch-a241d9265782", "avoiding-sim/student-f509e4c8a015",
        "avoiding-sim/eval-hcp-e6eaf56ffffa", "avoiding-sim/eval-ddpm-bfcc97268018",
        "avoiding-sim/eval-hcp-chain-bc4ba300ad2f"}) {
    CHECK_THAT(r.out, Catch::Contains(id));
  }
}
