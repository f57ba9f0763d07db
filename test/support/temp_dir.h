// A fresh temporary folder per test, removed afterwards.
#pragma once

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace hcp::test {

class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("hcp-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }

  /// Writes `text` to path()/relative, creating folders; returns the full path.
  std::filesystem::path write(const std::string& relative, const std::string& text) const {
    const auto full = path_ / relative;
    std::filesystem::create_directories(full.parent_path());
    std::ofstream(full) << text;
    return full;
  }

 private:
  std::filesystem::path path_;
};

/// The shared reference folder ($HCP_SHARED_DIR when set, else ../shared beside the
/// repository), or "" when absent. HCP_SHARED_DIR=/nonexistent shows what a clone without it does.
inline std::filesystem::path shared_dir() {
  const char* env = std::getenv("HCP_SHARED_DIR");
  const std::filesystem::path dir = env != nullptr
                                        ? std::filesystem::path(env)
                                        : std::filesystem::path(HCP_SOURCE_DIR) / ".." / "shared";
  std::error_code ec;
  return std::filesystem::is_directory(dir, ec) ? dir.lexically_normal() : std::filesystem::path();
}

}  // namespace hcp::test
