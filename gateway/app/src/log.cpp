// Logger: see log.hpp.
#include "gateway/app/log.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>

namespace agw::gateway::app {
namespace {

std::string_view level_word(LogLevel level) noexcept {
  switch (level) {
    case LogLevel::kError:
      return "error: ";
    case LogLevel::kWarning:
      return "warning: ";
    case LogLevel::kNotice:
    case LogLevel::kInfo:
      return "";
    case LogLevel::kDebug:
      return "debug: ";
  }
  return "";
}

}  // namespace

void Logger::configure(LogFormat format, LogLevel level) noexcept {
  level_ = level;
  switch (format) {
    case LogFormat::kJournal:
      journal_ = true;
      break;
    case LogFormat::kPlain:
      journal_ = false;
      break;
    case LogFormat::kAuto:
      // systemd sets JOURNAL_STREAM=dev:inode when stdout/stderr go to the journal.
      journal_ = std::getenv("JOURNAL_STREAM") != nullptr;
      break;
  }
}

void Logger::write(LogLevel level, std::string_view message) const noexcept {
  try {
    fmt::memory_buffer line;
    if (journal_)
      fmt::format_to(std::back_inserter(line), "<{}>{}\n", static_cast<int>(level), message);
    else
      fmt::format_to(std::back_inserter(line), "angle-gateway: {}{}\n", level_word(level), message);
    const char* p = line.data();
    std::size_t left = line.size();
    while (left > 0) {
      writes_.fetch_add(1, std::memory_order_relaxed);
      const ssize_t n = ::write(STDERR_FILENO, p, left);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return;
      p += n;
      left -= static_cast<std::size_t>(n);
    }
  } catch (...) {
    // Logging never takes the daemon down.
  }
}

}  // namespace agw::gateway::app
