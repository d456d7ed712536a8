// common/text_file.hpp — reading a whole file, and writing one so that it appears complete or
// not at all. The one home of both for every layer (calib/io's formats, the gateway's
// configuration and timing record, the DBC parser).
//
// Contract:
//  - read_text_file(path, max_bytes) returns the file's bytes exactly (no newline translation).
//    A file larger than max_bytes is refused before it is read (std::errc::file_too_large).
//  - AtomicTextFile writes a temporary file in the target's directory; commit() flushes it,
//    gives it mode 0644, fsyncs it, renames it onto the target and fsyncs the directory, so
//    that after a crash the target holds the old or the new content, never a mix, and a
//    committed file survives the crash. Without commit() (an error, an exception, an early
//    return) the temporary file is removed and the target left untouched. A failure of the
//    directory fsync is reported although the new file is in place (its durability unknown).
//  - Every failure is a FileError: the errno as a std::error_code (system category), the file
//    it concerns (the target, for a write) and a message saying what failed and why
//    ("cannot open: No such file or directory"); to_string() gives "file: message".
//  - Not thread-safe per object; nothing here allocates on a per-sample path (it is not one).
#pragma once

#include <cstddef>
#include <cstdio>
#include <expected>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>

namespace agw::common {

struct FileError {
  std::error_code code;  ///< errno value, system category
  std::string file;      ///< the file the message is about
  std::string message;   ///< what failed and why, without the file name

  /// "file: message".
  [[nodiscard]] std::string to_string() const { return file + ": " + message; }
};

/// The whole file (binary-exact). Messages: "cannot open: …", "cannot read: …", "file of N
/// bytes is larger than the limit of M bytes".
[[nodiscard]] std::expected<std::string, FileError> read_text_file(
    const std::filesystem::path& path,
    std::size_t max_bytes = std::numeric_limits<std::size_t>::max());

class AtomicTextFile {
 public:
  /// Opens a temporary file (".NAME.tmp-XXXXXX") in the target's directory.
  [[nodiscard]] static std::expected<AtomicTextFile, FileError> create(
      const std::filesystem::path& target);

  AtomicTextFile(AtomicTextFile&& other) noexcept;
  AtomicTextFile& operator=(AtomicTextFile&& other) noexcept;
  AtomicTextFile(const AtomicTextFile&) = delete;
  AtomicTextFile& operator=(const AtomicTextFile&) = delete;
  /// Without commit(): the temporary file is removed and the target left untouched.
  ~AtomicTextFile();

  /// Buffered append; a failure is remembered and reported by commit().
  void write(std::string_view text) noexcept;

  /// Flushes, fsyncs and closes the temporary file, renames it onto the target and fsyncs the
  /// directory.
  [[nodiscard]] std::expected<void, FileError> commit();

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

}  // namespace agw::common
