// protocol/can_frame.hpp — one CAN or CAN FD frame as the project passes it around: fixed size,
// no allocation, independent of <linux/can.h> so that protocol/ builds and tests without
// SocketCAN. gateway/ converts to and from struct can_frame / canfd_frame.
#pragma once

#include <array>
#include <cstdint>
#include <span>

namespace agw::protocol {

inline constexpr std::uint32_t kStandardIdMask = 0x7FFu;
inline constexpr std::uint32_t kExtendedIdMask = 0x1FFFFFFFu;
inline constexpr std::uint8_t kClassicMaxLen = 8;
inline constexpr std::uint8_t kFdMaxLen = 64;

/// CAN FD flags (same values as CANFD_BRS / CANFD_ESI in <linux/can.h>).
inline constexpr std::uint8_t kFdFlagBrs = 0x01;
inline constexpr std::uint8_t kFdFlagEsi = 0x02;

struct CanFrame {
  std::uint32_t id = 0;       ///< 11- or 29-bit identifier, without flag bits
  bool extended = false;      ///< 29-bit identifier
  bool fd = false;            ///< CAN FD frame (len up to 64)
  bool remote = false;        ///< remote transmission request (classic CAN only)
  bool error = false;         ///< error frame (id holds the CAN_ERR_* class bits)
  std::uint8_t fd_flags = 0;  ///< kFdFlagBrs | kFdFlagEsi
  std::uint8_t len = 0;       ///< payload length in bytes; for remote frames the requested DLC
  std::array<std::uint8_t, kFdMaxLen> data{};

  [[nodiscard]] std::span<const std::uint8_t> payload() const noexcept {
    return {data.data(), remote ? 0u : len};
  }
  friend bool operator==(const CanFrame&, const CanFrame&) = default;
};

/// Valid CAN FD payload lengths are 0..8, 12, 16, 20, 24, 32, 48, 64.
[[nodiscard]] constexpr bool is_valid_fd_length(unsigned len) noexcept {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 ||
         len == 64;
}

}  // namespace agw::protocol
