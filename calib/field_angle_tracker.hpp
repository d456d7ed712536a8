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

#include <cmath>
#include <cstdint>
#include <expected>
#include <span>

#include "calib/electrical.hpp"
#include "calib/fast_math.hpp"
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
  FieldAngleStep update_general(double half_angle_deg, const Sample& s) noexcept;
  /// Continuity: how many 180° branches to add to the half-angle for the position nearest the
  /// prediction dt after the last sample. Both paths of update() take their branch here.
  [[nodiscard]] double nearest_branch(double half_deg, double dt) const noexcept;
  /// The prediction's rate: a first-order filter of the speed of the step to p (dt > 0).
  void filter_rate(double p, double dt) noexcept;
  void finish(FieldAngleStep& st, double half_deg, double k, const Sample& s) const noexcept;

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

/// The 180°-unique angle of a corrected point (c, s) = r·(cos 2θ, sin 2θ), r = |(c, s)|:
///   deg  θ180 in [0, 180) (fast_atan2),
///   cos, sin of θa = φ/2 in (−90°, 90°] from the half-angle formulas (no trigonometric call),
///   flipped: θ180 = θa + 180°·flipped.
/// With a tracker step, cos/sin of θm = θ180 + 180°·half_turns are
/// (−1)^(half_turns + flipped)·(cos, sin). r ≤ 0 gives cos = 1, sin = 0.
struct HalfAngle {
  double deg = 0.0;
  double cos = 1.0;
  double sin = 0.0;
  bool flipped = false;
};

[[nodiscard]] inline HalfAngle half_angle(const CorrectedPoint& p, double r) noexcept {
  constexpr double kRadToDeg = 57.29577951308232;
  HalfAngle h;
  h.deg = 0.5 * fast_atan2(p.s, p.c) * kRadToDeg;  // θa in (−90°, 90°]
  if (h.deg < 0.0) {
    h.deg += 180.0;
    h.flipped = true;
    if (h.deg >= 180.0) {  // θa = −tiny: that is the angle 0
      h.deg = 0.0;
      h.flipped = false;
    }
  }
  if (r > 0.0) {
    // (cos θa, sin θa) ∝ (r + c, s) ∝ (|s|, ±(r − c)): the form without cancellation.
    if (p.c >= 0.0) {
      const double inv = 1.0 / std::sqrt(2.0 * r * (r + p.c));
      h.cos = (r + p.c) * inv;
      h.sin = p.s * inv;
    } else {
      const double inv = 1.0 / std::sqrt(2.0 * r * (r - p.c));
      h.sin = std::copysign((r - p.c) * inv, p.s);
      h.cos = std::fabs(p.s) * inv;
    }
  }
  return h;
}

/// θ180 only (degrees in [0, 180)).
[[nodiscard]] inline double half_angle_deg(const CorrectedPoint& p) noexcept {
  return half_angle(p, 0.0).deg;
}

/// Field angle of every sample, continuous in degrees: electrical correction, atan2,
/// FieldAngleTracker — the run-time chain without mechanical correction. Errors:
/// kReferenceMismatch (out.size() != samples.size()), kInvalidParameters, kNonFiniteInput.
[[nodiscard]] std::expected<void, FitError> measured_angles(
    std::span<const Sample> samples, const ElectricalParams& electrical, std::span<double> out_deg,
    const FieldAngleTrackerConfig& config = {}) noexcept;

// ---- the per-sample step, inline (it runs at the sample rate) -------------------------------

inline void FieldAngleTracker::finish(FieldAngleStep& st, double half_deg, double k,
                                      const Sample& s) const noexcept {
  const bool odd = (static_cast<std::int64_t>(k) & 1) != 0;
  const double theta360 = odd ? half_deg + 180.0 : half_deg;
  const double centre = 90.0 * hall_quadrant(s.q0, s.q1) + 45.0;
  double d = std::fabs(theta360 - centre);
  if (d > 180.0) d = 360.0 - d;
  st.hall_consistent = d <= 45.0 + config_.hall_tolerance_deg;
  st.position_deg = position_deg_;
  st.half_turns = static_cast<std::int64_t>(k);
}

inline double FieldAngleTracker::nearest_branch(double half_deg, double dt) const noexcept {
  constexpr double kInv180 = 1.0 / 180.0;
  return fast_round((position_deg_ + rate_dps_ * dt - half_deg) * kInv180);
}

inline void FieldAngleTracker::filter_rate(double p, double dt) noexcept {
  rate_dps_ += 0.25 * ((p - position_deg_) / dt - rate_dps_);
}

inline FieldAngleStep FieldAngleTracker::update(double half_deg, const Sample& s) noexcept {
  const double dt = s.t_s - last_t_s_;
  const bool counter = config_.use_quadrant_counter && s.has_quadrant_count;
  // Locked, a normal time step and no counter event: continuity. Everything else (lock, gap,
  // time not increasing, counter change) takes the general path.
  if (!locked_ || !(dt > 0.0 && dt <= config_.max_gap_s) || counter != has_counter_ ||
      (counter && s.quadrant_count != last_count_)) [[unlikely]] {
    return update_general(half_deg, s);
  }
  // The fast path: the locked branch of update_general() without its lock, gap and counter
  // handling (same nearest_branch and filter_rate, so the same result to the bit).
  const double k = nearest_branch(half_deg, dt);
  const double p = half_deg + 180.0 * k;
  filter_rate(p, dt);
  position_deg_ = p;
  last_t_s_ = s.t_s;
  FieldAngleStep st;
  finish(st, half_deg, k, s);
  return st;
}

}  // namespace agw::calib
