// Texts of the protocol error codes and states.
#include "protocol/errors.hpp"

namespace agw::protocol {

std::string_view to_string(CodecErrc code) noexcept {
  switch (code) {
    case CodecErrc::kInvalidMessageSize:
      return "message size above 64 bytes";
    case CodecErrc::kInvalidSignalLength:
      return "signal length must be 1..64 bits";
    case CodecErrc::kInvalidFloatLength:
      return "float signal must be 32 bits (float32) or 64 bits (float64) long";
    case CodecErrc::kSignalBeyondFdFrame:
      return "signal does not fit a 64-byte CAN FD frame";
    case CodecErrc::kMuxWithoutSwitch:
      return "multiplexed signal without SG_MUL_VAL_ in a message without exactly one 'M' switch";
    case CodecErrc::kUnknownSwitch:
      return "SG_MUL_VAL_ names a switch that is not in the message";
    case CodecErrc::kSwitchNotMultiplexor:
      return "SG_MUL_VAL_ names a switch that is not a multiplexor (M or mNM)";
    case CodecErrc::kConflictingSwitches:
      return "SG_MUL_VAL_ entries name different switches";
    case CodecErrc::kFloatSwitch:
      return "a multiplexor switch cannot be a float signal";
    case CodecErrc::kMuxCycle:
      return "multiplexor switches switch each other (cycle)";
    case CodecErrc::kTooManySignals:
      return "more than 65534 signals in one message";
    case CodecErrc::kUnknownSignal:
      return "no signal of that name in the message";
    case CodecErrc::kInvalidHandle:
      return "invalid signal handle";
    case CodecErrc::kUnknownChoice:
      return "no value description (VAL_) of that name";
    case CodecErrc::kUnknownFrame:
      return "frame id not in the database";
    case CodecErrc::kNotADataFrame:
      return "remote or error frame: no signals";
    case CodecErrc::kBrokenMessage:
      return "message layout is invalid, cannot be decoded";
    case CodecErrc::kSignalOutsidePayload:
      return "signal lies beyond the frame's payload";
    case CodecErrc::kInactiveSignal:
      return "multiplexed signal not selected by its switch in this frame";
    case CodecErrc::kOutOfRange:
      return "value out of range";
    case CodecErrc::kNotANumber:
      return "value is not a number";
    case CodecErrc::kZeroFactor:
      return "factor 0: cannot encode a physical value";
    case CodecErrc::kMissingSignal:
      return "no value given for a signal of the frame";
    case CodecErrc::kDuplicateSignal:
      return "two values given for one signal";
    case CodecErrc::kBufferTooSmall:
      return "output buffer shorter than the message";
  }
  return "unknown codec error";
}

std::string_view to_string(EncodeStatus status) noexcept {
  switch (status) {
    case EncodeStatus::kExact:
      return "exact";
    case EncodeStatus::kClamped:
      return "clamped";
  }
  return "unknown";
}

std::string_view to_string(CandumpErrc code) noexcept {
  switch (code) {
    case CandumpErrc::kLineTooLong:
      return "line too long";
    case CandumpErrc::kBadTimestamp:
      return "bad timestamp";
    case CandumpErrc::kBadInterface:
      return "bad interface name";
    case CandumpErrc::kBadId:
      return "bad CAN id";
    case CandumpErrc::kBadSeparator:
      return "bad separator";
    case CandumpErrc::kBadRemote:
      return "bad remote frame";
    case CandumpErrc::kBadFdFlags:
      return "bad CAN FD flags";
    case CandumpErrc::kBadData:
      return "bad data";
    case CandumpErrc::kBadLength:
      return "bad length";
    case CandumpErrc::kTrailingCharacters:
      return "unexpected characters";
  }
  return "unknown candump error";
}

std::string_view to_string(E2EStatus status) noexcept {
  switch (status) {  // the AUTOSAR names (E2E_P11STATUS_…)
    case E2EStatus::kOk:
      return "OK";
    case E2EStatus::kNoNewData:
      return "NONEWDATA";
    case E2EStatus::kError:
      return "ERROR";
    case E2EStatus::kRepeated:
      return "REPEATED";
    case E2EStatus::kOkSomeLost:
      return "OKSOMELOST";
    case E2EStatus::kWrongSequence:
      return "WRONGSEQUENCE";
  }
  return "unknown";
}

std::string_view to_string(E2EErrc code) noexcept {
  switch (code) {
    case E2EErrc::kNone:
      return "none";
    case E2EErrc::kWrongCrc:
      return "wrong CRC";
    case E2EErrc::kWrongDataIdNibble:
      return "wrong data-ID nibble";
    case E2EErrc::kWrongLength:
      return "wrong length";
    case E2EErrc::kInvalidCounter:
      return "invalid counter 15";
    case E2EErrc::kInvalidConfig:
      return "invalid E2E configuration";
  }
  return "unknown";
}

}  // namespace agw::protocol
