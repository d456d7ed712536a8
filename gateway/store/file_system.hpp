// gateway/store/file_system.hpp — the file-system calls the calibration store makes, one virtual
// per step, so that tests can fail each step of an atomic save (create, write, fsync, close,
// rename, directory fsync) and check that the previous calibration stays loadable.
//
// Contract: every call reports failure as a std::error_code (errno values, system_category);
// none throws. write() may write fewer bytes than asked (a short write), as write(2) does.
#pragma once

#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <system_error>

namespace agw::gateway::store {

class FileSystem {
 public:
  virtual ~FileSystem() = default;
  FileSystem() = default;
  FileSystem(const FileSystem&) = delete;
  FileSystem& operator=(const FileSystem&) = delete;

  /// Creates `path` or truncates it, for writing only; never follows a symlink at `path`.
  /// Returns a descriptor owned by the caller (release it with close()).
  virtual std::expected<int, std::error_code> create_truncate(const std::string& path,
                                                              unsigned mode) noexcept = 0;
  /// One write; returns the bytes written (possibly fewer than bytes.size()).
  virtual std::expected<std::size_t, std::error_code> write(
      int fd, std::span<const char> bytes) noexcept = 0;
  virtual std::error_code fsync(int fd) noexcept = 0;
  /// Closes fd in every case; the error is the one close(2) reported (data may be lost).
  virtual std::error_code close(int fd) noexcept = 0;
  /// Atomically replaces `to` by `from` (same file system).
  virtual std::error_code rename(const std::string& from, const std::string& to) noexcept = 0;
  /// Makes a rename in `directory` durable (open O_DIRECTORY + fsync).
  virtual std::error_code fsync_directory(const std::string& directory) noexcept = 0;
  virtual std::error_code remove(const std::string& path) noexcept = 0;
  /// Reads a whole regular file. ENOENT when missing, EISDIR for a directory, EINVAL for
  /// another non-regular file, EFBIG when it is larger than max_bytes.
  virtual std::expected<std::string, std::error_code> read_file(const std::string& path,
                                                                std::size_t max_bytes) = 0;
};

/// The real thing: POSIX calls, EINTR retried.
class PosixFileSystem final : public FileSystem {
 public:
  std::expected<int, std::error_code> create_truncate(const std::string& path,
                                                      unsigned mode) noexcept override;
  std::expected<std::size_t, std::error_code> write(int fd,
                                                    std::span<const char> bytes) noexcept override;
  std::error_code fsync(int fd) noexcept override;
  std::error_code close(int fd) noexcept override;
  std::error_code rename(const std::string& from, const std::string& to) noexcept override;
  std::error_code fsync_directory(const std::string& directory) noexcept override;
  std::error_code remove(const std::string& path) noexcept override;
  std::expected<std::string, std::error_code> read_file(const std::string& path,
                                                        std::size_t max_bytes) override;
};

}  // namespace agw::gateway::store
