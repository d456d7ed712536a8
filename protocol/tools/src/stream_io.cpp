// Line input and buffered output on file descriptors (stream_io.hpp).
#include "protocol/tools/stream_io.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace agw::protocol::tools {

BufferedOutput::BufferedOutput(int fd, std::size_t capacity) : fd_(fd), capacity_(capacity) {
  buffer_.reserve(capacity + 4096);  // a line or two beyond the threshold without growing
}

BufferedOutput::~BufferedOutput() {
  flush();
}

bool BufferedOutput::flush() noexcept {
  if (error_ != 0) {
    buffer_.clear();
    return false;
  }
  const char* p = buffer_.data();
  std::size_t left = buffer_.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      error_ = errno;
      break;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  buffer_.clear();
  return error_ == 0;
}

LineInput::LineInput(int fd, BufferedOutput* flush_before_read, std::size_t block,
                     std::size_t max_line)
    : fd_(fd), flush_(flush_before_read), block_(block), max_line_(max_line) {
  buffer_.resize(block_ + max_line_ + 1);
}

bool LineInput::fill() {
  if (eof_ || error_ != 0) return false;
  // Keep the unconsumed tail (a partial line) at the front.
  if (begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  if (flush_ != nullptr) flush_->flush();  // the read may block: nothing may wait behind it
  while (true) {
    const std::size_t room = buffer_.size() - end_;
    const ssize_t n = ::read(fd_, buffer_.data() + end_, room < block_ ? room : block_);
    if (n > 0) {
      end_ += static_cast<std::size_t>(n);
      return true;
    }
    if (n == 0) {
      eof_ = true;
      return false;
    }
    if (errno == EINTR) continue;
    error_ = errno;
    return false;
  }
}

std::optional<std::string_view> LineInput::next() {
  while (true) {
    const char* data = buffer_.data();
    const void* nl = std::memchr(data + begin_, '\n', end_ - begin_);
    if (nl != nullptr) {
      const auto stop = static_cast<std::size_t>(static_cast<const char*>(nl) - data);
      const std::size_t start = begin_;
      begin_ = stop + 1;
      if (skipping_) {  // the end of an overlong line that was handed out already
        skipping_ = false;
        continue;
      }
      return std::string_view(data + start, stop - start);
    }
    if (!skipping_ && end_ - begin_ > max_line_) {
      // No line break within max_line bytes: hand out the start, skip the rest of the line.
      const std::size_t start = begin_;
      begin_ = end_;
      skipping_ = true;
      return std::string_view(data + start, max_line_ + 1);
    }
    if (skipping_) begin_ = end_;
    if (!fill()) {
      if (begin_ < end_ && !skipping_) {  // a last line without '\n'
        const std::size_t start = begin_;
        begin_ = end_;
        return std::string_view(buffer_.data() + start, end_ - start);
      }
      return std::nullopt;
    }
  }
}

}  // namespace agw::protocol::tools
