// Decoding D3IL's Avoiding human demonstrations (one pickle per demo, docs/data.md), without
// LibTorch or HDF5 (the fuzzer builds it alone: test/fuzz/).
//
// Each file holds {'robot': {'des_c_pos': (n, 3) float64, 'c_pos': (n, 3) float64, ...}}:
// the commanded and the measured end-effector position. Our layout (4-d state, 2-d action):
//   obs "state" [n, 4] = [des_c_pos[:, :2], c_pos[:, :2]]
//   action [n, 2]      = des_c_pos[t+1, :2] - des_c_pos[t, :2], and 0 for the last step
// Pickles are decoded by hcp::pickle (no Python, nothing from a file executed).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "hcp/data/pickle_value.h"

namespace hcp::data {

/// One demonstration in the pickle's float64 precision (before conversion to float32).
struct D3ilDemo {
  std::string source_file;     ///< file name, e.g. "env_017_00.pkl"
  std::int64_t steps = 0;      ///< n
  std::vector<double> obs;     ///< [n, 4] row-major
  std::vector<double> action;  ///< [n, 2] row-major
};

/// The observation key D3IL Avoiding data is stored under.
inline constexpr const char* kD3ilObsKey = "state";

/// Decodes one pickle file. Throws hcp::Error naming the file for anything unexpected.
D3ilDemo read_d3il_demo(const std::filesystem::path& file);

/// The demo in an already decoded pickle (`name` prefixes every error): the structure checks
/// alone. Refuses a root that is not a dict, a missing or non-dict 'robot', a missing, non-array,
/// non-float or non-(n, >=2) des_c_pos / c_pos, a NaN or Inf (naming its row), and row counts
/// that differ.
D3ilDemo d3il_demo_from_value(const pickle::Value& root, const std::string& name);

/// All *.pkl files of `dir` in sorted name order; throws when there are none.
std::vector<std::filesystem::path> d3il_demo_files(const std::filesystem::path& dir);

}  // namespace hcp::data
