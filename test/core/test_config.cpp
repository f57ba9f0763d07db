// Composition of experiment files from fragments, override precedence, and YAML-level errors.
#include <catch2/catch.hpp>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "test/support/temp_dir.h"

using hcp::Config;
using hcp::ConfigError;
using hcp::ConfigSearch;
using hcp::load_config;
using hcp::test::TempDir;

namespace {

// Disk-only search, so the embedded copies of the real configs/ cannot mask a test tree.
ConfigSearch disk_only() {
  ConfigSearch search;
  search.use_embedded = false;
  search.use_environment = false;
  return search;
}

// A tree like the repository's: experiments/ beside configs/.
struct Tree {
  TempDir dir;
  Tree() {
    dir.write("configs/env/a.yaml", "env:\n  type: a\n  size: 1\n  extra: {x: 1}\n");
    dir.write("configs/env/b.yaml", "defaults: [env/a]\nenv:\n  size: 2\n");
    dir.write("configs/train/fast.yaml", "train:\n  lr: 1.0e-3\n  steps: 10\n");
  }
  std::string experiment(const std::string& text) const {
    return dir.write("experiments/e.yaml", text).string();
  }
};

std::string scalar(const Config& c, const std::string& a, const std::string& b) {
  return c.root()[a][b].Scalar();
}

}  // namespace

TEST_CASE("later defaults and the file itself override earlier fragments", "[config]") {
  Tree tree;
  const auto file = tree.experiment(
      "defaults: [env/a, train/fast, env/b]\n"
      "train:\n  steps: 20\n");
  const Config c = load_config(file, {}, disk_only());
  CHECK(scalar(c, "env", "type") == "a");   // from env/a, not overridden
  CHECK(scalar(c, "env", "size") == "2");   // env/b (later, via its own defaults) wins over env/a
  CHECK(scalar(c, "train", "lr") == "1.0e-3");
  CHECK(scalar(c, "train", "steps") == "20");  // the file wins over its fragments
  CHECK(c.root()["env"]["extra"]["x"].Scalar() == "1");  // mappings merge recursively
  CHECK_FALSE(c.root()["defaults"]);                     // consumed
}

TEST_CASE("command-line overrides win over everything and are YAML-typed", "[config]") {
  Tree tree;
  const auto file = tree.experiment("defaults: [env/a]\nenv:\n  size: 5\n");
  const Config c = load_config(
      file, {"env.size=7", "env.list=[1, 2]", "env.flag=true", "train.lr=1e-4", "env.extra={y: 3}"},
      disk_only());
  CHECK(scalar(c, "env", "size") == "7");
  REQUIRE(c.root()["env"]["list"].IsSequence());
  CHECK(c.root()["env"]["list"].size() == 2);
  CHECK(c.root()["env"]["list"][1].Scalar() == "2");
  CHECK(scalar(c, "env", "flag") == "true");
  CHECK(scalar(c, "train", "lr") == "1e-4");  // a new section is created
  CHECK(c.root()["env"]["extra"]["x"].Scalar() == "1");  // a mapping override merges
  CHECK(c.root()["env"]["extra"]["y"].Scalar() == "3");
  // Later overrides win over earlier ones.
  const Config twice = load_config(file, {"env.size=1", "env.size=9"}, disk_only());
  CHECK(scalar(twice, "env", "size") == "9");
}

TEST_CASE("a list replaces a list instead of merging", "[config]") {
  Tree tree;
  tree.dir.write("configs/l.yaml", "x:\n  values: [1, 2, 3]\n");
  const Config c = load_config(tree.experiment("defaults: [l]\nx:\n  values: [9]\n"), {}, disk_only());
  CHECK(c.root()["x"]["values"].size() == 1);
}

