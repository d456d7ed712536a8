#include "gateway/source/hw/sysfs_dir.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {
namespace {

std::error_code errno_code() noexcept {
  return {errno, std::system_category()};
}

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ' || s.back() == '\t')) {
    s.remove_suffix(1);
  }
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  return s;
}

}  // namespace

FixedPath& FixedPath::append(std::string_view s) noexcept {
  if (overflow_) return *this;
  if (len_ + s.size() + 1 > kCapacity) {
    overflow_ = true;
    return *this;
  }
  std::memcpy(buf_.data() + len_, s.data(), s.size());
  len_ += s.size();
  buf_[len_] = '\0';
  return *this;
}

FixedPath& FixedPath::join(std::string_view s) noexcept {
  if (len_ > 0 && buf_[len_ - 1] != '/') append("/");
  return append(s);
}

SysfsDir& SysfsDir::operator=(SysfsDir&& o) noexcept {
  if (this != &o) {
    close();
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

std::error_code SysfsDir::open(const char* path, const SysfsDir* parent) noexcept {
  close();
  const int dirfd = parent != nullptr ? parent->fd_ : AT_FDCWD;
  const int fd = ::openat(dirfd, path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno_code();
  fd_ = fd;
  return {};
}

void SysfsDir::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool SysfsDir::exists(const char* rel) const noexcept {
  struct stat st {};
  return fd_ >= 0 && ::fstatat(fd_, rel, &st, 0) == 0;
}

std::expected<std::string_view, std::error_code> SysfsDir::read_text(
    const char* rel, std::span<char> buf) const noexcept {
  if (fd_ < 0) return std::unexpected(std::make_error_code(std::errc::bad_file_descriptor));
  const int fd = ::openat(fd_, rel, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::unexpected(errno_code());
  std::size_t used = 0;
  for (;;) {
    if (used == buf.size()) break;
    const ssize_t n = ::read(fd, buf.data() + used, buf.size() - used);
    if (n < 0) {
      if (errno == EINTR) continue;
      const auto ec = errno_code();
      ::close(fd);
      return std::unexpected(ec);
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  ::close(fd);
  return trim(std::string_view(buf.data(), used));
}

std::expected<long long, std::error_code> SysfsDir::read_int(const char* rel) const noexcept {
  std::array<char, 64> buf{};
  auto text = read_text(rel, buf);
  if (!text) return std::unexpected(text.error());
  return parse_attr_int(*text);
}

std::expected<double, std::error_code> SysfsDir::read_double(const char* rel) const noexcept {
  std::array<char, 64> buf{};
  auto text = read_text(rel, buf);
  if (!text) return std::unexpected(text.error());
  return parse_attr_double(*text);
}

std::error_code SysfsDir::write_text(const char* rel, std::string_view value) const noexcept {
  if (fd_ < 0) return std::make_error_code(std::errc::bad_file_descriptor);
  std::array<char, 256> buf{};
  if (value.size() + 1 > buf.size()) return make_error_code(HwErrc::kPathTooLong);
  std::memcpy(buf.data(), value.data(), value.size());
  buf[value.size()] = '\n';
  // O_TRUNC makes the stand-in trees of the tests behave like sysfs (ignored by sysfs itself).
  const int fd = ::openat(fd_, rel, O_WRONLY | O_TRUNC | O_CLOEXEC);
  if (fd < 0) return errno_code();
  ssize_t n;
  do {
    n = ::write(fd, buf.data(), value.size() + 1);
  } while (n < 0 && errno == EINTR);
  const auto ec = n < 0 ? errno_code() : std::error_code{};
  ::close(fd);
  return ec;
}

std::error_code SysfsDir::write_int(const char* rel, long long value) const noexcept {
  std::array<char, 32> buf{};
  auto [ptr, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), value);
  if (ec != std::errc{}) return std::make_error_code(ec);
  return write_text(rel, std::string_view(buf.data(), static_cast<std::size_t>(ptr - buf.data())));
}

std::error_code SysfsDir::write_double(const char* rel, double value) const noexcept {
  std::array<char, 64> buf{};
  // Shortest round-trip form; integers print without a fraction ("1000"), which every driver
  // accepts (many parse sampling_frequency with kstrtoint / iio_str_to_fixpoint).
  const auto res = fmt::format_to_n(buf.data(), buf.size(), "{}", value);
  return write_text(rel, std::string_view(buf.data(), res.size));
}

std::expected<int, std::error_code> SysfsDir::open_attr(const char* rel) const noexcept {
  if (fd_ < 0) return std::unexpected(std::make_error_code(std::errc::bad_file_descriptor));
  const int fd = ::openat(fd_, rel, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::unexpected(errno_code());
  return fd;
}

std::error_code SysfsDir::list(EntryFn fn, void* ctx) const noexcept {
  if (fd_ < 0) return std::make_error_code(std::errc::bad_file_descriptor);
  // A private descriptor: getdents64 keeps a position, and fd_ is shared by the other calls.
  const int fd = ::openat(fd_, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno_code();
  alignas(8) std::array<char, 4096> buf{};
  std::error_code result;
  for (;;) {
    const ssize_t n = ::getdents64(fd, buf.data(), buf.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      result = errno_code();
      break;
    }
    if (n == 0) break;
    bool stop = false;
    for (ssize_t off = 0; off < n;) {
      const auto* d = reinterpret_cast<const struct dirent64*>(buf.data() + off);
      off += d->d_reclen;
      const std::string_view name(d->d_name);
      if (name == "." || name == "..") continue;
      if (!fn(ctx, name)) {
        stop = true;
        break;
      }
    }
    if (stop) break;
  }
  ::close(fd);
  return result;
}

std::expected<double, std::error_code> parse_attr_double(std::string_view text) noexcept {
  text = trim(text);
  double v = 0.0;
  const auto* last = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), last, v);
  if (ec != std::errc{} || ptr != last || text.empty()) {
    return std::unexpected(make_error_code(HwErrc::kAttributeInvalid));
  }
  return v;
}

std::expected<long long, std::error_code> parse_attr_int(std::string_view text) noexcept {
  text = trim(text);
  long long v = 0;
  const auto* last = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), last, v);
  if (ec != std::errc{} || ptr != last || text.empty()) {
    return std::unexpected(make_error_code(HwErrc::kAttributeInvalid));
  }
  return v;
}

}  // namespace agw::gateway::source::hw
