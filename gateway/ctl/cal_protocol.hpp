// gateway/ctl/cal_protocol.hpp — the tester's side of CalCommand / CalResponse, by the DBC's
// message, signal and value names (the gateway's side is gateway/commands/command_frames.hpp).
//
// Contract:
//  - create() finds CalCommand and CalResponse and every signal the client uses by name, and the
//    command, result and state codes it acts on by their value-table names (START_CALIBRATION,
//    ACK, COLLECTING, END_OF_RESULTS …); anything missing is an error naming it. Nothing else is
//    assumed: figure names, parameter names, NACK names and states come from the DBC at run
//    time, so a DBC with new ResultIndex or ParameterIndex values is shown without code changes.
//  - encode(): the Command by its name and the arguments by signal name (a physical number or a
//    value-table name), strictly in range; the error says which value is out of range.
//  - decode(): a CalResponse data frame of the DBC's size. Which payload signals a frame carries
//    is decided by the DBC's multiplexing (is_active), not by the client: ParameterInteger vs
//    ParameterValue, ResultValue vs ResultCount, RejectedCommand.
//  - matches(): whether an answer answers a request: the same Command value (the echo), or
//    INVALID_COMMAND with the request's code in RejectedCommand; READ_PARAMETER also needs the
//    ParameterIndex echo. Unasked frames (CALIBRATION_PROGRESS / CALIBRATION_RESULT) never match.
#pragma once

#include <cstdint>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "gateway/commands/command_frames.hpp"
#include "protocol/can_frame.hpp"
#include "protocol/codec.hpp"
#include "protocol/dbc/model.hpp"

namespace agw::gateway::ctl {

/// One argument of a command: a signal of CalCommand and its physical value or value name.
struct Argument {
  std::string signal;
  std::variant<double, std::string> value;
};

/// A command to send, by names.
struct Request {
  std::string command;  ///< a name of CalCommand.Command's value table, e.g. "SAVE"
  std::vector<Argument> arguments;
};

/// READ_PARAMETER's value: ParameterInteger (exact) or ParameterValue (float32), as the DBC's
/// multiplexing on ParameterIndex selects.
struct ParameterReading {
  std::uint8_t index = 0;
  std::string_view name;  ///< ParameterIndex value name; empty when the DBC has none
  std::variant<std::uint32_t, float> value;
};

struct Progress {
  double percent = 0.0;
  double revolutions = 0.0;
  std::uint32_t points = 0;
};

/// One CALIBRATION_RESULT figure (ResultValue under ResultIndex).
struct Figure {
  std::uint8_t index = 0;
  std::string_view name;  ///< ResultIndex value name; empty when the DBC has none
  float value = 0.0f;
};

/// What a CalResponse frame says; names point into the CalProtocol (valid while it lives).
struct Answer {
  enum class Kind : std::uint8_t {
    kAnswer,          ///< the answer to a command (Command 1..12)
    kInvalidCommand,  ///< INVALID_COMMAND: a frame whose byte 0 is no command (RejectedCommand)
    kProgress,        ///< unasked CALIBRATION_PROGRESS
    kResult,          ///< unasked CALIBRATION_RESULT with a figure (or a failed fit's outcome)
    kEndOfResults,    ///< unasked CALIBRATION_RESULT END_OF_RESULTS (ResultCount)
    kOther,           ///< a Command value the client does not know
  };
  Kind kind = Kind::kOther;
  std::uint8_t command = 0;
  std::string_view command_name;
  std::uint8_t result = 0;
  std::string_view result_name;
  std::uint8_t cal_state = 0;
  std::string_view cal_state_name;
  std::uint8_t security_state = 0;
  std::string_view security_state_name;
  bool ack = false;  ///< Result is ACK
  std::optional<std::uint8_t> rejected_command;
  std::optional<ParameterReading> parameter;
  std::optional<std::uint8_t> parameter_index;  ///< the echo (also without a value)
  std::optional<std::uint32_t> seed;
  std::optional<Progress> progress;
  std::optional<Figure> figure;
  std::optional<std::uint32_t> result_count;
  [[nodiscard]] bool unasked() const noexcept {
    return kind == Kind::kProgress || kind == Kind::kResult || kind == Kind::kEndOfResults;
  }
};

/// A named value of a value table, in table order.
struct NamedCode {
  std::uint64_t value = 0;
  std::string_view name;
};

class CalProtocol {
 public:
  [[nodiscard]] static std::expected<CalProtocol, std::string> create(
      const protocol::dbc::Database& database);

  [[nodiscard]] std::uint32_t command_id() const noexcept { return command_msg_.id; }
  [[nodiscard]] bool command_extended() const noexcept { return command_msg_.extended; }
  [[nodiscard]] std::uint32_t response_id() const noexcept { return response_msg_.id; }
  [[nodiscard]] bool response_extended() const noexcept { return response_msg_.extended; }

  [[nodiscard]] std::expected<protocol::CanFrame, std::string> encode(const Request& r) const;
  /// The Command code of a request (or an error naming the unknown command).
  [[nodiscard]] std::expected<std::uint8_t, std::string> code_of(std::string_view command) const;
  [[nodiscard]] std::expected<Answer, std::string> decode(const protocol::CanFrame& frame) const;
  [[nodiscard]] bool is_response(const protocol::CanFrame& frame) const noexcept;

  /// Whether `answer` answers a request with Command `code` (and `parameter_index` for
  /// READ_PARAMETER).
  [[nodiscard]] bool matches(const Answer& answer, std::uint8_t code,
                             std::optional<std::uint8_t> parameter_index) const noexcept;

  /// ParameterIndex values of CalCommand (READ_PARAMETER), in the DBC's order.
  [[nodiscard]] std::vector<NamedCode> parameters() const;
  /// Method values of START_CALIBRATION.
  [[nodiscard]] std::vector<NamedCode> methods() const;
  /// Value name of a CalCommand signal's raw value (e.g. Method 1 → HARMONIC_CONSTANT_SPEED);
  /// empty when none.
  [[nodiscard]] std::string_view command_value_name(std::string_view signal,
                                                    std::uint64_t raw) const;
  /// The [min, max] of a CalCommand signal (physical) and its unit.
  struct Range {
    double minimum = 0.0, maximum = 0.0;
    std::string_view unit;
  };
  [[nodiscard]] std::optional<Range> argument_range(std::string_view signal) const;

  [[nodiscard]] const protocol::MessageCodec& command_codec() const noexcept {
    return command_codec_;
  }
  [[nodiscard]] const protocol::MessageCodec& response_codec() const noexcept {
    return response_codec_;
  }

 private:
  CalProtocol(protocol::MessageCodec command, protocol::MessageCodec response)
      : command_codec_(std::move(command)), response_codec_(std::move(response)) {}

  protocol::MessageCodec command_codec_;
  protocol::MessageCodec response_codec_;
  struct MessageId {
    std::uint32_t id = 0;
    bool extended = false;
  } command_msg_, response_msg_;
  struct {
    protocol::SignalHandle command, parameter_index;
  } in_{};
  commands::CalResponseSignals out_{};
  struct {
    std::uint64_t read_parameter = 0, invalid_command = 0, progress = 0, result = 0,
                  end_of_results = 0, ack = 0;
  } codes_{};
};

}  // namespace agw::gateway::ctl