TEST_CASE("every value remembers the file and line it came from", "[config]") {
  Tree tree;
  const auto file = tree.experiment("defaults: [env/a]\n\ntrain:\n  steps: 20\n");
  const Config c = load_config(file, {"env.size=3"}, disk_only());
  CHECK(c.origin_of("train.steps").file == file);
  CHECK(c.origin_of("train.steps").line == 4);
  CHECK(c.origin_of("env.type").file == (tree.dir.path() / "configs/env/a.yaml").string());
  CHECK(c.origin_of("env.type").line == 2);
  CHECK(c.origin_of("env.size").str() == "command line 'env.size=3'");
  // A section an override creates is the command line's too: an unknown key there is blamed on
  // the override, not on the file of the section above it.
  const Config deeper = load_config(file, {"env.physics.dt=0.1"}, disk_only());
  CHECK(deeper.origin_of("env.physics").str() == "command line 'env.physics.dt=0.1'");
  // Unknown paths fall back to the nearest ancestor, then to the experiment file.
  CHECK(c.origin_of("env.type.deeper").line == 2);
  CHECK(c.origin_of("nothing.here").file == file);
}

TEST_CASE("fragments are found in HCP_CONFIG_PATH and relative .yaml paths", "[config]") {
  TempDir elsewhere;
  elsewhere.write("lib/net/tiny.yaml", "net:\n  width: 8\n");
  elsewhere.write("exp/part.yaml", "part:\n  a: 1\n");
  const auto file = elsewhere.write("exp/e.yaml", "defaults: [net/tiny, part.yaml]\n");
  ConfigSearch search = disk_only();
  search.extra_dirs.push_back(elsewhere.path() / "lib");
  const Config c = load_config(file.string(), {}, search);
  CHECK(c.root()["net"]["width"].Scalar() == "8");
  CHECK(c.root()["part"]["a"].Scalar() == "1");
}

TEST_CASE("the embedded copies of configs/ compose the quickstart from any folder", "[config]") {
  const Config c = load_config("embedded:experiments/quickstart.yaml");
  CHECK(c.root()["name"].Scalar() == "quickstart");
  CHECK(c.root()["runtime"]["device"].Scalar() == "auto");  // from configs/runtime/default.yaml
}

TEST_CASE("composition errors name the file, the line and the problem", "[config]") {
  Tree tree;
  SECTION("missing fragment, with a suggestion") {
    const auto file = tree.experiment("name: x\ndefaults: [env/aa]\n");
    CHECK_THROWS_WITH(load_config(file, {}, disk_only()),
                      Catch::StartsWith(file + ":2: defaults: fragment 'env/aa' not found") &&
                          Catch::Contains("did you mean 'env/a'?"));
  }
  SECTION("invalid YAML gives line and column") {
    const auto file = tree.experiment("name: x\ntrain: [1, 2\n");
    CHECK_THROWS_WITH(load_config(file, {}, disk_only()),
                      Catch::StartsWith(file + ":3:") && Catch::Contains("invalid YAML"));
  }
  SECTION("top level must be a mapping") {
    const auto file = tree.experiment("- a\n- b\n");
    CHECK_THROWS_WITH(load_config(file, {}, disk_only()),
                      Catch::Contains("expected a mapping of settings at the top level"));
  }
  SECTION("defaults must be a list of names") {
    const auto file = tree.experiment("defaults: {a: 1}\n");
    CHECK_THROWS_WITH(load_config(file, {}, disk_only()),
                      Catch::StartsWith(file + ":1: defaults: expected a list"));
  }
  SECTION("cycles are detected") {
    tree.dir.write("configs/c1.yaml", "defaults: [c2]\n");
    tree.dir.write("configs/c2.yaml", "defaults: [c1]\n");
    const auto file = tree.experiment("defaults: [c1]\n");
    CHECK_THROWS_WITH(load_config(file, {}, disk_only()), Catch::Contains("defaults form a cycle"));
  }
  SECTION("missing experiment file") {
    CHECK_THROWS_WITH(load_config((tree.dir.path() / "nope.yaml").string(), {}, disk_only()),
                      Catch::Contains("nope.yaml' not found"));
  }
  SECTION("all of them are ConfigErrors (exit code 2)") {
    const auto file = tree.experiment("defaults: [missing]\n");
    try {
      load_config(file, {}, disk_only());
      FAIL("expected a ConfigError");
    } catch (const ConfigError& e) {
      CHECK(e.exit_code() == 2);
    }
  }
}

