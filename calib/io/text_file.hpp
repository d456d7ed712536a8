// calib/io/text_file.hpp — reading a whole text file, and writing one so that it appears
// complete or not at all (a temporary file next to the target, renamed on commit()). Every
// failure is an IoError naming the file and the system error.
#pragma once

#include <cstdio>
#include <expected>
#include <filesystem>
#include <string>
#include <string_view>

#include "calib/io/error.hpp"

namespace agw::calib::io {

/// The whole file (binary-exact).
[[nodiscard]] std::expected<std::string, IoError> read_text_file(const std::filesystem::path& path);

class AtomicTextFile {
 public:
  /// Opens a temporary file in the target's directory.
  [[nodiscard]] static std::expected<AtomicTextFile, IoError> create(
      const std::filesystem::path& target);

  AtomicTextFile(AtomicTextFile&& other) noexcept;
  AtomicTextFile& operator=(AtomicTextFile&& other) noexcept;
  AtomicTextFile(const AtomicTextFile&) = delete;
  AtomicTextFile& operator=(const AtomicTextFile&) = delete;
  /// Without commit(): the temporary file is removed and the target left untouched.
  ~AtomicTextFile();

  /// Buffered append; a failure is remembered and reported by commit().
  void write(std::string_view text) noexcept;

  /// Flushes, closes and renames the temporary file onto the target.
  [[nodiscard]] std::expected<void, IoError> commit();

  [[nodiscard]] const std::filesystem::path& target() const noexcept { return target_; }

 private:
  AtomicTextFile(std::filesystem::path target, std::filesystem::path temp, std::FILE* file)
      : target_(std::move(target)), temp_(std::move(temp)), file_(file) {}
  void discard() noexcept;

  std::filesystem::path target_;
  std::filesystem::path temp_;
  std::FILE* file_ = nullptr;
  int write_errno_ = 0;
};

}  // namespace agw::calib::io
