// protocol/errors.hpp — every error code and check state of the codec, the E2E helpers and the
// candump reader, named once. Errors are values (std::expected<T, …>); nothing here throws.
#pragma once

#include <cstdint>
#include <string_view>

namespace agw::protocol {

/// Why a signal codec could not be built, or why one encode/decode call failed.
enum class CodecErrc : std::uint8_t {
  // --- building a codec from the DBC model (MessageCodec::build) ---
  kInvalidMessageSize,    ///< message size above 64 bytes
  kInvalidSignalLength,   ///< length 0 or above 64 bits
  kInvalidFloatLength,    ///< SIG_VALTYPE_ float32 with length != 32, float64 with length != 64
  kSignalBeyondFdFrame,   ///< the signal's bits do not fit even a 64-byte CAN FD frame
  kMuxWithoutSwitch,      ///< mN signal, no SG_MUL_VAL_, and not exactly one `M` switch
  kUnknownSwitch,         ///< SG_MUL_VAL_ names a signal that is not in the message
  kSwitchNotMultiplexor,  ///< SG_MUL_VAL_ names a signal that is not M / mNM
  kConflictingSwitches,   ///< one signal with SG_MUL_VAL_ entries for two different switches
  kFloatSwitch,           ///< a multiplexor switch declared float
  kMuxCycle,              ///< switches that switch each other
  kTooManySignals,        ///< more than 65534 signals in a message
  // --- look-ups ---
  kUnknownSignal,  ///< no signal of that name
  kInvalidHandle,  ///< default-constructed handle, or a handle of another codec
  kUnknownChoice,  ///< no VAL_ entry of that name
  kUnknownFrame,   ///< no message with that id in the database
  kNotADataFrame,  ///< remote or error frame given to decode
  kBrokenMessage,  ///< the message's codec could not be built (see DatabaseCodec::broken)
  // --- decoding ---
  kSignalOutsidePayload,  ///< the signal (or its switch) ends beyond the frame's actual payload
  kInactiveSignal,        ///< multiplexed signal whose switch does not select it in this frame
  kOverlappingSignals,    ///< two active signals share bits: the frame's meaning is ambiguous
  // --- encoding ---
  kOutOfRange,       ///< strict policy: value outside [min, max] or outside the raw bit range
  kNotANumber,       ///< NaN for an integer signal, or for a float signal with a range
  kZeroFactor,       ///< factor 0: no raw value gives the requested physical value
  kMissingSignal,    ///< whole-frame encode without a value for an active signal
  kDuplicateSignal,  ///< whole-frame encode with two values for one signal
  kBufferTooSmall,   ///< output buffer shorter than the message
};

/// Result of a successful encode of one value.
enum class EncodeStatus : std::uint8_t {
  kExact,    ///< the value (rounded to the nearest raw step) was in range
  kClamped,  ///< the value was outside its range and was clamped to the nearest limit
};

/// Why a candump line could not be read.
enum class CandumpErrc : std::uint8_t {
  kLineTooLong,  ///< longer than kMaxCandumpLine
  kBadTimestamp,
  kBadInterface,
  kBadId,
  kBadSeparator,
  kBadRemote,
  kBadFdFlags,
  kBadData,
  kBadLength,
  kTrailingCharacters,
};

/// Outcome of checking one received E2E-protected frame (AUTOSAR E2E P11 style).
enum class E2EStatus : std::uint8_t {
  kOk,              ///< CRC right, counter advanced by one
  kInitial,         ///< CRC right, first frame seen (no previous counter to compare)
  kRepeated,        ///< CRC right, same counter as the previous frame (duplicate, not new data)
  kLost,            ///< CRC right, counter advanced by 2..max_delta: frames were lost
  kWrongSequence,   ///< CRC right, counter jumped by more than max_delta (resynchronises)
  kWrongCrc,        ///< CRC mismatch: frame must be discarded
  kInvalidCounter,  ///< CRC right but the counter holds 15, which the sender never uses
  kTooShort,        ///< frame too short for the configured CRC/counter positions
};

[[nodiscard]] std::string_view to_string(CodecErrc code) noexcept;
[[nodiscard]] std::string_view to_string(EncodeStatus status) noexcept;
[[nodiscard]] std::string_view to_string(CandumpErrc code) noexcept;
[[nodiscard]] std::string_view to_string(E2EStatus status) noexcept;

}  // namespace agw::protocol
