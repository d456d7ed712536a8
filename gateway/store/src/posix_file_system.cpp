// PosixFileSystem: thin wrappers over open/write/fsync/close/rename/unlink with EINTR retried.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>

#include "gateway/store/file_system.hpp"

namespace agw::gateway::store {
namespace {

std::error_code last_error() noexcept {
  return {errno, std::system_category()};
}

}  // namespace

std::expected<int, std::error_code> PosixFileSystem::create_truncate(const std::string& path,
                                                                     unsigned mode) noexcept {
  for (;;) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW,
                          static_cast<mode_t>(mode));
    if (fd >= 0) return fd;
    if (errno != EINTR) return std::unexpected(last_error());
  }
}

std::expected<std::size_t, std::error_code> PosixFileSystem::write(
    int fd, std::span<const char> bytes) noexcept {
  for (;;) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno != EINTR) return std::unexpected(last_error());
  }
}

std::error_code PosixFileSystem::fsync(int fd) noexcept {
  for (;;) {
    if (::fsync(fd) == 0) return {};
    if (errno != EINTR) return last_error();
  }
}

std::error_code PosixFileSystem::close(int fd) noexcept {
  // Linux releases the descriptor even when close() fails (also on EINTR): never retry.
  if (::close(fd) == 0) return {};
  return last_error();
}

std::error_code PosixFileSystem::rename(const std::string& from, const std::string& to) noexcept {
  if (::rename(from.c_str(), to.c_str()) == 0) return {};
  return last_error();
}

std::error_code PosixFileSystem::fsync_directory(const std::string& directory) noexcept {
  int fd = -1;
  for (;;) {
    fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) break;
    if (errno != EINTR) return last_error();
  }
  std::error_code ec = fsync(fd);
  ::close(fd);
  return ec;
}

std::error_code PosixFileSystem::remove(const std::string& path) noexcept {
  if (::unlink(path.c_str()) == 0) return {};
  return last_error();
}

std::expected<std::string, std::error_code> PosixFileSystem::read_file(const std::string& path,
                                                                       std::size_t max_bytes) {
  int fd = -1;
  for (;;) {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
    if (fd >= 0) break;
    if (errno != EINTR) return std::unexpected(last_error());
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};

  struct stat st {};
  if (::fstat(fd, &st) != 0) return std::unexpected(last_error());
  if (S_ISDIR(st.st_mode)) return std::unexpected(std::make_error_code(std::errc::is_a_directory));
  if (!S_ISREG(st.st_mode))
    return std::unexpected(std::make_error_code(std::errc::invalid_argument));
  if (static_cast<std::size_t>(st.st_size) > max_bytes)
    return std::unexpected(std::make_error_code(std::errc::file_too_large));

  std::string text;
  text.resize(static_cast<std::size_t>(st.st_size));
  std::size_t used = 0;
  for (;;) {
    if (used == text.size()) {
      // The file may have grown since fstat: read on (bounded by max_bytes).
      if (text.size() >= max_bytes + 1) break;
      text.resize(std::min(max_bytes + 1, text.size() + 4096));
    }
    const ssize_t n = ::read(fd, text.data() + used, text.size() - used);
    if (n < 0) {
      if (errno == EINTR) continue;
      return std::unexpected(last_error());
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  if (used > max_bytes) return std::unexpected(std::make_error_code(std::errc::file_too_large));
  text.resize(used);
  return text;
}

}  // namespace agw::gateway::store
