#include "hcp/core/file_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace hcp {
namespace {

int open_lock_file(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw Error("cannot open the lock file " + path.string() + ": " + std::strerror(errno));
  }
  return fd;
}

std::string read_holder(int fd) {
  char buffer[32] = {};
  const ssize_t n = ::pread(fd, buffer, sizeof(buffer) - 1, 0);
  std::string text = n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : std::string();
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

}  // namespace

FileLock::FileLock(int fd, std::filesystem::path path) : fd_(fd), path_(std::move(path)) {}

std::optional<FileLock> FileLock::try_acquire(const std::filesystem::path& path,
                                              std::string* holder) {
  const int fd = open_lock_file(path);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    if (holder != nullptr) *holder = read_holder(fd);
    ::close(fd);
    if (error == EWOULDBLOCK) return std::nullopt;
    throw Error("cannot lock " + path.string() + ": " + std::strerror(error));
  }
  FileLock lock(fd, path);
  lock.write_pid();
  return lock;
}

FileLock FileLock::acquire(const std::filesystem::path& path) {
  const int fd = open_lock_file(path);
  int rc = 0;
  while ((rc = ::flock(fd, LOCK_EX)) != 0 && errno == EINTR) {
  }
  if (rc != 0) {
    const int error = errno;
    ::close(fd);
    throw Error("cannot lock " + path.string() + ": " + std::strerror(error));
  }
  FileLock lock(fd, path);
  lock.write_pid();
  return lock;
}

void FileLock::write_pid() {
  const std::string pid = std::to_string(::getpid()) + "\n";
  // The pid is informational (the lock is the flock), so a failed write is not an error.
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] const ssize_t written = ::pwrite(fd_, pid.data(), pid.size(), 0);
  }
}

FileLock::FileLock(FileLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), path_(std::move(other.path_)) {}

FileLock& FileLock::operator=(FileLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
  }
  return *this;
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace hcp
