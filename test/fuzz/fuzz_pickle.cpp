// libFuzzer harness: the restricted pickle reader on arbitrary bytes (D3IL data is pickles from
// outside). Any hcp::Error is a refusal, the expected outcome; a crash, a sanitizer report, an
// escaping exception of another type or a hang is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "hcp/core/error.h"
#include "hcp/data/pickle_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const hcp::pickle::Value value = hcp::pickle::read_pickle_bytes(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz");
    (void)value.kind_name();
  } catch (const hcp::Error&) {
  }
  return 0;
}