TEST_CASE("malformed overrides are rejected with the argument quoted", "[config]") {
  Tree tree;
  const auto file = tree.experiment("name: x\nenv:\n  size: 1\n");
  CHECK_THROWS_WITH(load_config(file, {"env.size="}, disk_only()),
                    Catch::Contains("command line 'env.size=': missing value"));
  CHECK_THROWS_WITH(load_config(file, {"env.size=[1,"}, disk_only()),
                    Catch::Contains("value is not valid YAML"));
  CHECK_THROWS_WITH(load_config(file, {"env.size.x=1"}, disk_only()),
                    Catch::Contains("'env.size' is a value"));
  CHECK_THROWS_WITH(load_config(file, {"defaults=[a]"}, disk_only()),
                    Catch::Contains("defaults cannot be overridden"));
  CHECK(hcp::is_override("a.b_c.d=1"));
  CHECK_FALSE(hcp::is_override("a..b=1"));
  CHECK_FALSE(hcp::is_override("file.yaml"));
}

// Found by test/fuzz/fuzz_config (a stack overflow before the fix): an anchor on a mapping that
// merges its own alias makes the node graph cyclic, and every walk over it recursed forever.
TEST_CASE("a YAML alias cycle and an alias bomb are refused, not followed", "[config][fuzz]") {
  Tree tree;
  const auto cycle =
      tree.experiment("&b \n  <<: *b\n z: 'q'\nlist: [: *b\n z: 'q'\nlist: [*b, *b]\n");
  CHECK_THROWS_AS(load_config(cycle, {}, disk_only()), hcp::ConfigError);
  const auto simple = tree.experiment("a: &x\n  b: *x\n");
  CHECK_THROWS_WITH(
      load_config(simple, {}, disk_only()),
      Catch::Contains("an alias refers to a mapping or list that contains it (a cycle)"));
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 9; ++i) {
    const std::string p = "*a" + std::to_string(i - 1);
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [" + p + ", " + p + ", " + p +
            ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + "]\n";
  }
  const auto bombed = tree.experiment(bomb);  // 10^9 leaves if expanded
  CHECK_THROWS_WITH(load_config(bombed, {}, disk_only()),
                    Catch::Contains("expands to more than a million nodes"));
  // Aliases that are neither are still fine.
  const auto shared = tree.experiment("base: &b {x: 1}\nother: *b\nlist: [*b, *b]\n");
  CHECK(load_config(shared, {}, disk_only()).root()["list"][1]["x"].as<int>() == 1);
}

TEST_CASE("a key given twice in one mapping is refused with both lines", "[config]") {
  Tree tree;
  SECTION("at the top level") {
    const auto file = tree.experiment("name: x\nseed: 1\nname: y\n");
    CHECK_THROWS_WITH(load_config(file, {}, disk_only()),
                      Catch::StartsWith(file + ":3: duplicate key 'name' (first at line 1)"));
  }
  SECTION("in a nested section, a list item or a fragment") {
    const auto nested = tree.experiment("env:\n  size: 1\n  extra: {x: 1, x: 2}\n");
    CHECK_THROWS_WITH(load_config(nested, {}, disk_only()), Catch::Contains("duplicate key 'x'"));
    const auto listed = tree.experiment("methods:\n  - {name: a, name: b}\n");
    CHECK_THROWS_WITH(load_config(listed, {}, disk_only()),
                      Catch::Contains("duplicate key 'name'"));
    tree.dir.write("configs/env/twice.yaml", "env:\n  size: 1\n  size: 2\n");
    const auto composed = tree.experiment("defaults: [env/twice]\n");
    CHECK_THROWS_WITH(load_config(composed, {}, disk_only()),
                      Catch::Contains("twice.yaml:3: duplicate key 'size' (first at line 2)"));
  }
  SECTION("in a command-line value") {
    const auto file = tree.experiment("name: x\n");
    CHECK_THROWS_WITH(
        load_config(file, {"env={size: 1, size: 2}"}, disk_only()),
        Catch::Contains("command line 'env={size: 1, size: 2}': duplicate key 'size'"));
  }
  SECTION("the same key in two mappings is fine") {
    const auto file = tree.experiment("a: {size: 1}\nb: {size: 2}\n");
    CHECK(load_config(file, {}, disk_only()).root()["b"]["size"].Scalar() == "2");
  }
}
