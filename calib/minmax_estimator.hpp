// calib/minmax_estimator.hpp — the app note's max/min method (SLYA085 eq 5–10), the documented
// baseline for the electrical calibration.
//
//   offset    = (max + min)/2,  amplitude = (max − min)/2            per channel (eq 5–8)
//   β: at the sine channel's maximum φ + β = 90°, so the normalised cosine there is
//      cos(90° − β) = sin β; at its minimum it is −sin β. β = asin of the mean of the two
//      (the "cosine zero crossing vs. sine maximum" comparison of eq 10, done without a
//      time base).
// Needs (at least) one full electrical period, i.e. half a mechanical turn. With noise σ the
// extremes are biased outwards (amplitude too large by ~3σ for 10⁴ samples) and β is read at a
// noisy peak position; EllipseFit uses every sample and has neither problem.
#pragma once

#include <cstddef>
#include <expected>
#include <span>

#include "calib/electrical.hpp"
#include "calib/fit_error.hpp"
#include "calib/types.hpp"

namespace agw::calib {

struct MinMaxOptions {
  std::size_t min_samples = 32;
  double min_arc_deg = 350.0;  ///< electrical coverage required (the extremes must be seen)
};

class MinMaxEstimator {
 public:
  explicit MinMaxEstimator(const MinMaxOptions& options = {}) noexcept : options_(options) {}

  /// Errors: kTooFewSamples, kNonFiniteInput, kInsufficientArc (a flat channel, or less than
  /// min_arc_deg of electrical arc), kInvalidParameters (|β| ≥ 45°).
  [[nodiscard]] std::expected<ElectricalFit, FitError> fit(
      std::span<const Sample> samples) const noexcept;

 private:
  MinMaxOptions options_;
};

}  // namespace agw::calib
