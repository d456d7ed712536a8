// calib/field_angle_tracker.hpp — from the 180°-unique AMR angle to a continuous 360° field
// angle with the Hall latches and (TMAG6181) the quadrant counter. Used by AngleProcessor and by
// the mechanical fits, so calibration and run time extend the angle the same way.
//
// Rules (why: never a 180° flip, exact turns):
//  - Lock (first sample, or after a gap / invalidate()): the half is taken from the Hall bits
//    away from their switching edges, as the datasheet pseudo-code does: for a half-angle
//    θ180 in [45°, 135°) Q0 decides (its edges are at 0°/180°), otherwise Q1 (edges at
//    90°/270°). Each bit is read ≥ 45° from its edge, so Hall misalignment + hysteresis/2 up
//    to 45° cannot flip the result.
//  - While locked the half follows by continuity: the candidate θ180 + 180·k nearest to the
//    prediction (last position + rate·dt) wins; the Hall bits are only checked.
//  - Quadrant counter (Sample::has_quadrant_count and config.use_quadrant_counter): the counter
//    (11-bit, wrapping) is unwrapped; at lock and at every count change an anchor
//    (position, count) is stored and the turn is taken from anchor + 90°·Δcount (rounded to
//    the nearest whole turn of the AMR angle). This keeps turns across gaps (sleep) where
//    continuity alone would guess. Without a counter, turns come from unwrapping.
#pragma once

#include <cstdint>
#include <expected>
#include <span>

#include "calib/electrical.hpp"
#include "calib/fit_error.hpp"
#include "calib/types.hpp"

namespace agw::calib {

struct FieldAngleTrackerConfig {
  bool use_quadrant_counter = true;  ///< use Sample::quadrant_count when present
  double max_gap_s = 0.01;           ///< a longer step between samples → relock
  double hall_tolerance_deg = 45.0;  ///< Hall quadrant may be off by this much (misalignment)
};

/// One tracker step. position_deg = half_angle_deg + 180·half_turns.
struct FieldAngleStep {
  double position_deg = 0.0;       ///< continuous (unwrapped) field angle, degrees
  std::int64_t half_turns = 0;     ///< number of 180° branches added to the half-angle
  bool relocked = false;           ///< half and turn were (re)taken from the Hall bits / counter
  bool hall_consistent = true;     ///< Hall quadrant agrees with the angle within the tolerance
  bool counter_corrected = false;  ///< the quadrant counter overruled continuity by a turn
};

class FieldAngleTracker {
 public:
  explicit FieldAngleTracker(const FieldAngleTrackerConfig& config = {}) noexcept
      : config_(config) {}

  /// half_angle_deg: θ mod 180 in [0, 180) from the corrected AMR signal; s: its sample (time,
  /// Hall bits, counter). Starts at a position in [0, 360) on the very first call.
  FieldAngleStep update(double half_angle_deg, const Sample& s) noexcept;

  /// Continuity is lost (e.g. invalid samples): the next update relocks from the Hall bits
  /// and keeps the turn from the counter or, without one, from the prediction.
  void invalidate() noexcept { locked_ = false; }
  /// Forget everything: the next update starts a new position in [0, 360).
  void reset() noexcept;

  [[nodiscard]] bool locked() const noexcept { return locked_; }
  [[nodiscard]] double position_deg() const noexcept { return position_deg_; }

 private:
  FieldAngleTrackerConfig config_;
  bool locked_ = false;
  bool has_position_ = false;
  double position_deg_ = 0.0;
  double rate_dps_ = 0.0;  // for the prediction only (AngleProcessor has the real tracker)
  double last_t_s_ = 0.0;
  bool has_counter_ = false;
  std::int32_t last_count_ = 0;
  std::int64_t count_unwrapped_ = 0;
  std::int64_t anchor_count_ = 0;
  bool anchor_valid_ = false;
  double anchor_position_deg_ = 0.0;
};

/// The half-angle θ180 in [0, 180) of a corrected point, degrees (fast_atan2).
[[nodiscard]] double half_angle_deg(const CorrectedPoint& p) noexcept;

/// Field angle of every sample, continuous in degrees: electrical correction, atan2,
/// FieldAngleTracker — the run-time chain without mechanical correction. Errors:
/// kReferenceMismatch (out.size() != samples.size()), kInvalidParameters, kNonFiniteInput.
[[nodiscard]] std::expected<void, FitError> measured_angles(
    std::span<const Sample> samples, const ElectricalParams& electrical, std::span<double> out_deg,
    const FieldAngleTrackerConfig& config = {}) noexcept;

}  // namespace agw::calib
