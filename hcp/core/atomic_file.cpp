#include "hcp/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <ostream>
#include <streambuf>
#include <system_error>
#include <vector>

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

// An output buffer over a file descriptor that reports every write as done and keeps the first
// errno instead (see write_stream_atomic).
class NeverFailingFileBuf : public std::streambuf {
 public:
  explicit NeverFailingFileBuf(int fd) : fd_(fd) {}
  int error() const { return error_; }

 protected:
  std::streamsize xsputn(const char* data, std::streamsize count) override {
    std::size_t done = 0;
    while (error_ == 0 && done < static_cast<std::size_t>(count)) {
      const ssize_t n = ::write(fd_, data + done, static_cast<std::size_t>(count) - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        error_ = n < 0 ? errno : EIO;
        break;
      }
      done += static_cast<std::size_t>(n);
    }
    return count;
  }
  int_type overflow(int_type ch) override {
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      const char c = traits_type::to_char_type(ch);
      xsputn(&c, 1);
    }
    return traits_type::not_eof(ch);
  }

 private:
  int fd_;
  int error_ = 0;
};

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

void write_stream_atomic(const fs::path& target, const std::function<void(std::ostream&)>& write) {
  write_path_atomic(target, [&](const fs::path& temporary) {
    const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw Error("cannot open '" + temporary.string() + "' for writing: " + std::strerror(errno));
    }
    NeverFailingFileBuf buffer(fd);
    std::ostream out(&buffer);
    try {
      write(out);
    } catch (...) {
      ::close(fd);
      throw;
    }
    const int write_error = buffer.error();
    const int close_error = ::close(fd) != 0 ? errno : 0;
    const int error = write_error != 0 ? write_error : close_error;
    if (error != 0) {
      throw Error("cannot write '" + target.string() + "': " + std::strerror(error) +
                  " (disk full, or a file-size limit?)");
    }
  });
}

int remove_stale_temporaries(const fs::path& folder) {
  int removed = 0;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return 0;
  std::vector<fs::path> stale;
  for (auto it = fs::recursive_directory_iterator(folder, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const std::size_t tmp = name.find(".tmp-");
    if (name.empty() || name[0] != '.' || tmp == std::string::npos) continue;
    std::size_t end = tmp + 5;
    while (end < name.size() && std::isdigit(static_cast<unsigned char>(name[end]))) ++end;
    if (end == tmp + 5 || end >= name.size() || name[end] != '-') continue;
    const std::string pid = name.substr(tmp + 5, end - tmp - 5);
    if (pid == std::to_string(::getpid()) || fs::exists("/proc/" + pid, ec)) continue;
    stale.push_back(it->path());
  }
  for (const auto& path : stale) {
    std::error_code ignored;
    removed += fs::remove_all(path, ignored) > 0 ? 1 : 0;
  }
  return removed;
}

void write_file_atomic(const fs::path& target, std::string_view contents) {
  write_file_atomic(target, [&](std::ostream& out) {
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  });
}

}  // namespace hcp
