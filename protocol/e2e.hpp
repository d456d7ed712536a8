// protocol/e2e.hpp — end-to-end protection of CAN frames: the AUTOSAR CRC-8 variants and an
// AUTOSAR E2E profile 11 style protector/checker (CRC over the data ID and the payload, 4-bit
// alive counter 0..14).
//
// The gateway's scheme (dbc/angle_gateway.dbc): CRC-8 SAE J1850 over the data ID low byte, the
// data ID high byte, then bytes 1..7; CRC in byte 0; alive counter in the low nibble of byte 1.
// E2EConfig holds these positions as parameters.
//
// Everything here is noexcept, allocation-free and table-driven: fit for the per-frame path.
#pragma once

#include <cstdint>
#include <span>

#include "protocol/errors.hpp"

namespace agw::protocol {

/// CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xor-out 0xFF, not reflected) — AUTOSAR Crc_CalculateCRC8,
/// E2E profiles 1 and 11. crc8_sae_j1850("123456789") == 0x4B.
[[nodiscard]] std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> data) noexcept;
/// CRC-8H2F (poly 0x2F, init 0xFF, xor-out 0xFF, not reflected) — AUTOSAR Crc_CalculateCRC8H2F,
/// E2E profile 2 and 22. crc8_h2f("123456789") == 0xDF.
[[nodiscard]] std::uint8_t crc8_h2f(std::span<const std::uint8_t> data) noexcept;

/// Register-level forms for data in several pieces: start with `register = 0xFF`, feed the
/// pieces in order, finish with `register ^ 0xFF`.
[[nodiscard]] std::uint8_t crc8_sae_j1850_update(std::uint8_t reg,
                                                 std::span<const std::uint8_t> data) noexcept;
[[nodiscard]] std::uint8_t crc8_h2f_update(std::uint8_t reg,
                                           std::span<const std::uint8_t> data) noexcept;

inline constexpr std::uint8_t kAliveCounterMax = 14;  ///< counter runs 0..14; 15 is never sent

/// Where the CRC and the counter sit. The CRC covers data_id low byte, data_id high byte, then
/// bytes [0, length) except crc_byte, in order.
struct E2EConfig {
  std::uint16_t data_id = 0;
  std::uint8_t length = 8;  ///< protected bytes; the frame must be at least this long
  std::uint8_t crc_byte = 0;
  std::uint8_t counter_byte = 1;
  std::uint8_t counter_shift = 0;             ///< 0: low nibble, 4: high nibble
  std::uint8_t max_delta = kAliveCounterMax;  ///< jumps above this are kWrongSequence (1..14)

  /// Positions inside the frame, distinct, shift 0 or 4, length 2..64, max_delta 1..14.
  [[nodiscard]] bool valid() const noexcept;
};

/// The CRC of a frame under the configuration. Precondition: frame.size() >= config.length.
[[nodiscard]] std::uint8_t e2e_crc(const E2EConfig& config,
                                   std::span<const std::uint8_t> frame) noexcept;

/// Sender side: writes the alive counter nibble (leaving the other nibble alone) and then the
/// CRC; the counter advances 0, 1, …, 14, 0, …
class E2EProtector {
 public:
  explicit E2EProtector(const E2EConfig& config) noexcept : config_(config) {}

  /// false (frame untouched) when the frame is shorter than config.length or the config invalid.
  [[nodiscard]] bool protect(std::span<std::uint8_t> frame) noexcept;
  [[nodiscard]] std::uint8_t next_counter() const noexcept { return counter_; }
  [[nodiscard]] const E2EConfig& config() const noexcept { return config_; }

 private:
  E2EConfig config_;
  std::uint8_t counter_ = 0;
};

struct E2ECheckResult {
  E2EStatus status = E2EStatus::kInitial;
  std::uint8_t counter = 0;  ///< the received counter (valid unless kTooShort)
  std::uint8_t lost = 0;     ///< kLost: frames missing between the previous and this one
};

/// Monotonic counts of check outcomes (never reset, libcanard style).
struct E2ECheckerCounters {
  std::uint64_t ok = 0;
  std::uint64_t initial = 0;
  std::uint64_t repeated = 0;
  std::uint64_t lost_events = 0;  ///< frames with status kLost
  std::uint64_t lost_frames = 0;  ///< sum of `lost` over those frames
  std::uint64_t wrong_sequence = 0;
  std::uint64_t wrong_crc = 0;
  std::uint64_t invalid_counter = 0;
  std::uint64_t too_short = 0;
};

/// Receiver side. Frames with a wrong CRC, an invalid counter or too short do not change the
/// sequence state; kWrongSequence resynchronises to the received counter.
class E2EChecker {
 public:
  explicit E2EChecker(const E2EConfig& config) noexcept : config_(config) {}

  [[nodiscard]] E2ECheckResult check(std::span<const std::uint8_t> frame) noexcept;
  /// The next frame is kInitial again (e.g. after a time-out); counters are kept.
  void restart() noexcept { have_last_ = false; }
  [[nodiscard]] const E2ECheckerCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const E2EConfig& config() const noexcept { return config_; }

 private:
  E2EConfig config_;
  E2ECheckerCounters counters_;
  std::uint8_t last_ = 0;
  bool have_last_ = false;
};

}  // namespace agw::protocol
