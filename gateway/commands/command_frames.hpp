// gateway/commands/command_frames.hpp — CalCommand frames → typed commands and typed responses →
// CalResponse frames, through the protocol codec, by the DBC's message, signal and value names.
//
// Contract:
//  - create() finds CalCommand / CalResponse and every signal by name, and checks that the DBC
//    is the contract this build implements: VERSION "angle_gateway <kDbcContractRevision>", value
//    tables giving the names in command_types.hpp the same numbers, and the CalResponse
//    multiplexing selecting, for every value sent, the signal it is written to (INVALID_COMMAND →
//    RejectedCommand, integer / float parameters → ParameterInteger / ParameterValue, figures →
//    ResultValue, END_OF_RESULTS → ResultCount); any mismatch stops start-up with a message
//    naming the message/signal/value.
//  - decode(): a CalCommand frame must be exactly 8 bytes (DBC comment; a CAN FD frame of 8
//    bytes is accepted too). Other lengths → NACK_BAD_LENGTH for byte 0 (0 when empty); a
//    Command value this build does not implement (0, 13..255, incl. the response-only 240/241)
//    → NACK_UNKNOWN_COMMAND; an argument outside its DBC [min, max] or without a VAL_ entry in a
//    signal that has a value table → NACK_BAD_ARGUMENT (READ_PARAMETER passes any index on: the
//    machine refuses an unknown one, echoing it). Remote/error frames and other ids are not
//    commands: ignored, no response. Padding bytes are not checked.
//  - encode(): 8-byte classic frame; floats are sent as their IEEE bits (also NaN); values are
//    clamped to their signal's range (progress 0..100 %, revolutions ≤ 655.35).
//  - decode()/encode() are noexcept and do not allocate.
#pragma once

#include <array>
#include <cstdint>
#include <expected>
#include <string>

#include "gateway/commands/command_state_machine.hpp"
#include "gateway/commands/command_types.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/codec.hpp"
#include "protocol/dbc/model.hpp"
#include "protocol/signal_binder.hpp"

namespace agw::gateway::commands {

inline constexpr std::uint8_t kCalCommandLength = 8;

/// The signals of CalResponse, by the DBC's names: what the gateway writes (CommandFrameCodec)
/// and what angle-gateway-ctl reads (gateway/ctl's CalProtocol).
struct CalResponseSignals {
  protocol::SignalHandle command, result, cal_state, security_state, rejected_command,
      parameter_index, parameter_value, parameter_integer, seed, progress, collected_revolutions,
      collected_points, result_index, result_value, result_count;
};
/// Finds every CalResponseSignals signal through `binder` (bound to CalResponse's codec); a
/// missing one is the binder's error.
[[nodiscard]] CalResponseSignals bind_cal_response_signals(protocol::SignalBinder& binder);

/// Why a frame is not a command: answer (with `nack` for the frame's byte 0 `command`) or ignore.
struct FrameRejection {
  bool answer = true;  ///< false: not a CalCommand data frame, send nothing
  std::uint8_t command = 0;
  Result nack = Result::kNackBadLength;
  friend bool operator==(const FrameRejection&, const FrameRejection&) = default;
};

class CommandFrameCodec {
 public:
  [[nodiscard]] static std::expected<CommandFrameCodec, std::string> create(
      const protocol::dbc::Database& database);

  [[nodiscard]] std::uint32_t command_id() const noexcept { return command_id_; }
  [[nodiscard]] bool command_extended() const noexcept { return command_extended_; }
  [[nodiscard]] std::uint32_t response_id() const noexcept { return response_id_; }

  [[nodiscard]] std::expected<Command, FrameRejection> decode(
      const protocol::CanFrame& frame) const noexcept;
  [[nodiscard]] protocol::CanFrame encode(const Response& response) const noexcept;

 private:
  struct CommandSignals {
    protocol::SignalHandle command, method, revolutions, harmonic_orders, reference_angle,
        zero_angle, direction, parameter_index, key;
  };
  CommandFrameCodec(protocol::MessageCodec command, protocol::MessageCodec response)
      : command_codec_(std::move(command)), response_codec_(std::move(response)) {}

  /// Raw value of an argument, or BAD_ARGUMENT when outside the DBC range / value table.
  [[nodiscard]] std::expected<std::uint64_t, Result> argument(
      protocol::SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept;

  protocol::MessageCodec command_codec_;
  protocol::MessageCodec response_codec_;
  CommandSignals in_{};
  CalResponseSignals out_{};
  std::uint32_t command_id_ = 0;
  bool command_extended_ = false;
  std::uint32_t response_id_ = 0;
  bool response_extended_ = false;
};

/// Decodes `frame` and gives it to the machine: handle() for a command, reject() for a NACK;
/// nothing for frames that are not commands.
void dispatch_frame(const CommandFrameCodec& codec, CommandStateMachine& machine,
                    const protocol::CanFrame& frame);

}  // namespace agw::gateway::commands
