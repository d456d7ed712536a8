// common/src/text_file.cpp — POSIX implementation (mkstemp + rename in the same directory, so
// that the rename is atomic; fsync of the file before and of the directory after the rename).
#include "common/text_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

namespace agw::common {
namespace {

FileError system_error(const std::filesystem::path& file, std::string_view what, int err) {
  return FileError{std::error_code(err, std::system_category()), file.string(),
                   fmt::format("{}: {}", what, std::strerror(err))};
}

std::filesystem::path directory_of(const std::filesystem::path& target) {
  return target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
}

/// fsync(2) of a directory, so that a rename in it survives a crash. EINVAL (a file system
/// without fsync of directories) counts as done, as for the file itself.
int sync_directory(const std::filesystem::path& dir) noexcept {
  int fd = -1;
  do {
    fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) return errno;
  const int err = (::fsync(fd) != 0 && errno != EINVAL) ? errno : 0;
  ::close(fd);
  return err;
}

}  // namespace

std::expected<std::string, FileError> read_text_file(const std::filesystem::path& path,
                                                     std::size_t max_bytes) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return std::unexpected(system_error(path, "cannot open", errno));
  struct stat st {};
  if (::fstat(::fileno(f), &st) == 0 && S_ISREG(st.st_mode) &&
      static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    std::fclose(f);
    return std::unexpected(
        FileError{std::make_error_code(std::errc::file_too_large), path.string(),
                  fmt::format("file of {} bytes is larger than the limit of {} bytes", st.st_size,
                              max_bytes)});
  }
  std::string text;
  char buffer[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) {
    if (n > max_bytes - std::min(max_bytes, text.size())) {  // grew since fstat, or not regular
      std::fclose(f);
      return std::unexpected(
          FileError{std::make_error_code(std::errc::file_too_large), path.string(),
                    fmt::format("file larger than the limit of {} bytes", max_bytes)});
    }
    text.append(buffer, n);
  }
  const int err = std::ferror(f) ? errno : 0;
  std::fclose(f);
  if (err != 0) return std::unexpected(system_error(path, "cannot read", err));
  return text;
}

std::expected<AtomicTextFile, FileError> AtomicTextFile::create(
    const std::filesystem::path& target) {
  const std::string pattern =
      (directory_of(target) / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  const int fd = ::mkostemp(name.data(), O_CLOEXEC);
  if (fd < 0)
    return std::unexpected(system_error(target, "cannot create a file next to it", errno));
  std::FILE* f = ::fdopen(fd, "wb");
  if (f == nullptr) {
    const int err = errno;
    ::close(fd);
    ::unlink(name.data());
    return std::unexpected(system_error(target, "cannot open", err));
  }
  static constexpr std::size_t kBuffer = 1 << 18;
  std::setvbuf(f, nullptr, _IOFBF, kBuffer);
  return AtomicTextFile(target, std::filesystem::path(name.data()), f);
}

AtomicTextFile::AtomicTextFile(AtomicTextFile&& other) noexcept
    : target_(std::move(other.target_)),
      temp_(std::move(other.temp_)),
      file_(std::exchange(other.file_, nullptr)),
      write_errno_(other.write_errno_) {}

AtomicTextFile& AtomicTextFile::operator=(AtomicTextFile&& other) noexcept {
  if (this != &other) {
    discard();
    target_ = std::move(other.target_);
    temp_ = std::move(other.temp_);
    file_ = std::exchange(other.file_, nullptr);
    write_errno_ = other.write_errno_;
  }
  return *this;
}

AtomicTextFile::~AtomicTextFile() {
  discard();
}

void AtomicTextFile::discard() noexcept {
  if (file_ == nullptr) return;
  std::fclose(file_);
  file_ = nullptr;
  ::unlink(temp_.c_str());
}

void AtomicTextFile::write(std::string_view text) noexcept {
  if (file_ == nullptr || write_errno_ != 0 || text.empty()) return;
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size())
    write_errno_ = errno ? errno : EIO;
}

std::expected<void, FileError> AtomicTextFile::commit() {
  if (file_ == nullptr) return std::unexpected(system_error(target_, "already closed", EBADF));
  if (write_errno_ == 0 && std::fflush(file_) != 0) write_errno_ = errno;
  // mkstemp creates 0600; an output file gets the usual rw-r--r--.
  if (write_errno_ == 0 && ::fchmod(::fileno(file_), 0644) != 0) write_errno_ = errno;
  if (write_errno_ == 0 && ::fsync(::fileno(file_)) != 0 && errno != EINVAL) write_errno_ = errno;
  const int close_result = std::fclose(file_);
  file_ = nullptr;
  if (write_errno_ == 0 && close_result != 0) write_errno_ = errno;
  if (write_errno_ != 0) {
    ::unlink(temp_.c_str());
    return std::unexpected(system_error(target_, "cannot write", write_errno_));
  }
  if (::rename(temp_.c_str(), target_.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp_.c_str());
    return std::unexpected(
        system_error(target_, "cannot rename the finished file into place", err));
  }
  if (const int err = sync_directory(directory_of(target_)); err != 0)
    return std::unexpected(system_error(
        target_, "in place, but its directory cannot be synced (durability unknown)", err));
  return {};
}

}  // namespace agw::common
