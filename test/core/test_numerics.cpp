// runtime.numerics (hcp/core/numerics.h) in one process: the flag check, the values that agree
// with portable's, and the error when portable cannot be put in place without starting again.
// The whole mode, re-execution included, is checked through the binary in
// test/cli/test_cli_numerics.cpp.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "hcp/core/error.h"
#include "hcp/core/numerics.h"
#include "hcp/core/runtime.h"

TEST_CASE("portable numerics names the missing AVX2 or FMA flag", "[numerics]") {
  CHECK(hcp::missing_portable_flags("sse4_2 avx avx2 fma") == "");
  CHECK(hcp::missing_portable_flags("sse4_2 avx avx2") == "fma");
  CHECK(hcp::missing_portable_flags("sse4_2 avx fma") == "avx2");
  CHECK(hcp::missing_portable_flags("sse4_2") == "avx2 and fma");
  CHECK(hcp::missing_portable_flags("") == "avx2 and fma");
}

TEST_CASE("values found in the environment agree with portable's only where the floats do",
          "[numerics]") {
  CHECK(hcp::portable_value_agrees("OPENBLAS_CORETYPE", "Haswell"));
  CHECK(hcp::portable_value_agrees("OPENBLAS_CORETYPE", "HASWELL"));
  CHECK(hcp::portable_value_agrees("OPENBLAS_CORETYPE", "Zen"));
  CHECK_FALSE(hcp::portable_value_agrees("OPENBLAS_CORETYPE", "SkylakeX"));
  CHECK_FALSE(hcp::portable_value_agrees("OPENBLAS_CORETYPE", "Sandybridge"));
  CHECK(hcp::portable_value_agrees("ATEN_CPU_CAPABILITY", "avx2"));
  CHECK_FALSE(hcp::portable_value_agrees("ATEN_CPU_CAPABILITY", "default"));
  CHECK_FALSE(hcp::portable_value_agrees("HCP_MAX_CPU_ISA", "avx512"));
}

TEST_CASE("portable numerics in a process that cannot start again names what to set",
          "[numerics]") {
  // Without portable's variables, whatever this process was started with (restored below).
  std::vector<std::pair<std::string, std::string>> saved;
  std::vector<std::string> names = {"HCP_NUMERICS_REEXEC"};
  for (const auto& v : hcp::portable_variables()) names.emplace_back(v.name);
  for (const std::string& name : names) {
    if (const char* found = std::getenv(name.c_str())) saved.emplace_back(name, found);
    unsetenv(name.c_str());
  }
  hcp::RuntimeSettings settings;
  settings.numerics = "portable";
  // The test binary never calls allow_numerics_reexec, so nothing re-executes; the throw comes
  // before the process is changed.
  CHECK_THROWS_AS(hcp::apply_runtime(settings), hcp::ConfigError);
  try {
    hcp::apply_runtime(settings);
  } catch (const hcp::ConfigError& e) {
    const std::string what = e.what();
    CHECK_THAT(what, Catch::Contains("runtime.numerics: portable"));
    CHECK_THAT(what, Catch::Contains("OPENBLAS_CORETYPE=Haswell") ||
                         Catch::Contains("ATEN_CPU_CAPABILITY=avx2") ||
                         Catch::Contains("HCP_MAX_CPU_ISA=avx2") ||
                         Catch::Contains("lacks"));  // a CPU without AVX2 or FMA
  }
  CHECK_FALSE(hcp::portable_numerics());
  for (const auto& [name, value] : saved) setenv(name.c_str(), value.c_str(), 1);
}

TEST_CASE("native numerics reports the kernels in use", "[numerics]") {
  const hcp::NumericsState state = hcp::apply_numerics(hcp::Numerics::native);
  CHECK_FALSE(hcp::portable_numerics());
  CHECK(state.mode == hcp::Numerics::native);
  CHECK_THAT(state.describe(), Catch::StartsWith("native (ATen "));
  CHECK(state.kept.empty());
}
