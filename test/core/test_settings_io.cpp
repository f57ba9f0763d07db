// Typed settings: each class of bad input gives its message with file, line and full key path.
#include <catch2/catch.hpp>

#include "hcp/core/config.h"
#include "hcp/core/error.h"
#include "hcp/core/runtime_settings.h"
#include "hcp/core/settings_io.h"
#include "hcp/experiment/experiment_settings.h"

using namespace hcp;

namespace {

struct InnerSettings {
  int steps = 100;                     // >= 1
  double lr = 1e-4;                    // in (0, 1]
  std::string mode = "fast";           // fast | slow
  std::vector<int> sizes{64, 128};
  bool verbose = false;
};

template <class V>
void visit_fields(V& v, InnerSettings& s) {
  v.field("steps", s.steps, Rule().min(1));
  v.field("lr", s.lr, Rule().min(0).max(1));
  v.field("mode", s.mode, Rule().one_of({"fast", "slow"}));
  v.field("sizes", s.sizes);
  v.field("verbose", s.verbose);
}

struct OuterSettings {
  std::string name;
  std::uint64_t seed = 0;
  InnerSettings train;
};

template <class V>
void visit_fields(V& v, OuterSettings& s) {
  v.field("name", s.name, Rule().required());
  v.field("seed", s.seed);
  v.section("train", s.train);
}

OuterSettings parse(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  ConfigSearch search;
  search.use_embedded = false;
  search.use_environment = false;
  return parse_settings<OuterSettings>(load_config_text(yaml, "exp.yaml", overrides, search));
}

}  // namespace

TEST_CASE("settings parse with defaults for absent keys", "[settings]") {
  const OuterSettings s = parse("name: a\ntrain:\n  steps: 5\n  sizes: [1, 2, 3]\n  verbose: true\n");
  CHECK(s.name == "a");
  CHECK(s.train.steps == 5);
  CHECK(s.train.lr == Approx(1e-4));
  CHECK(s.train.mode == "fast");
  CHECK(s.train.sizes == std::vector<int>{1, 2, 3});
  CHECK(s.train.verbose);
  CHECK(parse("name: a\ntrain:\n  lr: 1e-3\n").train.lr == Approx(1e-3));
}

TEST_CASE("unknown key: file, line, full path and the closest valid key", "[settings]") {
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  step: 5\n"),
                    "exp.yaml:3: unknown key 'train.step' (did you mean 'train.steps'?)");
  CHECK_THROWS_WITH(parse("name: a\ntrian:\n  steps: 5\n"),
                    "exp.yaml:3: unknown key 'trian' (did you mean 'train'?)");
  // Nothing close: the valid keys are listed instead.
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  zzzzzzzz: 5\n"),
                    Catch::Contains("valid keys: steps, lr, mode, sizes, verbose"));
}

TEST_CASE("wrong type: expected vs got", "[settings]") {
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  lr: fast\n"),
                    "exp.yaml:3: train.lr: expected a number, got 'fast'");
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  steps: 2.5\n"),
                    "exp.yaml:3: train.steps: expected an integer, got '2.5'");
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  sizes: 3\n"),
                    "exp.yaml:3: train.sizes: expected a list of integers, got '3'");
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  verbose: maybe\n"),
                    "exp.yaml:3: train.verbose: expected true or false, got 'maybe'");
  CHECK_THROWS_WITH(parse("name: a\ntrain: 3\n"),
                    "exp.yaml:2: train: expected a section (a mapping of keys), got '3'");
  CHECK_THROWS_WITH(parse("name: a\nseed: -1\n"),
                    "exp.yaml:2: seed: expected a non-negative integer, got '-1'");
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  lr: .nan\n"), Catch::Contains("expected a number"));
}

TEST_CASE("missing required key", "[settings]") {
  CHECK_THROWS_WITH(parse("seed: 1\n"), "exp.yaml: name: missing required key");
}

