// libFuzzer harness: config loading as `hcp run FILE key=value...` does it. The input is YAML
// text, then NUL-separated command-line overrides. Refusals are hcp::Error (ConfigError with
// file:line); anything else escaping, a crash or a sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hcp/core/config.h"
#include "hcp/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  for (std::size_t start = 0;;) {
    const std::size_t end = input.find('\0', start);
    parts.push_back(
        input.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  const std::vector<std::string> overrides(parts.begin() + 1, parts.end());
  try {
    const hcp::Config config = hcp::load_config_text(parts[0], "fuzz.yaml", overrides);
    (void)config.to_yaml();
  } catch (const hcp::Error&) {
  }
  return 0;
}
