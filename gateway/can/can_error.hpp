// gateway/can/can_error.hpp — SocketCAN error frames, decoded once into named values (the role
// of lely-core's can/err.h), the bus error-state tracker behind Diagnostics.CanErrorState, and
// the log-line formatter.
//
// An error frame is a CanFrame with error = true; its id holds the CAN_ERR_* class bits and its
// 8 data bytes the details (<linux/can/error.h>): data[0] lost-arbitration bit, data[1]
// controller status, data[2..3] protocol violation type/location, data[4] transceiver status,
// data[6..7] TX/RX error counters (valid when the class CAN_ERR_CNT is set).
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <optional>
#include <string_view>

#include "protocol/can_frame.hpp"

namespace agw::gateway::can {

/// Bus error state; the values are the DBC's Diagnostics.CanErrorState (VAL_ 401 CanErrorState).
enum class CanErrorState : std::uint8_t {
  kErrorActive = 0,
  kErrorWarning = 1,
  kErrorPassive = 2,
  kBusOff = 3,
};

/// Error classes: the bits of the error frame's id (same values as CAN_ERR_*).
enum class ErrorClass : std::uint32_t {
  kTxTimeout = 0x001,        ///< CAN_ERR_TX_TIMEOUT
  kLostArbitration = 0x002,  ///< CAN_ERR_LOSTARB, bit in data[0]
  kController = 0x004,       ///< CAN_ERR_CRTL, ControllerStatus bits in data[1]
  kProtocol = 0x008,         ///< CAN_ERR_PROT, data[2] type, data[3] location
  kTransceiver = 0x010,      ///< CAN_ERR_TRX, data[4]
  kNoAck = 0x020,            ///< CAN_ERR_ACK
  kBusOff = 0x040,           ///< CAN_ERR_BUSOFF
  kBusError = 0x080,         ///< CAN_ERR_BUSERROR
  kRestarted = 0x100,        ///< CAN_ERR_RESTARTED (controller restarted after bus-off)
  kCounters = 0x200,         ///< CAN_ERR_CNT: data[6] TX and data[7] RX error counters valid
};

/// data[1] bits (same values as CAN_ERR_CRTL_*).
enum class ControllerStatus : std::uint8_t {
  kRxOverflow = 0x01,
  kTxOverflow = 0x02,
  kRxWarning = 0x04,
  kTxWarning = 0x08,
  kRxPassive = 0x10,
  kTxPassive = 0x20,
  kActive = 0x40,  ///< back to error active
};

/// data[2] bits (same values as CAN_ERR_PROT_*).
enum class ProtocolViolation : std::uint8_t {
  kBit = 0x01,
  kForm = 0x02,
  kStuff = 0x04,
  kBit0 = 0x08,  ///< unable to send a dominant bit
  kBit1 = 0x10,  ///< unable to send a recessive bit
  kOverload = 0x20,
  kActiveError = 0x40,  ///< active error announcement
  kOnTransmit = 0x80,   ///< the error occurred while transmitting
};

inline constexpr std::uint32_t kAllErrorClasses = 0x1FFFFFFFu;  // CAN_ERR_MASK

/// One decoded error frame.
struct CanErrorFrame {
  std::uint32_t classes = 0;  ///< ErrorClass bits
  std::uint8_t arbitration_bit =
      0;                         ///< data[0]: bit number where arbitration was lost (0: unknown)
  std::uint8_t controller = 0;   ///< data[1]: ControllerStatus bits
  std::uint8_t protocol = 0;     ///< data[2]: ProtocolViolation bits
  std::uint8_t location = 0;     ///< data[3]: CAN_ERR_PROT_LOC_* (where in the frame)
  std::uint8_t transceiver = 0;  ///< data[4]: CAN_ERR_TRX_*
  std::uint8_t tx_errors = 0;    ///< data[6] (meaningful with ErrorClass::kCounters)
  std::uint8_t rx_errors = 0;    ///< data[7] (meaningful with ErrorClass::kCounters)