TEST_CASE("value out of range and invalid choice", "[settings]") {
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  steps: 0\n"),
                    "exp.yaml:3: train.steps: value 0 is out of range (expected >= 1)");
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  lr: 2\n"),
                    "exp.yaml:3: train.lr: value 2 is out of range (expected between 0 and 1)");
  CHECK_THROWS_WITH(parse("name: a\ntrain:\n  mode: slwo\n"),
                    "exp.yaml:3: train.mode: expected one of fast, slow, got 'slwo' (did you mean "
                    "'slow'?)");
}

TEST_CASE("errors in overrides name the override", "[settings]") {
  CHECK_THROWS_WITH(parse("name: a\n", {"train.steps=abc"}),
                    "command line 'train.steps=abc': train.steps: expected an integer, got 'abc'");
  CHECK_THROWS_WITH(parse("name: a\n", {"train.stpes=3"}),
                    "command line 'train.stpes=3': unknown key 'train.stpes' (did you mean "
                    "'train.steps'?)");
}

TEST_CASE("settings errors are ConfigErrors with exit code 2", "[settings]") {
  try {
    parse("name: a\ntrain:\n  steps: 0\n");
    FAIL("expected a ConfigError");
  } catch (const ConfigError& e) {
    CHECK(e.exit_code() == 2);
  }
}

TEST_CASE("runtime section: device, threads, seed, allow_nonfinite_obs", "[settings][runtime]") {
  const auto runtime = [](const std::string& body) {
    return parse_settings<experiment::ExperimentSettings>(
               load_config_text("name: r\nruntime:\n" + body, "r.yaml"))
        .runtime;
  };
  CHECK(runtime("  device: auto\n").device.kind == DeviceSpec::Kind::Auto);
  CHECK(runtime("  device: cpu\n").device.kind == DeviceSpec::Kind::Cpu);
  CHECK(runtime("  device: cuda:1\n").device.index == 1);
  CHECK(runtime("  device: cuda:1\n").device.str() == "cuda:1");
  CHECK(runtime("  threads: auto\n").threads.value == 0);
  CHECK(runtime("  threads: 3\n").threads.value == 3);
  CHECK(runtime("  seed: 42\n").seed == 42);
  CHECK_FALSE(runtime("  seed: 1\n").allow_nonfinite_obs);  // refused unless asked for
  CHECK(runtime("  allow_nonfinite_obs: true\n").allow_nonfinite_obs);
  CHECK_THROWS_WITH(runtime("  device: gpu\n"),
                    "r.yaml:3: runtime.device: expected auto, cpu, cuda or cuda:N, got 'gpu'");
  CHECK_THROWS_WITH(runtime("  threads: 0\n"),
                    "r.yaml:3: runtime.threads: expected auto or an integer >= 1, got '0'");
  CHECK_THROWS_WITH(runtime("  seed: abc\n"), Catch::Contains("runtime.seed: expected a non-negative"));
}

TEST_CASE("the resolved YAML lists every setting and parses back to the same values", "[settings]") {
  const Config config = load_config_text("name: a\ntrain:\n  lr: 0.003\n  sizes: [7]\n", "exp.yaml");
  const OuterSettings first = parse_settings<OuterSettings>(config);
  const std::string text = yaml_text(settings_to_yaml(first));
  CHECK_THAT(text, Catch::Contains("steps: 100"));  // a default that was not written
  CHECK_THAT(text, Catch::Contains("lr: 0.003"));
  const OuterSettings second = parse_settings<OuterSettings>(load_config_text(text, "resolved.yaml"));
  CHECK(second.name == first.name);
  CHECK(second.train.lr == first.train.lr);
  CHECK(second.train.steps == first.train.steps);
  CHECK(second.train.sizes == first.train.sizes);
  CHECK(second.train.mode == first.train.mode);
}

TEST_CASE("doubles are written as the shortest text that reads back exactly", "[settings]") {
  CHECK(hcp::detail::format_double(1e-4) == "0.0001");
  CHECK(hcp::detail::format_double(0.1) == "0.1");
  CHECK(hcp::detail::format_double(2.0) == "2.0");
  const double third = 1.0 / 3.0;
  CHECK(std::strtod(hcp::detail::format_double(third).c_str(), nullptr) == third);
}
