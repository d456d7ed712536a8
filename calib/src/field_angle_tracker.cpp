#include "calib/field_angle_tracker.hpp"

#include <cmath>

#include "calib/fast_math.hpp"

namespace agw::calib {
namespace {

// The half (0: θ = θ180, 1: θ = θ180 + 180°) from the Hall bits, each read ≥ 45° away from its
// switching edge (datasheet pseudo-code).
int hall_half(double half_deg, bool q0, bool q1) noexcept {
  if (half_deg >= 45.0 && half_deg < 135.0) return q0 ? 1 : 0;  // Q0 = 1: sin θ < 0
  if (half_deg < 45.0) return q1 ? 1 : 0;                       // near 0°: Q1 = 1 → near 180°
  return q1 ? 0 : 1;                                            // near 180°: Q1 = 0 → near 360°
}

constexpr double kInv360 = 1.0 / 360.0;
constexpr double kMaxGuessDeg = 1e9;     // ≈ 2.8·10⁶ turns: 77 h at 6000 rpm
constexpr double kInv180 = 1.0 / 180.0;  // p = half + 180·k

// Difference of two 11-bit two's-complement counter readings, in [−1024, 1023].
std::int32_t counter_delta(std::int32_t now, std::int32_t before) noexcept {
  std::int32_t d = (now - before) % kQuadrantCountModulus;
  if (d < 0) d += kQuadrantCountModulus;
  if (d >= kQuadrantCountModulus / 2) d -= kQuadrantCountModulus;
  return d;
}

}  // namespace

void FieldAngleTracker::reset() noexcept {
  const FieldAngleTrackerConfig c = config_;
  *this = FieldAngleTracker(c);
}

FieldAngleStep FieldAngleTracker::update_general(double half_deg, const Sample& s) noexcept {
  FieldAngleStep st;
  const bool use_counter = config_.use_quadrant_counter && s.has_quadrant_count;
  bool count_changed = false;
  if (use_counter) {
    if (!has_counter_) {
      has_counter_ = true;
      count_unwrapped_ = 0;
      anchor_count_ = 0;
      anchor_position_deg_ = 0.0;
      anchor_valid_ = false;  // set below (relock) from a known position
      locked_ = false;
    } else {
      const std::int32_t d = counter_delta(s.quadrant_count, last_count_);
      count_unwrapped_ += d;
      count_changed = d != 0;
    }
    last_count_ = s.quadrant_count;
  } else {
    has_counter_ = false;
  }

  const double dt = has_position_ ? s.t_s - last_t_s_ : 0.0;
  const bool gap = !(dt <= config_.max_gap_s);  // also NaN
  const double dt_pred = (std::isfinite(dt) && dt > 0.0) ? dt : 0.0;

  double p = 0.0;
  if (!locked_ || gap) {
    const double theta360 = half_deg + 180.0 * hall_half(half_deg, s.q0, s.q1);
    if (!has_position_) {
      p = theta360;
    } else {
      // Turn from the counter when it was anchored, else from the prediction. A predicted
      // step beyond kMaxGuessDeg comes from an absurd time jump, not from motion: no guess
      // (and no position so far out that half_turns would overflow).
      double step = rate_dps_ * dt_pred;
      if (!(std::fabs(step) <= kMaxGuessDeg)) step = 0.0;
      const double ref =
          (use_counter && anchor_valid_)
              ? anchor_position_deg_ + 90.0 * static_cast<double>(count_unwrapped_ - anchor_count_)
              : position_deg_ + step;
      p = theta360 + 360.0 * fast_round((ref - theta360) * kInv360);
    }
    if (use_counter) {
      anchor_position_deg_ = p;
      anchor_count_ = count_unwrapped_;
      anchor_valid_ = true;
    }
    rate_dps_ = (has_position_ && dt_pred > 0.0 && !gap) ? rate_dps_ : 0.0;
    st.relocked = true;
    locked_ = true;
  } else {
    p = half_deg + 180.0 * nearest_branch(half_deg, dt_pred);
    if (use_counter && count_changed) {
      if (anchor_valid_) {
        const double p_cnt =
            anchor_position_deg_ + 90.0 * static_cast<double>(count_unwrapped_ - anchor_count_);
        const double p2 = p + 360.0 * fast_round((p_cnt - p) * kInv360);
        if (p2 != p) {
          st.counter_corrected = true;
          p = p2;
        }
      }
      anchor_position_deg_ = p;
      anchor_count_ = count_unwrapped_;
      anchor_valid_ = true;
    }
    if (dt_pred > 0.0) filter_rate(p, dt_pred);
  }

  has_position_ = true;
  position_deg_ = p;
  last_t_s_ = s.t_s;

  finish(st, half_deg, fast_round((p - half_deg) * kInv180), s);
  return st;
}

std::expected<void, FitError> measured_angles(std::span<const Sample> samples,
                                              const ElectricalParams& electrical,
                                              std::span<double> out_deg,
                                              const FieldAngleTrackerConfig& config) noexcept {
  if (out_deg.size() != samples.size()) return std::unexpected(FitError::kReferenceMismatch);
  if (!is_valid(electrical)) return std::unexpected(FitError::kInvalidParameters);
  const ElectricalCorrection corr(electrical);
  FieldAngleTracker tracker(config);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const CorrectedPoint p = corr.apply(samples[i]);
    if (!std::isfinite(p.c) || !std::isfinite(p.s) || !std::isfinite(samples[i].t_s)) {
      return std::unexpected(FitError::kNonFiniteInput);
    }
    out_deg[i] = tracker.update(half_angle(p, 0.0).deg, samples[i]).position_deg;
  }
  return {};
}

}  // namespace agw::calib
