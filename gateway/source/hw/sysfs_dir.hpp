// gateway/source/hw/sysfs_dir.hpp — sysfs attribute access that never allocates, so that the
// IIO device can be (re)discovered and (re)configured from read() after a loss.
//
// Contract:
//  - FixedPath is a bounded, NUL-terminated path builder; overflowing it is an error
//    (ok() == false), never a truncated path that would address another file.
//  - SysfsDir holds an O_DIRECTORY descriptor; attributes are opened relative to it (openat),
//    read whole (≤ the caller's buffer) and written in one write(), as sysfs expects.
//  - Every call returns errors as values: errno in std::system_category, or HwErrc.
#pragma once

#include <array>
#include <cstddef>
#include <expected>
#include <span>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace agw::gateway::source::hw {

class FixedPath {
 public:
  static constexpr std::size_t kCapacity = 512;

  FixedPath() noexcept { buf_[0] = '\0'; }
  explicit FixedPath(std::string_view s) noexcept : FixedPath() { append(s); }

  FixedPath& append(std::string_view s) noexcept;
  /// Appends "/" (unless empty or already ending in one) and then `s`.
  FixedPath& join(std::string_view s) noexcept;
  void clear() noexcept {
    len_ = 0;
    overflow_ = false;
    buf_[0] = '\0';
  }

  [[nodiscard]] bool ok() const noexcept { return !overflow_; }
  [[nodiscard]] const char* c_str() const noexcept { return buf_.data(); }
  [[nodiscard]] std::string_view view() const noexcept { return {buf_.data(), len_}; }

 private:
  std::array<char, kCapacity> buf_{};
  std::size_t len_ = 0;
  bool overflow_ = false;
};

class SysfsDir {
 public:
  SysfsDir() noexcept = default;
  ~SysfsDir() { close(); }
  SysfsDir(const SysfsDir&) = delete;
  SysfsDir& operator=(const SysfsDir&) = delete;
  SysfsDir(SysfsDir&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  SysfsDir& operator=(SysfsDir&& o) noexcept;

  /// Opens `path` (relative names resolve against `parent` when given).
  std::error_code open(const char* path, const SysfsDir* parent = nullptr) noexcept;
  void close() noexcept;
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] int fd() const noexcept { return fd_; }

  /// True when `rel` exists below this directory.
  [[nodiscard]] bool exists(const char* rel) const noexcept;

  /// Reads attribute `rel` into `buf`, returns its text without the trailing newline/space.
  [[nodiscard]] std::expected<std::string_view, std::error_code> read_text(
      const char* rel, std::span<char> buf) const noexcept;
  [[nodiscard]] std::expected<long long, std::error_code> read_int(const char* rel) const noexcept;
  [[nodiscard]] std::expected<double, std::error_code> read_double(const char* rel) const noexcept;

  /// Writes `value` followed by a newline, in one write() (sysfs stores on the first write).
  std::error_code write_text(const char* rel, std::string_view value) const noexcept;
  std::error_code write_int(const char* rel, long long value) const noexcept;
  std::error_code write_double(const char* rel, double value) const noexcept;

  /// Opens `rel` read-only and returns the descriptor (caller closes); for attributes re-read
  /// with pread() at offset 0 (the _raw polling fallback).
  [[nodiscard]] std::expected<int, std::error_code> open_attr(const char* rel) const noexcept;

  /// Calls `fn(std::string_view name)` for each entry except "." and ".." (getdents64, fixed
  /// buffer). `fn` returns false to stop early.
  template <typename Fn>
  std::error_code for_each_entry(Fn&& fn) const noexcept;

 private:
  using EntryFn = bool (*)(void* ctx, std::string_view name);
  std::error_code list(EntryFn fn, void* ctx) const noexcept;
  int fd_ = -1;
};

template <typename Fn>
std::error_code SysfsDir::for_each_entry(Fn&& fn) const noexcept {
  using F = std::remove_reference_t<Fn>;
  return list(
      [](void* ctx, std::string_view name) -> bool { return (*static_cast<F*>(ctx))(name); },
      const_cast<void*>(static_cast<const void*>(&fn)));
}

/// Parses a decimal floating-point attribute value ("0.805664062", "-12", "1e-3").
[[nodiscard]] std::expected<double, std::error_code> parse_attr_double(
    std::string_view text) noexcept;
[[nodiscard]] std::expected<long long, std::error_code> parse_attr_int(
    std::string_view text) noexcept;

}  // namespace agw::gateway::source::hw
