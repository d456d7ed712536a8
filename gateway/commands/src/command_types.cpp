// Names of the protocol values, as in the DBC's value tables (for logs and test output).
#include "gateway/commands/command_types.hpp"

namespace agw::gateway::commands {

std::string_view to_string(CommandCode code) noexcept {
  switch (code) {
    case CommandCode::kInvalidCommand:
      return "INVALID_COMMAND";
    case CommandCode::kStartCalibration:
      return "START_CALIBRATION";
    case CommandCode::kAbort:
      return "ABORT";
    case CommandCode::kAddPoint:
      return "ADD_POINT";
    case CommandCode::kFinish:
      return "FINISH";
    case CommandCode::kSave:
      return "SAVE";
    case CommandCode::kLoad:
      return "LOAD";
    case CommandCode::kResetDefaults:
      return "RESET_DEFAULTS";
    case CommandCode::kSetZero:
      return "SET_ZERO";
    case CommandCode::kSetDirection:
      return "SET_DIRECTION";
    case CommandCode::kReadParameter:
      return "READ_PARAMETER";
    case CommandCode::kRequestSeed:
      return "REQUEST_SEED";
    case CommandCode::kSendKey:
      return "SEND_KEY";
    case CommandCode::kCalibrationProgress:
      return "CALIBRATION_PROGRESS";
    case CommandCode::kCalibrationResult:
      return "CALIBRATION_RESULT";
  }
  return "?";
}

std::string_view to_string(Result result) noexcept {
  switch (result) {
    case Result::kAck:
      return "ACK";
    case Result::kNackUnknownCommand:
      return "NACK_UNKNOWN_COMMAND";
    case Result::kNackBadLength:
      return "NACK_BAD_LENGTH";
    case Result::kNackBadArgument:
      return "NACK_BAD_ARGUMENT";
    case Result::kNackWrongState:
      return "NACK_WRONG_STATE";
    case Result::kNackLocked:
      return "NACK_LOCKED";
    case Result::kNackWrongKey:
      return "NACK_WRONG_KEY";
    case Result::kNackLockedOut:
      return "NACK_LOCKED_OUT";
    case Result::kNackStorageError:
      return "NACK_STORAGE_ERROR";
    case Result::kNackBusy:
      return "NACK_BUSY";
    case Result::kNackFitInsufficientData:
      return "NACK_FIT_INSUFFICIENT_DATA";
    case Result::kNackFitFailed:
      return "NACK_FIT_FAILED";
    case Result::kNackPointSpacing:
      return "NACK_POINT_SPACING";
    case Result::kNackNoStoredCalibration:
      return "NACK_NO_STORED_CALIBRATION";
    case Result::kNackNoValidPosition:
      return "NACK_NO_VALID_POSITION";
  }
  return "?";
}

std::string_view to_string(CalState state) noexcept {
  switch (state) {
    case CalState::kIdle:
      return "IDLE";
    case CalState::kCollecting:
      return "COLLECTING";
    case CalState::kFitting:
      return "FITTING";
    case CalState::kFitted:
      return "FITTED";
    case CalState::kSaved:
      return "SAVED";
  }
  return "?";
}

std::string_view to_string(ResultIndex index) noexcept {
  switch (index) {
    case ResultIndex::kMethod:
      return "METHOD";
    case ResultIndex::kSampleCount:
      return "SAMPLE_COUNT";
    case ResultIndex::kArcCoverageDeg:
      return "ARC_COVERAGE_DEG";
    case ResultIndex::kRmsRadialResidualMv:
      return "RMS_RADIAL_RESIDUAL_MV";
    case ResultIndex::kOffsetSinMv:
      return "OFFSET_SIN_MV";
    case ResultIndex::kOffsetCosMv:
      return "OFFSET_COS_MV";
    case ResultIndex::kAmplitudeRatio:
      return "AMPLITUDE_RATIO";
    case ResultIndex::kBetaDeg:
      return "BETA_DEG";
    case ResultIndex::kRmsAngleResidualDeg:
      return "RMS_ANGLE_RESIDUAL_DEG";
    case ResultIndex::kPeakAngleResidualDeg:
      return "PEAK_ANGLE_RESIDUAL_DEG";
    case ResultIndex::kPointCount:
      return "POINT_COUNT";
    case ResultIndex::kQuality:
      return "QUALITY";
    case ResultIndex::kRefusalReason:
      return "REFUSAL_REASON";
    case ResultIndex::kMotionWarnings:
      return "MOTION_WARNINGS";
    case ResultIndex::kRevolutions:
      return "REVOLUTIONS";
    case ResultIndex::kMeanSpeedDps:
      return "MEAN_SPEED_DPS";
    case ResultIndex::kStartSpeedDps:
      return "START_SPEED_DPS";
    case ResultIndex::kEndSpeedDps:
      return "END_SPEED_DPS";
    case ResultIndex::kMinSpeedDps:
      return "MIN_SPEED_DPS";
    case ResultIndex::kMaxSpeedDps:
      return "MAX_SPEED_DPS";
    case ResultIndex::kRippleToneCount:
      return "RIPPLE_TONE_COUNT";
    case ResultIndex::kRipple1FrequencyHz:
      return "RIPPLE_1_FREQUENCY_HZ";
    case ResultIndex::kRipple1SpeedPercent:
      return "RIPPLE_1_SPEED_PERCENT";
    case ResultIndex::kRipple2FrequencyHz:
      return "RIPPLE_2_FREQUENCY_HZ";
    case ResultIndex::kRipple2SpeedPercent:
      return "RIPPLE_2_SPEED_PERCENT";
    case ResultIndex::kRipple3FrequencyHz:
      return "RIPPLE_3_FREQUENCY_HZ";
    case ResultIndex::kRipple3SpeedPercent:
      return "RIPPLE_3_SPEED_PERCENT";
    case ResultIndex::kNoiseRmsDeg:
      return "NOISE_RMS_DEG";
    case ResultIndex::kUnexplainedRmsDeg:
      return "UNEXPLAINED_RMS_DEG";
    case ResultIndex::kLeakageEstimateDeg:
      return "LEAKAGE_ESTIMATE_DEG";
    case ResultIndex::kEndOfResults:
      return "END_OF_RESULTS";
  }
  return "?";
}

}  // namespace agw::gateway::commands
