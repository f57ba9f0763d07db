// libFuzzer harness: the D3IL importer's structure checks on whatever the pickle reader decodes
// (hcp::data::d3il_demo_from_value). A decoded demo must satisfy the layout invariants.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "hcp/core/error.h"
#include "hcp/data/d3il_demo.h"
#include "hcp/data/pickle_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const hcp::pickle::Value root = hcp::pickle::read_pickle_bytes(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz");
    const hcp::data::D3ilDemo demo = hcp::data::d3il_demo_from_value(root, "fuzz.pkl");
    const auto n = static_cast<std::size_t>(demo.steps);
    if (demo.steps < 1 || demo.obs.size() != 4 * n || demo.action.size() != 2 * n) std::abort();
  } catch (const hcp::Error&) {
  }
  return 0;
}
