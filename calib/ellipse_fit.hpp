// calib/ellipse_fit.hpp — least-squares direct ellipse fit of (sin_diff, cos_diff).
//
// Fitzgibbon's direct fit (1999) in the numerically stable form of Halíř & Flusser (1998), on
// data centred and scaled to unit RMS radius. The conic a·x² + b·xy + c·y² + d·x + e·y + f = 0
// (x = sin_diff, y = cos_diff) is converted to the ElectricalParams model of
// calib/electrical.hpp: centre → offsets; with the quadratic form normalised at the centre,
// sin β = −b/(2·√(ac)), amplitude_sin = 1/√(a·cos²β), amplitude_cos = 1/√(c·cos²β).
// Works on partial arcs (accuracy degrades with noise as the arc shrinks). One pass accumulates
// the 6×6 scatter matrix; a second pass computes the quality figures. No allocation.
#pragma once

#include <cstddef>
#include <expected>
#include <span>

#include "calib/electrical.hpp"
#include "calib/fit_error.hpp"
#include "calib/types.hpp"

namespace agw::calib {

struct EllipseFitOptions {
  std::size_t min_samples = 16;
  double min_arc_deg = 60.0;   ///< electrical arc below which the fit is refused
  double max_beta_deg = 30.0;  ///< |β| above this is "not an ellipse of this sensor"
  /// RMS radial residual / mean amplitude above this is "not an ellipse" (the direct fit always
  /// returns an ellipse, also for points on a hyperbola or a scatter). Noise of 0.5 mV gives
  /// 0.04 %, a 1 % bridge 3rd harmonic ≈ 1 %.
  double max_relative_residual = 0.05;
};

class EllipseFit {
 public:
  explicit EllipseFit(const EllipseFitOptions& options = {}) noexcept : options_(options) {}

  /// Errors: kTooFewSamples, kNonFiniteInput, kNotAnEllipse (no ellipse, |β| or residual
  /// above the limits), kInsufficientArc (arc below min_arc_deg, or no motion at all).
  [[nodiscard]] std::expected<ElectricalFit, FitError> fit(
      std::span<const Sample> samples) const noexcept;

 private:
  EllipseFitOptions options_;
};

}  // namespace agw::calib
