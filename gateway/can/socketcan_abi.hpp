// gateway/can/socketcan_abi.hpp — translation between the project's types and the SocketCAN
// kernel ABI: frames (struct can_frame / canfd_frame), receive filters (struct can_filter) and
// the control messages of recvmsg (kernel timestamp, SO_RXQ_OVFL drop count). Pure functions,
// no I/O, no allocation: testable on a host without AF_CAN.
#pragma once

#include <linux/can.h>
#include <sys/socket.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <system_error>

#include "gateway/can/status.hpp"
#include "protocol/can_frame.hpp"

namespace agw::gateway::can {

/// Kernel receive time: CLOCK_REALTIME (what SO_TIMESTAMP* report), nanosecond resolution.
using KernelTime = std::chrono::time_point<std::chrono::system_clock, std::chrono::nanoseconds>;

/// What recvmsg's control messages said about one received frame.
struct RxMetadata {
  KernelTime time{};               ///< kernel receive timestamp
  bool has_time = false;           ///< a timestamp cmsg was present
  std::uint32_t drops = 0;         ///< SO_RXQ_OVFL: frames dropped for this socket so far (wraps)
  bool has_drops = false;          ///< an SO_RXQ_OVFL cmsg was present
  bool control_truncated = false;  ///< MSG_CTRUNC: control buffer too small (a bug; counted)
};

/// A receive filter: a frame passes when (frame id ^ id) & mask == 0 over the id bits, the
/// frame type (standard/extended) matches, remote frames are excluded unless `remote`, and the
/// result is negated when `inverted`.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;  ///< match 29-bit frames (else 11-bit); CAN_EFF_FLAG is always in the mask
  bool remote = false;    ///< match remote frames instead of data frames
  bool inverted = false;  ///< CAN_INV_FILTER

  /// Data frames with exactly this id and type.
  [[nodiscard]] static constexpr CanFilter exact(std::uint32_t id, bool extended = false) noexcept {
    return CanFilter{id, extended ? protocol::kExtendedIdMask : protocol::kStandardIdMask, extended,
                     false, false};
  }
};

[[nodiscard]] can_filter to_kernel(const CanFilter& f) noexcept;

/// Size in bytes the kernel expects for `frame`: CAN_MTU (classic) or CANFD_MTU (FD).
[[nodiscard]] constexpr std::size_t wire_size(const protocol::CanFrame& frame) noexcept {
  return frame.fd ? CANFD_MTU : CAN_MTU;
}

/// The kernel's form of `frame`: a canfd_frame whose first CAN_MTU bytes are a can_frame for
/// classic frames; send wire_size(frame) bytes of it. Errors: CanErrc::kInvalidId,
/// kInvalidLength, kRemoteFdFrame. Error frames are allowed (class bits in id) so that tests
/// can inject them on vcan.
[[nodiscard]] std::expected<canfd_frame, std::error_code> to_kernel(
    const protocol::CanFrame& frame) noexcept;

/// Parses `nbytes` of a received frame (CAN_MTU: can_frame, CANFD_MTU: canfd_frame).
/// Errors: CanErrc::kUnexpectedFrameSize, kInvalidLength (classic len > 8 or bad FD length).
[[nodiscard]] std::expected<protocol::CanFrame, std::error_code> from_kernel(
    const void* data, std::size_t nbytes) noexcept;

/// Reads the timestamp (SCM_TIMESTAMPNS, SCM_TIMESTAMP, SCM_TIMESTAMPING software stamp, old
/// and new 64-bit layouts) and the SO_RXQ_OVFL count from `msg`'s control messages.
[[nodiscard]] RxMetadata parse_control(const msghdr& msg) noexcept;

/// Space for the control messages CanSocket enables (timestamp + drop count), with margin.
inline constexpr std::size_t kControlBufferSize =
    CMSG_SPACE(3 * sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t)) + 64;

}  // namespace agw::gateway::can
