// gateway/pipeline/angle_status.hpp — AngleData.Status: the one place that decides it.
//
// Priority (the first rule that applies):
//   FAULT           the source is stale (nothing within the time-out), no sample yet, or the
//                   last sample is invalid (fault band, stuck signal, saturation, radius out of
//                   range: calib::AngleOutput::valid false) — Angle is then SNA
//   DEGRADED        a health flag (calib::health, other than kNotCalibrated) was raised at any
//                   sample since the previous AngleData frame, but the angle is valid
//   CALIBRATING     a calibration session is collecting or fitting
//   NOT_CALIBRATED  the default calibration is in use (none stored, or the stored one invalid)
//   OK
#pragma once

#include <cstdint>
#include <string_view>

#include "calib/types.hpp"

namespace agw::gateway::pipeline {

/// Values are the DBC's `VAL_ 400 Status` table.
enum class AngleStatus : std::uint8_t {
  kOk = 0,
  kNotCalibrated = 1,
  kCalibrating = 2,
  kDegraded = 3,
  kFault = 4,
};

struct StatusInputs {
  bool stale = false;           ///< SensorStale now
  bool have_sample = false;     ///< at least one sample processed
  bool valid = false;           ///< the last sample's AngleOutput::valid
  std::uint32_t flags = 0;      ///< health bits latched since the previous AngleData frame
  bool calibrating = false;     ///< CalState COLLECTING or FITTING
  bool not_calibrated = false;  ///< the last sample's kNotCalibrated flag
};

/// Health bits that make the status DEGRADED (all but kNotCalibrated).
inline constexpr std::uint32_t kDegradingFlags =
    calib::health::kRadiusOutOfRange | calib::health::kOffsetDrift | calib::health::kHallMismatch |
    calib::health::kSaturated | calib::health::kDiagnosticBand | calib::health::kSignalStuck;

[[nodiscard]] constexpr AngleStatus decide_status(const StatusInputs& in) noexcept {
  if (in.stale || !in.have_sample || !in.valid) return AngleStatus::kFault;
  if ((in.flags & kDegradingFlags) != 0) return AngleStatus::kDegraded;
  if (in.calibrating) return AngleStatus::kCalibrating;
  if (in.not_calibrated) return AngleStatus::kNotCalibrated;
  return AngleStatus::kOk;
}

/// "OK", "NOT_CALIBRATED", "CALIBRATING", "DEGRADED", "FAULT" (the DBC names).
[[nodiscard]] std::string_view to_string(AngleStatus s) noexcept;

}  // namespace agw::gateway::pipeline
