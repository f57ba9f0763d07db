// The YAML files of configs/ and experiments/, compiled into the binary at build time
// (cmake/EmbedFiles.cmake), so that `hcp run` works from any folder without the source tree.
#pragma once

#include <string>
#include <vector>

namespace hcp {

/// Contents of an embedded file by repository-relative path ("configs/env/avoiding.yaml"), or
/// nullptr when there is none.
const std::string* find_embedded_file(const std::string& path);

/// All embedded paths, sorted.
std::vector<std::string> embedded_file_paths();

}  // namespace hcp
