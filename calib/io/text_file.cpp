// calib/io/text_file.cpp — POSIX implementation (mkstemp + rename in the same directory, so
// that the rename is atomic).
#include "calib/io/text_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

namespace agw::calib::io {
namespace {

IoError system_error(const std::filesystem::path& file, std::string_view what, int err) {
  return IoError{std::error_code(err, std::system_category()), file.string(), 0, 0,
                 fmt::format("{}: {}", what, std::strerror(err))};
}

}  // namespace

std::expected<std::string, IoError> read_text_file(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return std::unexpected(system_error(path, "cannot open", errno));
  std::string text;
  char buffer[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0)
    text.append(buffer, n);
  const int err = std::ferror(f) ? errno : 0;
  std::fclose(f);
  if (err != 0) return std::unexpected(system_error(path, "cannot read", err));
  return text;
}

std::expected<AtomicTextFile, IoError> AtomicTextFile::create(const std::filesystem::path& target) {
  const std::filesystem::path dir =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string pattern = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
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

std::expected<void, IoError> AtomicTextFile::commit() {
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
  return {};
}

}  // namespace agw::calib::io
