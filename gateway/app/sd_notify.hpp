// gateway/app/sd_notify.hpp — the systemd notify protocol (sd_notify(3)), written out here
// instead of linking libsystemd: one datagram "KEY=VALUE\n…" to the AF_UNIX socket named by
// $NOTIFY_SOCKET (a path, or '@' for the abstract namespace). That is the whole protocol for
// READY=1, STATUS=, STOPPING=1 and WATCHDOG=1; the library would add a dependency and nothing
// the daemon uses.
//
// Without $NOTIFY_SOCKET (not started by systemd with Type=notify) every call does nothing.
// watchdog_interval() is $WATCHDOG_USEC when $WATCHDOG_PID is unset or ours.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

namespace agw::gateway::app {

class SystemdNotifier {
 public:
  SystemdNotifier() = default;  ///< disabled
  /// Reads NOTIFY_SOCKET / WATCHDOG_USEC / WATCHDOG_PID; unsets nothing.
  [[nodiscard]] static SystemdNotifier from_environment();
  ~SystemdNotifier();
  SystemdNotifier(SystemdNotifier&& other) noexcept;
  SystemdNotifier& operator=(SystemdNotifier&& other) noexcept;
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  [[nodiscard]] bool enabled() const noexcept { return fd_ >= 0; }
  /// Sends `state` (e.g. "READY=1\nSTATUS=running"); errors are returned, never thrown.
  std::error_code notify(std::string_view state) const noexcept;
  [[nodiscard]] std::optional<std::chrono::microseconds> watchdog_interval() const noexcept {
    return watchdog_;
  }

 private:
  int fd_ = -1;
  std::string address_;  ///< sun_path bytes ('\0' first for the abstract namespace)
  std::optional<std::chrono::microseconds> watchdog_;
};

}  // namespace agw::gateway::app
