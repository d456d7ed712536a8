// calib/mechanical_stream.hpp — INTERNAL to agw_calib (not part of the API): the record walk
// shared by HarmonicFit and MultipointTableBuilder, so both see the same measured angle θm and
// the same reference handling.
#pragma once

#include <cmath>
#include <cstddef>
#include <expected>
#include <span>

#include "calib/angle_wrap.hpp"
#include "calib/electrical.hpp"
#include "calib/field_angle_tracker.hpp"
#include "calib/fit_error.hpp"
#include "calib/harmonic_fit.hpp"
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
template <class F>
void walk_record(std::span<const Sample> samples, const ElectricalParams& electrical,
                 const AngleReference& reference, F&& f) noexcept {
  const ElectricalCorrection corr(electrical);
  FieldAngleTracker tracker;
  double ref_unwrapped = 0.0, ref_last = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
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

/// The harmonic solution with the nuisance parameters the table fit reuses.
struct HarmonicSolution {
  HarmonicFitResult result{};
  double theta0_deg = 0.0;  ///< constant term of the model
  double speed_dps = 0.0;   ///< ω (constant speed only)
  double t_ref_s = 0.0;     ///< time origin of the linear term
};

[[nodiscard]] std::expected<HarmonicSolution, FitError> solve_harmonics(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const AngleReference& reference, const HarmonicFitOptions& options) noexcept;

/// Model value without the harmonics: θ0 + ω·(t − t_ref) (constant speed) or θ0 (column).
[[nodiscard]] inline double baseline_deg(const HarmonicSolution& h, double t_s) noexcept {
  return h.theta0_deg + h.speed_dps * (t_s - h.t_ref_s);
}

}  // namespace agw::calib::detail
