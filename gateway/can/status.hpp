// gateway/can/status.hpp — the states and error codes of the SocketCAN layer, named once.
// (Bus error states from error frames are in can_error.hpp.)
#pragma once

#include <cstdint>
#include <expected>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace agw::gateway::can {

/// Where a CanSocket stands with its interface.
enum class LinkState : std::uint8_t {
  kClosed,  ///< no socket (default-constructed, moved-from or failed open)
  kUp,      ///< bound, interface administratively up: frames flow
  kDown,    ///< bound, interface down (ENETDOWN): sends are dropped; resumes when it is up again
  kAbsent,  ///< interface removed (ENODEV) or not there yet: unbound, re-bound when it reappears
};

/// Outcome of CanSocket::send(). Only `kSent` means the frame reached the kernel's TX path.
enum class SendResult : std::uint8_t {
  kSent,
  kQueueFull,     ///< ENOBUFS (qdisc/TX queue full) or EAGAIN (send buffer): dropped, counted
  kLinkDown,      ///< ENETDOWN / ENODEV / ENXIO, or the link is known absent: dropped, counted
  kInvalidFrame,  ///< the CanFrame cannot be expressed (bad id/length, FD not enabled): nothing
                  ///< sent
  kFailed,        ///< any other error (see SendError::code): dropped, counted
};

/// Errors of this layer that errno has no name for. Kernel errors stay std::system_category.
enum class CanErrc {
  kInvalidId = 1,         ///< id beyond 11 bits (standard) or 29 bits (extended)
  kInvalidLength,         ///< classic len > 8, or not a valid CAN FD length
  kRemoteFdFrame,         ///< CAN FD has no remote frames
  kFdNotEnabled,          ///< FD frame on a socket opened without fd_frames
  kUnexpectedFrameSize,   ///< recvmsg returned neither CAN_MTU nor CANFD_MTU bytes
  kInvalidInterfaceName,  ///< empty or longer than IFNAMSIZ-1
  kNotOpen,               ///< operation on a closed socket
};

[[nodiscard]] const std::error_category& can_category() noexcept;
[[nodiscard]] inline std::error_code make_error_code(CanErrc e) noexcept {
  return {static_cast<int>(e), can_category()};
}

/// Why CanSocket::send() did not hand a frame to the kernel. No text (the send path does not
/// allocate): code.message() names the errno or CanErrc.
struct SendError {
  SendResult result = SendResult::kFailed;  ///< never kSent
  std::error_code code;                     ///< the errno or CanErrc behind `result`
};

/// What send_batch() reports for the same frame: kSent, or the error's result.
[[nodiscard]] constexpr SendResult send_result(const std::expected<void, SendError>& r) noexcept {
  return r ? SendResult::kSent : r.error().result;
}

[[nodiscard]] std::string_view to_string(LinkState s) noexcept;
[[nodiscard]] std::string_view to_string(SendResult r) noexcept;

}  // namespace agw::gateway::can

template <>
struct std::is_error_code_enum<agw::gateway::can::CanErrc> : std::true_type {};
