#include "calib/minmax_estimator.hpp"

#include <algorithm>
#include <cmath>

namespace agw::calib {

std::expected<ElectricalFit, FitError> MinMaxEstimator::fit(
    std::span<const Sample> samples) const noexcept {
  if (samples.size() < std::max<std::size_t>(options_.min_samples, 2)) {
    return std::unexpected(FitError::kTooFewSamples);
  }
  double xmax = -INFINITY, xmin = INFINITY, ymax = -INFINITY, ymin = INFINITY;
  double y_at_xmax = 0.0, y_at_xmin = 0.0;
  for (const Sample& s : samples) {
    const double x = s.sin_diff();
    const double y = s.cos_diff();
    if (!std::isfinite(x) || !std::isfinite(y)) return std::unexpected(FitError::kNonFiniteInput);
    if (x > xmax) {
      xmax = x;
      y_at_xmax = y;
    }
    if (x < xmin) {
      xmin = x;
      y_at_xmin = y;
    }
    ymax = std::max(ymax, y);
    ymin = std::min(ymin, y);
  }
  ElectricalParams p;
  p.offset_sin = 0.5 * (xmax + xmin);     // eq 5
  p.offset_cos = 0.5 * (ymax + ymin);     // eq 6
  p.amplitude_sin = 0.5 * (xmax - xmin);  // eq 7
  p.amplitude_cos = 0.5 * (ymax - ymin);  // eq 8
  if (!(p.amplitude_sin > 0.0) || !(p.amplitude_cos > 0.0)) {
    return std::unexpected(FitError::kInsufficientArc);  // a channel did not move
  }
  // eq 10: at the sine maximum the normalised cosine reads sin β, at the minimum −sin β.
  const double c_hi = (y_at_xmax - p.offset_cos) / p.amplitude_cos;
  const double c_lo = (y_at_xmin - p.offset_cos) / p.amplitude_cos;
  const double sin_beta = std::clamp(0.5 * (c_hi - c_lo), -1.0, 1.0);
  p.beta_rad = std::asin(sin_beta);
  if (!is_valid(p)) return std::unexpected(FitError::kInvalidParameters);

  ElectricalFit out{p, assess_electrical(samples, p)};
  if (out.quality.arc_coverage_deg < options_.min_arc_deg) {
    return std::unexpected(FitError::kInsufficientArc);
  }
  return out;
}

}  // namespace agw::calib