  [[nodiscard]] constexpr bool has(ErrorClass c) const noexcept {
    return (classes & static_cast<std::uint32_t>(c)) != 0;
  }
  [[nodiscard]] constexpr bool has(ControllerStatus s) const noexcept {
    return has(ErrorClass::kController) && (controller & static_cast<std::uint8_t>(s)) != 0;
  }
  [[nodiscard]] constexpr bool has(ProtocolViolation v) const noexcept {
    return has(ErrorClass::kProtocol) && (protocol & static_cast<std::uint8_t>(v)) != 0;
  }

  /// The bus state this frame announces, if it announces one: bus-off → kBusOff; controller
  /// status passive/warning/active (the worse of RX and TX wins); restarted → kErrorActive.
  /// Frames without state information (protocol errors, ACK, overflow only …) → nullopt; the
  /// error counters alone never change the state (drivers announce each transition).
  [[nodiscard]] std::optional<CanErrorState> announced_state() const noexcept;

  friend bool operator==(const CanErrorFrame&, const CanErrorFrame&) = default;
};

/// Decodes an error frame. nullopt when `frame` is not one (frame.error false). Bytes beyond
/// frame.len read as 0 (the kernel always sends 8; a raw socket on vcan may send fewer).
[[nodiscard]] std::optional<CanErrorFrame> decode_error_frame(
    const protocol::CanFrame& frame) noexcept;

/// Builds the error frame the kernel would deliver for `e` (for tests and error injection).
[[nodiscard]] protocol::CanFrame encode_error_frame(const CanErrorFrame& e) noexcept;

/// Monotonic counts of error frames by class (one frame may count in several classes).
struct CanErrorCounters {
  std::uint64_t frames = 0;
  std::uint64_t tx_timeout = 0;
  std::uint64_t lost_arbitration = 0;
  std::uint64_t controller = 0;
  std::uint64_t controller_rx_overflow = 0;
  std::uint64_t controller_tx_overflow = 0;
  std::uint64_t protocol = 0;
  std::uint64_t transceiver = 0;
  std::uint64_t no_ack = 0;
  std::uint64_t bus_off = 0;
  std::uint64_t bus_error = 0;
  std::uint64_t restarted = 0;
  std::uint64_t state_changes = 0;
};

/// Follows the bus state through error frames; starts kErrorActive.
class CanErrorTracker {
 public:
  /// Counts the frame's classes and applies its announced state. Returns true if the state
  /// changed.
  bool update(const CanErrorFrame& e) noexcept;
  [[nodiscard]] CanErrorState state() const noexcept { return state_; }
  /// The worst state seen since the last call (then restarts from the current state), so that
  /// a bus-off that recovered between two Diagnostics frames is still reported once.
  [[nodiscard]] CanErrorState take_worst_state() noexcept;
  [[nodiscard]] const CanErrorCounters& counters() const noexcept { return counters_; }

 private:
  CanErrorState state_ = CanErrorState::kErrorActive;
  CanErrorState worst_ = CanErrorState::kErrorActive;
  CanErrorCounters counters_;
};

/// "ERROR_ACTIVE", "ERROR_WARNING", "ERROR_PASSIVE", "BUS_OFF" (the DBC value names).
[[nodiscard]] std::string_view to_string(CanErrorState s) noexcept;

}  // namespace agw::gateway::can

/// One log line, e.g. "bus-off; controller: tx-passive rx-warning; protocol: stuff tx at
/// crc-sequence; tec=135 rec=0". Allocation-free formatting into fmt's output.
template <>
struct fmt::formatter<agw::gateway::can::CanErrorFrame> {
  constexpr auto parse(format_parse_context& ctx) -> format_parse_context::iterator {
    return ctx.begin();
  }
  auto format(const agw::gateway::can::CanErrorFrame& e, format_context& ctx) const
      -> format_context::iterator;
};

template <>
struct fmt::formatter<agw::gateway::can::CanErrorState> : fmt::formatter<std::string_view> {
  auto format(agw::gateway::can::CanErrorState s, format_context& ctx) const
      -> format_context::iterator {
    return fmt::formatter<std::string_view>::format(agw::gateway::can::to_string(s), ctx);
  }
};
