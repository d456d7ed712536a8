// gateway/pipeline/cyclic_frames.hpp — the two cyclic frames the gateway sends, AngleData and
// Diagnostics, bound to the DBC by message and signal NAME at start-up and encoded on the hot
// path through the protocol codec, protected with AUTOSAR E2E Profile 11.
//
// Contract:
//  - create() finds both messages and every signal the gateway writes, and refuses (message
//    naming the message and signal) a DBC where one is missing or multiplexed, a message longer
//    than the frame type allows (8 bytes classic, 64 FD) or shorter than its signals, a signal
//    whose DBC range does not fit its bits or that cannot hold what the gateway must send
//    (Angle 0…359.99 plus SNA, Status 0…4, Turns/Velocity/offset drifts signed, flags ≥ 1 bit,
//    CanErrorState 0…3), signals that overlap, value tables whose names disagree with the
//    gateway's (Status, CanErrorState, Angle "SNA"), a cycle time that is neither in the DBC
//    (GenMsgCycleTime) nor in the configuration, or an E2E declaration that protocol::bind_e2e
//    refuses or that is not E2EProfile "P11" (missing E2EDataId, a Crc that is not one whole
//    byte, an AliveCounter that is not one nibble, NIBBLE mode without DataIdNibble, …).
//  - encode() is noexcept, allocation-free: payload zeroed, every signal written (out-of-range
//    values clamped to the DBC range, counted), then AUTOSAR E2E Profile 11 protection
//    (protocol/e2e.hpp): data-ID nibble (NIBBLE mode), counter 0…14, CRC.
//  - Angle: SNA raw value (the VAL_ "SNA" entry, else all ones) when the value is invalid; a
//    valid angle that rounds to 360.00 is sent as 0.
#pragma once

#include <chrono>
#include <cstdint>
#include <expected>
#include <string>
#include <string_view>

#include "gateway/can/can_error.hpp"
#include "gateway/pipeline/angle_status.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/codec.hpp"
#include "protocol/dbc/model.hpp"
#include "protocol/e2e.hpp"

namespace agw::gateway::pipeline {

inline constexpr std::string_view kAngleDataMessage = "AngleData";
inline constexpr std::string_view kDiagnosticsMessage = "Diagnostics";

struct CyclicFrameOptions {
  /// 0: the message's GenMsgCycleTime from the DBC. Otherwise 1…65535 ms.
  std::chrono::milliseconds angle_data_cycle{0};
  std::chrono::milliseconds diagnostics_cycle{0};
  bool fd = false;   ///< send as CAN FD frames (messages up to 64 bytes)
  bool brs = false;  ///< CAN FD bit-rate switch
  /// Name used in messages (usually the DBC path).
  std::string source_name = "DBC";
};

struct AngleDataValues {
  AngleStatus status = AngleStatus::kFault;
  bool security_disabled = false;
  bool angle_valid = false;  ///< false: Angle = SNA
  double angle_deg = 0.0;
  std::int32_t turns = 0;
  double velocity_dps = 0.0;
};

struct DiagnosticsValues {
  std::uint32_t health = 0;  ///< calib::health bits (latched)
  bool sensor_stale = false;
  bool calibration_invalid = false;
  bool tx_overflow = false;
  can::CanErrorState can_state = can::CanErrorState::kErrorActive;
  double radius_percent = 0.0;
  double offset_drift_sin_mv = 0.0;
  double offset_drift_cos_mv = 0.0;
};

struct CyclicFrameCounters {
  std::uint64_t angle_frames = 0;
  std::uint64_t diagnostics_frames = 0;
  std::uint64_t clamped = 0;        ///< values clamped to their DBC range
  std::uint64_t encode_errors = 0;  ///< encode calls that failed (a bug; never expected)
};

class CyclicFrameEncoder {
 public:
  [[nodiscard]] static std::expected<CyclicFrameEncoder, std::string> create(
      const protocol::dbc::Database& database, const CyclicFrameOptions& options);

  [[nodiscard]] std::chrono::nanoseconds angle_data_period() const noexcept {
    return angle_.period;
  }
  [[nodiscard]] std::chrono::nanoseconds diagnostics_period() const noexcept {
    return diag_.period;
  }
  [[nodiscard]] std::uint32_t angle_data_id() const noexcept { return angle_.id; }
  [[nodiscard]] std::uint32_t diagnostics_id() const noexcept { return diag_.id; }
  [[nodiscard]] const protocol::MessageCodec& angle_data_codec() const noexcept {
    return angle_.codec;
  }
  [[nodiscard]] const protocol::MessageCodec& diagnostics_codec() const noexcept {
    return diag_.codec;
  }
  /// The AUTOSAR E2E Profile 11 configuration each message is protected with (from the DBC).
  [[nodiscard]] const protocol::E2EConfig& angle_data_e2e() const noexcept {
    return angle_.e2e.config();
  }
  [[nodiscard]] const protocol::E2EConfig& diagnostics_e2e() const noexcept {
    return diag_.e2e.config();
  }
  [[nodiscard]] std::uint64_t angle_sna_raw() const noexcept { return angle_sna_raw_; }

  /// Fills `out` and advances the message's alive counter. Returns the counter written.
  std::uint8_t encode(const AngleDataValues& v, protocol::CanFrame& out) noexcept;
  std::uint8_t encode(const DiagnosticsValues& v, protocol::CanFrame& out) noexcept;

  [[nodiscard]] const CyclicFrameCounters& counters() const noexcept { return counters_; }

 private:
  struct Bound {
    protocol::MessageCodec codec;
    protocol::E2EProtector e2e;
    std::uint32_t id = 0;
    bool extended = false;
    std::uint8_t size = 8;
    std::chrono::nanoseconds period{0};
  };
  struct AngleSignals {
    protocol::SignalHandle status, security_disabled, angle, turns, velocity;
  };
  struct DiagnosticsSignals {
    protocol::SignalHandle radius_out_of_range, offset_drift, hall_mismatch, saturated,
        sensor_stale, calibration_invalid, tx_overflow, diagnostic_band, signal_stuck,
        can_error_state, radius, offset_drift_sin, offset_drift_cos;
  };

  CyclicFrameEncoder(Bound angle, Bound diag) : angle_(std::move(angle)), diag_(std::move(diag)) {}
  void begin(const Bound& b, protocol::CanFrame& out) const noexcept;
  void put_raw(const Bound& b, protocol::SignalHandle h, std::uint64_t raw,
               protocol::CanFrame& out) noexcept;
  void put(const Bound& b, protocol::SignalHandle h, double value,
           protocol::CanFrame& out) noexcept;
  std::uint8_t finish(Bound& b, protocol::CanFrame& out) noexcept;

  Bound angle_;
  Bound diag_;
  AngleSignals a_{};
  DiagnosticsSignals d_{};
  std::uint64_t angle_sna_raw_ = 0;
  double angle_max_deg_ = 359.99;
  double angle_step_deg_ = 0.01;
  bool fd_ = false;
  bool brs_ = false;
  CyclicFrameCounters counters_{};
};

}  // namespace agw::gateway::pipeline
