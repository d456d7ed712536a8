#include "calib/fit_error.hpp"

#include <string>

namespace agw::calib {

std::string_view to_string(FitError e) noexcept {
  switch (e) {
    case FitError::kTooFewSamples:
      return "too few samples for the fit";
    case FitError::kNonFiniteInput:
      return "non-finite value (NaN or infinity) in the input";
    case FitError::kInsufficientArc:
      return "electrical arc too short for the fit";
    case FitError::kNotAnEllipse:
      return "the samples do not describe an ellipse";
    case FitError::kInsufficientCoverage:
      return "mechanical angle not covered all round (gap too large or less than a turn)";
    case FitError::kNoMotion:
      return "constant-speed reference, but the angle does not advance";
    case FitError::kReferenceMismatch:
      return "reference angles do not match the samples (length, direction or scale)";
    case FitError::kInvalidOrders:
      return "invalid harmonic orders";
    case FitError::kInvalidParameters:
      return "unusable electrical parameters";
    case FitError::kTooFewPoints:
      return "too few calibration points";
    case FitError::kTooManyPoints:
      return "too many calibration points";
    case FitError::kDuplicatePoint:
      return "two calibration points at the same angle";
    case FitError::kPointSpacing:
      return "calibration points more than 30 degrees apart";
    case FitError::kIllConditioned:
      return "the fit is ill-conditioned for these data";
    case FitError::kTimeNotIncreasing:
      return "sample times are not strictly increasing";
    case FitError::kTooFewRevolutions:
      return "too few revolutions to tell the shaft's motion from the sensor error (the "
             "self-calibration needs at least 2 revolutions, 3 to 5 recommended)";
    case FitError::kShaftStopped:
      return "the shaft stopped or nearly stopped during the run (self-calibration needs "
             "continuous rotation)";
    case FitError::kDirectionReversal:
      return "the shaft turned backwards during the run (self-calibration needs one direction)";
    case FitError::kRippleNotSeparable:
      return "speed ripple too close to a multiple of the rotation frequency to be told apart "
             "from the sensor error (more revolutions, another speed, or an encoder reference)";
    case FitError::kMotionNotExplained:
      return "the shaft's motion is not explained by the motion model (speed changes too fast "
             "or ripple beyond the model): the calibration would carry it as error";
    case FitError::kInvalidOptions:
      return "invalid fit options (motion model: trend degree 1-8, spline knots 0 or at least "
             "1 revolution apart, at most 3 ripple tones)";
  }
  return "unknown fit error";
}

namespace {
class FitErrorCategory final : public std::error_category {
 public:
  [[nodiscard]] const char* name() const noexcept override { return "agw.calib.fit"; }
  [[nodiscard]] std::string message(int ev) const override {
    return std::string(to_string(static_cast<FitError>(ev)));
  }
};
}  // namespace

const std::error_category& fit_error_category() noexcept {
  static const FitErrorCategory category;
  return category;
}

std::error_code make_error_code(FitError e) noexcept {
  return {static_cast<int>(e), fit_error_category()};
}

}  // namespace agw::calib
