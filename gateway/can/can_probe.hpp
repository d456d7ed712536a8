// gateway/can/can_probe.hpp — a second node on the bus for tests and benchmarks: a CanSocket
// that also waits (poll with a time-out) for frames and reports their kernel receive
// timestamps. The latency benchmark compares a sample's time with the timestamp at which the
// probe's socket received the frame carrying it.
//
// Not for the daemon: receive() blocks up to its time-out.
#pragma once

#include <chrono>
#include <expected>
#include <string_view>
#include <system_error>

#include "gateway/can/can_socket.hpp"

namespace agw::gateway::can {

class CanProbe {
 public:
  CanProbe() = default;
  /// Opens a socket on `interface` receiving everything (all data frames, all error classes,
  /// CAN FD if `fd_frames`), with timestamps.
  [[nodiscard]] static std::expected<CanProbe, std::error_code> open(std::string_view interface,
                                                                     bool fd_frames = false);
  /// Same with explicit options (timestamps are forced on).
  [[nodiscard]] static std::expected<CanProbe, std::error_code> open(std::string_view interface,
                                                                     CanSocketOptions options);

  /// Waits up to `timeout` for one frame. true: `frame`/`time` filled (time: kernel receive
  /// timestamp, CLOCK_REALTIME; the error ENODATA if the kernel gave none). false: time-out.
  /// Link errors (ENETDOWN, ENODEV) are returned as errors.
  std::expected<bool, std::error_code> receive(protocol::CanFrame& frame, KernelTime& time,
                                               std::chrono::milliseconds timeout) noexcept;
  /// Sends (injects) a frame; waits up to 1 s while the queue is full.
  std::error_code send(const protocol::CanFrame& frame) noexcept;
  /// Discards every frame already queued; returns how many.
  std::size_t drain() noexcept;

  [[nodiscard]] CanSocket& socket() noexcept { return socket_; }
  [[nodiscard]] const CanSocket& socket() const noexcept { return socket_; }

 private:
  CanSocket socket_;
};

}  // namespace agw::gateway::can
