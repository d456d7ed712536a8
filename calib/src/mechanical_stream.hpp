// calib/src/mechanical_stream.hpp — INTERNAL to agw_calib (not part of the API): the record walk
// shared by HarmonicFit and MultipointTableBuilder, so both see the same measured angle θm and
// the same reference handling.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <expected>
#include <span>

#include "calib/angle_wrap.hpp"
#include "calib/electrical.hpp"
#include "calib/field_angle_tracker.hpp"
#include "calib/fit_error.hpp"
#include "calib/harmonic_fit.hpp"
#include "calib/src/motion_basis.hpp"
#include "calib/types.hpp"

namespace agw::calib::detail {

/// Checks what every mechanical fit needs: valid parameters, enough finite samples, increasing
/// time (constant speed), a reference of the right length with finite values.
[[nodiscard]] std::expected<void, FitError> check_mechanical_input(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const AngleReference& reference, std::size_t min_samples) noexcept;

/// Walks the record: f(i, t_s, theta_m_continuous_deg, y_deg, cos θm, sin θm) where y is the
/// quantity the mechanical model explains — θm itself (constant speed) or θm − unwrapped
/// reference (column). cos/sin come from the half-angle formulas (as at run time).
/// `stride` > 1 visits every stride-th sample only (the caller makes sure the angle moves by
/// far less than 90° and the time by less than the tracker's gap between visited samples).
template <class F>
void walk_record(std::span<const Sample> samples, const ElectricalParams& electrical,
                 const AngleReference& reference, F&& f, std::size_t stride = 1) noexcept {
  const ElectricalCorrection corr(electrical);
  FieldAngleTracker tracker;
  double ref_unwrapped = 0.0, ref_last = 0.0;
  for (std::size_t i = 0; i < samples.size(); i += stride) {
    const Sample& s = samples[i];
    const CorrectedPoint p = corr.apply(s);
    const HalfAngle h = half_angle(p, std::sqrt(p.c * p.c + p.s * p.s));
    const FieldAngleStep st = tracker.update(h.deg, s);
    const double theta = st.position_deg;
    const double sign = ((st.half_turns + (h.flipped ? 1 : 0)) & 1) != 0 ? -1.0 : 1.0;
    double y = theta;
    if (!reference.is_constant_speed()) {
      const double r = reference.reference_deg[i];
      if (i == 0) {
        ref_unwrapped = r;
      } else {
        ref_unwrapped += wrap180(r - ref_last);
      }
      ref_last = r;
      y = theta - ref_unwrapped;
    }
    f(i, s.t_s, theta, y, sign * h.cos, sign * h.sin);
  }
}

/// cos(kθ), sin(kθ) for k = 1..max_order from cos θ, sin θ: z^k = z^⌊k/2⌋·z^⌈k/2⌉.
void harmonic_powers(double c1, double s1, unsigned max_order,
                     std::array<double, kMaxHarmonicOrder + 1>& ck,
                     std::array<double, kMaxHarmonicOrder + 1>& sk) noexcept;

/// The harmonic solution with the nuisance parameters the table fit reuses.
struct HarmonicSolution {
  HarmonicFitResult result{};
  bool self_calibration = false;  ///< constant speed: `motion` is the model's baseline
  double theta0_deg = 0.0;        ///< column reference: the constant of the model
  MotionSolution motion{};        ///< constant speed: trend + tones
};

[[nodiscard]] std::expected<HarmonicSolution, FitError> solve_harmonics(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const AngleReference& reference, const HarmonicFitOptions& options) noexcept;

/// The constant-speed (self-calibration) part of solve_harmonics: calib/src/motion_fit.cpp.
[[nodiscard]] std::expected<HarmonicSolution, FitError> solve_self_calibration(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const HarmonicFitOptions& options) noexcept;

/// Model value without the harmonics: the motion (constant speed) or θ0 (column).
[[nodiscard]] inline double baseline_deg(const HarmonicSolution& h, double t_s) noexcept {
  return h.self_calibration ? h.motion.position_deg(t_s) : h.theta0_deg;
}

}  // namespace agw::calib::detail
