// gateway/app/log.hpp — log lines on stderr, one write(2) per line (never interleaved).
//
// Two forms (config log.format):
//  - journal: "<N>message" — N the syslog priority (3 error … 7 debug); journald (the default
//    SyslogLevelPrefix=yes of a service's stderr) files the line at that priority and adds
//    time, unit and PID itself.
//  - plain:   "angle-gateway: warning: message" — for a terminal or a file.
//  - auto (default): journal when JOURNAL_STREAM says stderr is the journal, else plain.
// Not for the per-sample path (it formats and writes): the daemon logs events, and rate-limits
// those that can repeat quickly (error frames).
#pragma once

#include <fmt/format.h>

#include <atomic>
#include <cstdint>
#include <string_view>

#include "gateway/app/config.hpp"

namespace agw::gateway::app {

class Logger {
 public:
  Logger() = default;
  void configure(LogFormat format, LogLevel level) noexcept;
  [[nodiscard]] bool journal() const noexcept { return journal_; }
  [[nodiscard]] bool enabled(LogLevel level) const noexcept {
    return static_cast<int>(level) <= static_cast<int>(level_);
  }

  void write(LogLevel level, std::string_view message) const noexcept;
  /// write(2) calls made so far (the daemon's work counters).
  [[nodiscard]] std::uint64_t writes() const noexcept {
    return writes_.load(std::memory_order_relaxed);
  }

  template <class... A>
  void log(LogLevel level, fmt::format_string<A...> f, A&&... args) const {
    if (!enabled(level)) return;
    write(level, fmt::vformat(f, fmt::make_format_args(args...)));
  }
  template <class... A>
  void error(fmt::format_string<A...> f, A&&... args) const {
    log(LogLevel::kError, f, std::forward<A>(args)...);
  }
  template <class... A>
  void warning(fmt::format_string<A...> f, A&&... args) const {
    log(LogLevel::kWarning, f, std::forward<A>(args)...);
  }
  template <class... A>
  void notice(fmt::format_string<A...> f, A&&... args) const {
    log(LogLevel::kNotice, f, std::forward<A>(args)...);
  }
  template <class... A>
  void info(fmt::format_string<A...> f, A&&... args) const {
    log(LogLevel::kInfo, f, std::forward<A>(args)...);
  }
  template <class... A>
  void debug(fmt::format_string<A...> f, A&&... args) const {
    log(LogLevel::kDebug, f, std::forward<A>(args)...);
  }

 private:
  bool journal_ = false;
  LogLevel level_ = LogLevel::kInfo;
  mutable std::atomic<std::uint64_t> writes_{0};
};

}  // namespace agw::gateway::app
