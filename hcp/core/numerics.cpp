#include "hcp/core/numerics.h"

#include <ATen/Context.h>
#include <ATen/Version.h>
#include <dlfcn.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

#include "hcp/core/error.h"
#include "hcp/core/text.h"

namespace hcp {
namespace {

std::atomic<bool> g_portable{false};

std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}
std::vector<std::string> g_argv;  // main's argv, when the program may re-execute itself

// The line of /proc/cpuinfo that lists the flags, split; empty where there is none.
std::vector<std::string> cpuinfo_flags() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("flags", 0) == 0 && line.find(':') != std::string::npos) {
      std::istringstream words(line.substr(line.find(':') + 1));
      std::vector<std::string> flags;
      for (std::string w; words >> w;) flags.push_back(w);
      return flags;
    }
  }
  return {};
}

std::string openblas_core() {
  using CoreFn = char* (*)();
  auto* core = reinterpret_cast<CoreFn>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  return core ? std::string(core()) : std::string();
}

// ATen's own report of the capability its kernels dispatch to ("CPU capability usage: AVX2"),
// lower-cased; its accessor is not exported by LibTorch 1.13.
std::string aten_capability() {
  const std::string config = at::show_config();
  const std::string tag = "CPU capability usage: ";
  const size_t at = config.find(tag);
  if (at == std::string::npos) return "unknown";
  std::string value = config.substr(at + tag.size());
  return lower(value.substr(0, value.find_first_of(" \n")));
}

void warn_kept_once(const std::vector<std::string>& kept) {
  static std::once_flag once;
  std::call_once(once, [&] {
    spdlog::warn(
        "runtime.numerics: portable keeps {} from the environment: results match other "
        "machines only where the same value is set",
        join(kept, ", "));
  });
}

[[noreturn]] void reexec(const std::vector<std::string>& missing) {
  for (const auto& v : portable_variables()) {
    if (std::getenv(v.name) == nullptr || *std::getenv(v.name) == '\0') setenv(v.name, v.value, 1);
  }
  setenv("HCP_NUMERICS_REEXEC", "1", 1);
  spdlog::debug("runtime.numerics: portable: setting {} and starting again", join(missing, " "));
  spdlog::default_logger()->flush();
  std::fflush(nullptr);
  std::vector<char*> argv;
  for (std::string& a : g_argv) argv.push_back(a.data());
  argv.push_back(nullptr);
  execv("/proc/self/exe", argv.data());
  throw Error(std::string("runtime.numerics: portable: re-executing the program failed (") +
              std::strerror(errno) + ")");
}

}  // namespace

bool portable_value_agrees(const std::string& name, const std::string& value) {
  const std::string v = lower(value);
  for (const auto& p : portable_variables()) {
    if (name == p.name && v == lower(p.value)) return true;
  }
  // OpenBLAS's Zen core runs the Haswell kernels with the same blocking: the same floats
  // (docs/reproducibility.md has the check).
  return name == "OPENBLAS_CORETYPE" && v == "zen";
}

const char* numerics_name(Numerics mode) {
  return mode == Numerics::portable ? "portable" : "native";
}

const std::vector<NumericsVariable>& portable_variables() {
  static const std::vector<NumericsVariable> variables = {
      {"ATEN_CPU_CAPABILITY", "avx2"},
      {"OPENBLAS_CORETYPE", "Haswell"},
      {"HCP_MAX_CPU_ISA", "avx2"},
  };
  return variables;
}

std::string cpu_simd_flags() {
  static const char* const kOrder[] = {"sse4_2",   "avx",         "avx2",        "fma",
                                       "f16c",     "avx512f",     "avx512bw",    "avx512vl",
                                       "avx512dq", "avx512_vnni", "avx512_bf16", "amx_bf16"};
  const std::vector<std::string> flags = cpuinfo_flags();
  std::vector<std::string> present;
  for (const char* f : kOrder) {
    for (const std::string& g : flags) {
      if (g == f) {
        present.push_back(f);
        break;
      }
    }
  }
  return join(present, " ");
}

std::string missing_portable_flags(const std::string& flags) {
  std::vector<std::string> missing;
  std::istringstream words(flags);
  bool avx2 = false, fma = false;
  for (std::string w; words >> w;) {
    avx2 = avx2 || w == "avx2";
    fma = fma || w == "fma";
  }
  if (!avx2) missing.push_back("avx2");
  if (!fma) missing.push_back("fma");
  return join(missing, " and ");
}

void allow_numerics_reexec(int argc, char** argv) { g_argv.assign(argv, argv + argc); }

bool portable_numerics() { return g_portable.load(); }

NumericsState numerics_state() {
  NumericsState state;
  state.mode = portable_numerics() ? Numerics::portable : Numerics::native;
  state.cpu_flags = cpu_simd_flags();
  state.openblas_core = openblas_core();
  state.aten_capability = aten_capability();
  if (state.mode == Numerics::portable) {
    for (const auto& v : portable_variables()) {
      const char* found = std::getenv(v.name);
      if (found != nullptr && !portable_value_agrees(v.name, found)) {
        state.kept.push_back(std::string(v.name) + "=" + found + " (portable: " + v.value + ")");
      }
    }
  }
  return state;
}

NumericsState apply_numerics(Numerics mode) {
  if (mode == Numerics::native) {
    g_portable = false;
    return numerics_state();
  }
  std::string flags = cpu_simd_flags();
#if defined(__x86_64__)
  // Where /proc/cpuinfo is unreadable, the compiler's own detection.
  if (flags.empty()) {
    if (__builtin_cpu_supports("avx2")) flags += "avx2 ";
    if (__builtin_cpu_supports("fma")) flags += "fma";
  }
#endif
  if (const std::string missing = missing_portable_flags(flags); !missing.empty()) {
    throw ConfigError("runtime.numerics: portable needs a CPU with AVX2 and FMA; this one lacks " +
                      missing + " (use runtime.numerics=native)");
  }
  std::vector<std::string> missing;
  for (const auto& v : portable_variables()) {
    const char* found = std::getenv(v.name);
    if (found == nullptr || *found == '\0') missing.push_back(std::string(v.name) + "=" + v.value);
  }
  if (!missing.empty()) {
    if (std::getenv("HCP_NUMERICS_REEXEC") != nullptr) {
      throw Error("runtime.numerics: portable: " + join(missing, " ") +
                  " still unset after starting again");
    }
    if (g_argv.empty()) {
      throw ConfigError(
          "runtime.numerics: portable must be in place before the program starts: "
          "run it through hcp, or set " +
          join(missing, " ") + " in the environment");
    }
    reexec(missing);
  }
  at::globalContext().setUserEnabledMkldnn(false);
  g_portable = true;
  NumericsState state = numerics_state();
  if (!state.kept.empty()) warn_kept_once(state.kept);
  return state;
}

std::string NumericsState::describe() const {
  std::string text = numerics_name(mode);
  text += " (ATen " + aten_capability + ", OpenBLAS " +
          (openblas_core.empty() ? std::string("not loaded") : openblas_core);
  if (mode == Numerics::portable) {
    text += ", hcp avx2, 1 intra-op thread per worker";
    if (!kept.empty()) text += "; kept from the environment: " + join(kept, ", ");
  } else {
    text += ", hcp's kernels for this CPU";
  }
  return text + ")";
}

}  // namespace hcp
