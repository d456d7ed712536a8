// gateway/commands/command_types.hpp — the calibration command protocol as typed values: the
// codes, states and results of the DBC's CalCommand / CalResponse (dbc/angle_gateway.dbc, the
// contract; the numeric values below ARE the DBC's value tables), one struct per command, and
// the response. The frame ↔ struct mapping is in command_frames.hpp.
#pragma once

#include <cstdint>
#include <string_view>
#include <variant>

#include "gateway/security/security_session.hpp"

namespace agw::gateway::commands {

/// The revision of the DBC contract this build implements: the DBC's VERSION must be
/// "angle_gateway <revision>" (checked at start-up), READ_PARAMETER DBC_REVISION reads it.
inline constexpr std::uint32_t kDbcContractRevision = 3;

/// CalCommand/CalResponse `Command`.
enum class CommandCode : std::uint8_t {
  kInvalidCommand = 0,  ///< response only: the answer to a frame whose byte 0 is no command
  kStartCalibration = 1,
  kAbort = 2,
  kAddPoint = 3,
  kFinish = 4,
  kSave = 5,
  kLoad = 6,
  kResetDefaults = 7,
  kSetZero = 8,
  kSetDirection = 9,
  kReadParameter = 10,
  kRequestSeed = 11,
  kSendKey = 12,
  kCalibrationProgress = 240,  ///< unasked response only
  kCalibrationResult = 241,    ///< unasked response only
};

/// CalResponse `Result`.
enum class Result : std::uint8_t {
  kAck = 0,
  kNackUnknownCommand = 1,
  kNackBadLength = 2,
  kNackBadArgument = 3,
  kNackWrongState = 4,
  kNackLocked = 5,
  kNackWrongKey = 6,
  kNackLockedOut = 7,
  kNackStorageError = 8,
  kNackBusy = 9,
  kNackFitInsufficientData = 10,
  kNackFitFailed = 11,
  kNackPointSpacing = 12,
  kNackNoStoredCalibration = 13,
  kNackNoValidPosition = 14,  ///< SET_ZERO / ADD_POINT: no valid, recent sensor position
};

/// CalResponse `CalState`.
enum class CalState : std::uint8_t {
  kIdle = 0,
  kCollecting = 1,
  kFitting = 2,
  kFitted = 3,
  kSaved = 4,
};

/// CalCommand `Method`.
enum class Method : std::uint8_t { kEllipse = 0, kHarmonicConstantSpeed = 1, kMultipoint = 2 };

/// CalCommand `Direction`: the direction in which the angle increases. θ (the field angle) is
/// counter-clockwise positive, so kCcw is Calibration::direction = +1 and kCw is −1.
enum class Direction : std::uint8_t { kCcw = 0, kCw = 1 };

/// CalCommand/CalResponse `ParameterIndex` (READ_PARAMETER). 32+i / 48+i / 64+i for harmonic i.
enum class ParameterIndex : std::uint8_t {
  kCalValid = 0,
  kOffsetSinMv = 1,
  kOffsetCosMv = 2,
  kAmplitudeSinMv = 3,
  kAmplitudeCosMv = 4,
  kBetaDeg = 5,
  kZeroOffsetDeg = 6,
  kDirection = 7,
  kMechanicalKind = 8,
  kHarmonicCount = 9,
  kTableCount = 10,
  kStoreGeneration = 11,
  kDbcRevision = 12,
  kHarmonicOrder0 = 32,   ///< .. 47
  kHarmonicCosDeg0 = 48,  ///< .. 63
  kHarmonicSinDeg0 = 64,  ///< .. 79
};
inline constexpr unsigned kHarmonicParameterCount = 16;

/// CalResponse `ResultIndex`: the CALIBRATION_RESULT figures (11..199 for fit figures, 200..254
/// reserved for the protocol), and kEndOfResults, the frame that ends a fit's sequence. A fit
/// sends the figures it has in ascending order (the DBC comment of ResultIndex says which).
enum class ResultIndex : std::uint8_t {
  kMethod = 0,
  kSampleCount = 1,
  kArcCoverageDeg = 2,
  kRmsRadialResidualMv = 3,
  kOffsetSinMv = 4,
  kOffsetCosMv = 5,
  kAmplitudeRatio = 6,
  kBetaDeg = 7,
  kRmsAngleResidualDeg = 8,
  kPeakAngleResidualDeg = 9,
  kPointCount = 10,
  // Every fit: the verdict (FitQuality); a refused fit also its reason.
  kQuality = 11,
  kRefusalReason = 12,  ///< calib::FitError value (fit_error.hpp), refused fits only
  // HARMONIC_CONSTANT_SPEED: the drive's motion during the run (calib::MotionFitQuality).
  kMotionWarnings = 13,  ///< calib::motion_warning bits
  kRevolutions = 14,
  kMeanSpeedDps = 15,  ///< speeds in the user's direction, as AngleData Velocity
  kStartSpeedDps = 16,
  kEndSpeedDps = 17,
  kMinSpeedDps = 18,
  kMaxSpeedDps = 19,
  kRippleToneCount = 20,
  kRipple1FrequencyHz = 21,  ///< per tone j (0..2): 21 + 2j frequency, 22 + 2j speed amplitude
  kRipple1SpeedPercent = 22,
  kRipple2FrequencyHz = 23,
  kRipple2SpeedPercent = 24,
  kRipple3FrequencyHz = 25,
  kRipple3SpeedPercent = 26,
  kNoiseRmsDeg = 27,
  kUnexplainedRmsDeg = 28,
  kLeakageEstimateDeg = 29,  ///< the error the unexplained motion may leave in the correction
  kEndOfResults = 255,
};
inline constexpr unsigned kResultIndexCount = 30;  ///< the figures 0..29
inline constexpr unsigned kRippleFigureTones = 3;  ///< tones with figures (21..26)

/// ResultIndex QUALITY: what a client tells the user before SAVE.
enum class FitQuality : std::uint8_t {
  kGood = 0,     ///< nothing unusual
  kWarning = 1,  ///< stored only on purpose: MOTION_WARNINGS says what
  kRefused = 2,  ///< no calibration (Result NACK_FIT_*, REFUSAL_REASON says why)
};

/// Limits of the START_CALIBRATION arguments (DBC comments).
inline constexpr unsigned kMinRevolutions = 1;
/// HARMONIC_CONSTANT_SPEED: the self-calibration tells the drive's motion from the sensor error
/// only over ≥ 2 revolutions (calib::MotionModelOptions::min_revolutions; 3..5 recommended).
inline constexpr unsigned kMinSelfCalibrationRevolutions = 2;
inline constexpr unsigned kMaxRevolutions = 100;
inline constexpr std::uint16_t kDefaultHarmonicMask = 0x00FF;  ///< HarmonicOrders 0 → 1..8

// ---- commands (CalCommand, one struct per multiplexed Command value) ----------------------
struct StartCalibration {
  static constexpr CommandCode kCode = CommandCode::kStartCalibration;
  Method method = Method::kEllipse;
  std::uint8_t revolutions = 1;       ///< 1..100 (2..100 harmonic); ignored for kMultipoint
  std::uint16_t harmonic_orders = 0;  ///< bit k−1 = order k; 0 = 1..8; kHarmonicConstantSpeed
};
struct Abort {
  static constexpr CommandCode kCode = CommandCode::kAbort;
};
struct AddPoint {
  static constexpr CommandCode kCode = CommandCode::kAddPoint;
  double reference_deg = 0.0;  ///< true angle at the current position, user frame, [0, 360)
};
struct Finish {
  static constexpr CommandCode kCode = CommandCode::kFinish;
};
struct Save {
  static constexpr CommandCode kCode = CommandCode::kSave;
};
struct Load {
  static constexpr CommandCode kCode = CommandCode::kLoad;
};
struct ResetDefaults {
  static constexpr CommandCode kCode = CommandCode::kResetDefaults;
};
struct SetZero {
  static constexpr CommandCode kCode = CommandCode::kSetZero;
  double zero_angle_deg = 0.0;  ///< what the current position shall read, [0, 360)
};
struct SetDirection {
  static constexpr CommandCode kCode = CommandCode::kSetDirection;
  Direction direction = Direction::kCcw;
};
struct ReadParameter {
  static constexpr CommandCode kCode = CommandCode::kReadParameter;
  std::uint8_t index = 0;  ///< raw ParameterIndex (unknown → NACK_BAD_ARGUMENT)
};
struct RequestSeed {
  static constexpr CommandCode kCode = CommandCode::kRequestSeed;
};
struct SendKey {
  static constexpr CommandCode kCode = CommandCode::kSendKey;
  std::uint32_t key = 0;
};

using Command = std::variant<StartCalibration, Abort, AddPoint, Finish, Save, Load, ResetDefaults,
                             SetZero, SetDirection, ReadParameter, RequestSeed, SendKey>;

[[nodiscard]] inline CommandCode code_of(const Command& c) noexcept {
  return std::visit([](const auto& v) { return std::decay_t<decltype(v)>::kCode; }, c);
}

// ---- responses (CalResponse) --------------------------------------------------------------
/// A READ_PARAMETER value: integer parameters (CAL_VALID, DIRECTION, MECHANICAL_KIND, the counts,
/// STORE_GENERATION, DBC_REVISION, HARMONIC_ORDER_i) travel in ParameterInteger, the others in
/// ParameterValue (float32); the DBC's multiplexing on ParameterIndex says which.
using ParameterNumber = std::variant<float, std::uint32_t>;

struct ParameterPayload {
  std::uint8_t index = 0;
  ParameterNumber value = 0.0f;
  friend bool operator==(const ParameterPayload&, const ParameterPayload&) = default;
};
struct SeedPayload {
  std::uint32_t seed = 0;
  friend bool operator==(const SeedPayload&, const SeedPayload&) = default;
};
struct ProgressPayload {
  std::uint8_t percent = 0;  ///< 0..100
  double revolutions = 0.0;  ///< covered so far (0.01 rev resolution on the wire)
  std::uint8_t points = 0;   ///< ADD_POINT points so far
  friend bool operator==(const ProgressPayload&, const ProgressPayload&) = default;
};
struct ResultPayload {
  ResultIndex index = ResultIndex::kMethod;
  float value = 0.0f;
  friend bool operator==(const ResultPayload&, const ResultPayload&) = default;
};
/// The last CALIBRATION_RESULT frame of a fit (ResultIndex END_OF_RESULTS).
struct ResultsEndPayload {
  std::uint8_t count = 0;  ///< CALIBRATION_RESULT frames of the fit before this one
  friend bool operator==(const ResultsEndPayload&, const ResultsEndPayload&) = default;
};
/// The answer (Command INVALID_COMMAND) to a frame whose byte 0 is no command code.
struct RejectedPayload {
  std::uint8_t command = 0;  ///< byte 0 of the frame (0 for an empty frame)
  friend bool operator==(const RejectedPayload&, const RejectedPayload&) = default;
};

struct Response {
  /// The command answered (1..12), kInvalidCommand (with RejectedPayload), or 240 / 241 for the
  /// unasked frames: the value alone says what the frame is.
  std::uint8_t command = 0;
  Result result = Result::kAck;
  CalState cal_state = CalState::kIdle;                                       ///< after the command
  security::SecurityState security_state = security::SecurityState::kLocked;  ///< after the command
  std::variant<std::monostate, ParameterPayload, SeedPayload, ProgressPayload, ResultPayload,
               ResultsEndPayload, RejectedPayload>
      payload{};
  friend bool operator==(const Response&, const Response&) = default;
};

/// Whether `raw` is a CalCommand code this build implements (1..12; not 0, 240, 241).
[[nodiscard]] constexpr bool is_command_code(std::uint64_t raw) noexcept {
  return raw >= static_cast<std::uint8_t>(CommandCode::kStartCalibration) &&
         raw <= static_cast<std::uint8_t>(CommandCode::kSendKey);
}

[[nodiscard]] std::string_view to_string(CommandCode code) noexcept;
[[nodiscard]] std::string_view to_string(Result result) noexcept;
[[nodiscard]] std::string_view to_string(CalState state) noexcept;
/// The DBC value-table name, e.g. "MEAN_SPEED_DPS"; "?" for an index without a figure.
[[nodiscard]] std::string_view to_string(ResultIndex index) noexcept;

}  // namespace agw::gateway::commands
