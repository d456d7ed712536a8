// protocol/tools/stream_io.hpp — line input and buffered output on file descriptors for dbc-tool
// decode: a log file is read and written in large blocks (a few syscalls per thousand lines),
// while a pipe stays live — the output is flushed whenever the input has to be waited for.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace agw::protocol::tools {

/// Output collected in memory and written with write(2) when it holds `capacity` bytes, on
/// flush(), and before the paired LineInput reads (see LineInput::flush_before_read).
class BufferedOutput {
 public:
  explicit BufferedOutput(int fd, std::size_t capacity = 64 * 1024);
  BufferedOutput(const BufferedOutput&) = delete;
  BufferedOutput& operator=(const BufferedOutput&) = delete;
  ~BufferedOutput();  ///< flushes

  /// Append here; then call commit() (no allocation once the buffer has grown to its size).
  [[nodiscard]] std::string& buffer() noexcept { return buffer_; }
  /// Writes the buffer out when it holds at least `capacity` bytes.
  void commit() {
    if (buffer_.size() >= capacity_) flush();
  }
  /// Writes everything out (retrying short writes and EINTR). false after a write error (e.g.
  /// EPIPE): the rest is dropped, and failed() stays true.
  bool flush() noexcept;
  [[nodiscard]] bool failed() const noexcept { return error_ != 0; }
  [[nodiscard]] int error() const noexcept { return error_; }  ///< errno of the failed write

 private:
  int fd_;
  std::size_t capacity_;
  std::string buffer_;
  int error_ = 0;
};

/// Lines from a file descriptor, read with read(2) in blocks of `block` bytes. A line is handed
/// out without its '\n' and stays valid until the next call. A line longer than `max_line`
/// bytes is handed out cut to max_line + 1 bytes (so a reader with a shorter limit reports it as
/// too long) and the rest of it is skipped. Before every read(2), `flush_before_read` is
/// flushed: a decoder reading a live pipe never sits on output while it waits.
class LineInput {
 public:
  explicit LineInput(int fd, BufferedOutput* flush_before_read = nullptr,
                     std::size_t block = 64 * 1024, std::size_t max_line = 64 * 1024);

  /// The next line; nullopt at the end of the input or on a read error (then error() != 0).
  [[nodiscard]] std::optional<std::string_view> next();
  [[nodiscard]] int error() const noexcept { return error_; }

 private:
  bool fill();  ///< reads more; false at the end or on error

  int fd_;
  BufferedOutput* flush_;
  std::size_t block_;
  std::size_t max_line_;
  std::string buffer_;
  std::size_t begin_ = 0;  ///< first unconsumed byte
  std::size_t end_ = 0;    ///< one past the last byte read
  bool eof_ = false;
  bool skipping_ = false;  ///< inside the rest of an overlong line
  int error_ = 0;
};

}  // namespace agw::protocol::tools
