#include "hcp/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "hcp/core/error.h"

namespace fs = std::filesystem;

namespace hcp {
namespace {

// ".name.tmp-<pid>-<counter>.ext": hidden, unique per process and call, same folder as the target
// (rename is only atomic within one file system), extension kept for format-sniffing writers.
fs::path temporary_path_for(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string name = "." + target.stem().string() + ".tmp-" + std::to_string(::getpid()) +
                           "-" + std::to_string(counter++) + target.extension().string();
  return folder / name;
}

void ensure_parent_exists(const fs::path& target) {
  if (!target.has_parent_path()) return;
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec) {
    throw Error("cannot create folder '" + target.parent_path().string() + "': " + ec.message());
  }
}

void fsync_path(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw Error("cannot reopen '" + path.string() + "': " + std::strerror(errno));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) throw Error("cannot flush '" + path.string() + "' to disk: " + std::strerror(errno));
}

void remove_quietly(const fs::path& path) {
  std::error_code ignored;
  fs::remove(path, ignored);
}

}  // namespace

void write_path_atomic(const fs::path& target,
                       const std::function<void(const fs::path& temporary)>& write) {
  ensure_parent_exists(target);
  const fs::path temporary = temporary_path_for(target);
  try {
    write(temporary);
    if (!fs::exists(temporary)) {
      throw Error("writing '" + target.string() + "' produced no file");
    }
    fsync_path(temporary);
    std::error_code ec;
    fs::rename(temporary, target, ec);
    if (ec) throw Error("cannot move '" + temporary.string() + "' to '" + target.string() +
                        "': " + ec.message());
  } catch (...) {
    remove_quietly(temporary);
    throw;
  }
}

void write_file_atomic(const fs::path& target, const std::function<void(std::ostream&)>& write) {
  write_path_atomic(target, [&](const fs::path& temporary) {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw Error("cannot open '" + temporary.string() + "' for writing");
    write(out);
    out.flush();
    if (!out) throw Error("write to '" + target.string() + "' failed (disk full?)");
  });
}

void write_file_atomic(const fs::path& target, std::string_view contents) {
  write_file_atomic(target, [&](std::ostream& out) {
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  });
}

}  // namespace hcp
