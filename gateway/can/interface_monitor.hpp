// gateway/can/interface_monitor.hpp — link up/down/add/remove notifications from the kernel
// (rtnetlink, RTMGRP_LINK), for the event loop.
//
// Contract:
//  - open() needs no privilege (any process may listen to RTMGRP_LINK).
//  - Register fd() for EPOLLIN; on readiness call drain(): it reads every pending message
//    without blocking and calls the handler once per link message (RTM_NEWLINK / RTM_DELLINK,
//    any interface). No allocation: messages are parsed in a fixed member buffer.
//  - If the kernel dropped notifications (netlink ENOBUFS), one event with `resync = true` is
//    delivered: the state of every interface must be re-read (CanSocket::refresh_link()).
//  - Events are hints; the truth is re-read from the kernel (CanSocket::on_link_event does).
#pragma once

#include <net/if.h>

#include <array>
#include <cstdint>
#include <expected>
#include <string_view>
#include <system_error>

namespace agw::gateway::can {

struct LinkEvent {
  int ifindex = 0;
  bool up = false;       ///< IFF_UP (administratively up)
  bool running = false;  ///< IFF_RUNNING (operational, carrier)
  bool removed = false;  ///< RTM_DELLINK
  bool resync = false;   ///< notifications were lost: re-read everything; other fields unset
  std::array<char, IFNAMSIZ> name{};  ///< NUL-terminated; empty if the message had none

  [[nodiscard]] std::string_view name_view() const noexcept { return {name.data()}; }
};

struct MonitorCounters {
  std::uint64_t messages = 0;     ///< netlink messages read
  std::uint64_t link_events = 0;  ///< events delivered (without resyncs)
  std::uint64_t overflows = 0;    ///< ENOBUFS from netlink: notifications lost → resync
  std::uint64_t malformed = 0;    ///< messages that failed to parse (skipped)
};

/// Reads the current state of one interface by name (RTM_GETLINK on a private rtnetlink socket;
/// ifindex, up, running, name filled in). ENODEV if there is no such interface. Unlike the
/// SIOCGIFINDEX/SIOCGIFFLAGS ioctls (and if_nametoindex), a missing name never makes a
/// privileged caller's kernel try to load a module named after it (dev_load), which can block
/// for a long time.
[[nodiscard]] std::expected<LinkEvent, std::error_code> query_link(std::string_view name) noexcept;

class InterfaceMonitor {
 public:
  InterfaceMonitor() = default;  ///< closed
  /// Errors: errno of socket() / bind().
  [[nodiscard]] static std::expected<InterfaceMonitor, std::error_code> open();
  ~InterfaceMonitor();
  InterfaceMonitor(InterfaceMonitor&& other) noexcept;
  InterfaceMonitor& operator=(InterfaceMonitor&& other) noexcept;
  InterfaceMonitor(const InterfaceMonitor&) = delete;
  InterfaceMonitor& operator=(const InterfaceMonitor&) = delete;

  [[nodiscard]] int fd() const noexcept { return fd_; }
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }

  using Handler = void (*)(void* context, const LinkEvent& event) noexcept;
  /// Reads all pending messages; returns the first read error other than EAGAIN/ENOBUFS.
  std::error_code drain(Handler handler, void* context) noexcept;
  /// Same with any callable `void(const LinkEvent&)` (no allocation).
  template <class F>
  std::error_code drain(F& on_event) noexcept {
    return drain([](void* c, const LinkEvent& e) noexcept { (*static_cast<F*>(c))(e); }, &on_event);
  }

  [[nodiscard]] const MonitorCounters& counters() const noexcept { return counters_; }

 private:
  int fd_ = -1;
  MonitorCounters counters_;
  alignas(8) std::array<unsigned char, 16384> buffer_{};
};

}  // namespace agw::gateway::can
