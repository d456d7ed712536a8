// calib/electrical.hpp — the electrical model of the AMR channels and its inverse.
//
// Model (calib/types.hpp, ElectricalParams), φ = 2θ the electrical angle:
//   sin_diff = offset_sin + amplitude_sin·sin(φ + β),   cos_diff = offset_cos + amplitude_cos·cos φ
// Inverse (app note eq 5–10): u = (sin_diff − offset_sin)/amplitude_sin,
// v = (cos_diff − offset_cos)/amplitude_cos, then
//   cos φ ∝ v,   sin φ ∝ (u − v·sin β)/cos β,
// so the corrected point lies on the unit circle; its radius is the signal amplitude relative
// to the calibrated one (1 = nominal).
#pragma once

#include <cstddef>
#include <span>

#include "calib/types.hpp"

namespace agw::calib {

/// Upper bound on |β| accepted anywhere (beyond it the channels are hardly independent).
inline constexpr double kMaxBetaRad = 0.785398163397448;  // 45°

/// True when the parameters can be inverted: finite, amplitudes > 0, |β| < kMaxBetaRad.
[[nodiscard]] bool is_valid(const ElectricalParams& p) noexcept;

/// A point after electrical correction: (c, s) = r·(cos φ, sin φ).
struct CorrectedPoint {
  double c = 0.0;
  double s = 0.0;
};

/// The inverse model, precomputed for the per-sample path (multiplications only).
class ElectricalCorrection {
 public:
  /// Identity for the default ElectricalParams{} (zero offsets, 1.98 V amplitudes, β = 0).
  ElectricalCorrection() noexcept : ElectricalCorrection(ElectricalParams{}) {}
  /// Precondition: is_valid(p); otherwise the default parameters are used.
  explicit ElectricalCorrection(const ElectricalParams& p) noexcept;

  [[nodiscard]] CorrectedPoint apply(double sin_diff, double cos_diff) const noexcept {
    const double v = (cos_diff - offset_cos_) * inv_amp_cos_;
    const double u = (sin_diff - offset_sin_) * inv_amp_sin_;
    return {v, u * sec_beta_ - v * tan_beta_};
  }
  [[nodiscard]] CorrectedPoint apply(const Sample& s) const noexcept {
    return apply(s.sin_diff(), s.cos_diff());
  }
  [[nodiscard]] const ElectricalParams& params() const noexcept { return params_; }

 private:
  ElectricalParams params_{};
  double offset_sin_ = 0.0, offset_cos_ = 0.0;
  double inv_amp_sin_ = 1.0, inv_amp_cos_ = 1.0;
  double sec_beta_ = 1.0, tan_beta_ = 0.0;
};

/// How well a set of electrical parameters explains a record.
struct ElectricalFitQuality {
  std::size_t sample_count = 0;
  /// Electrical angle φ covered, degrees in [0, 360]: 360 minus the largest empty gap of the
  /// corrected angle in 1° bins (a full mechanical half-turn gives 360).
  double arc_coverage_deg = 0.0;
  /// RMS and peak of (radius − 1)·mean amplitude, volts: the distance of the samples from the
  /// fitted ellipse along the radius (noise + unmodelled distortion).
  double rms_radial_residual_v = 0.0;
  double peak_radial_residual_v = 0.0;
};

/// Result of an electrical estimator (MinMaxEstimator, EllipseFit).
struct ElectricalFit {
  ElectricalParams params{};
  ElectricalFitQuality quality{};
};

/// Quality figures of `params` on `samples` (non-finite samples are skipped and not counted).
/// Precondition: is_valid(params).
[[nodiscard]] ElectricalFitQuality assess_electrical(std::span<const Sample> samples,
                                                     const ElectricalParams& params) noexcept;

/// The Hall quadrant 0..3 from the Gray-coded latches (00 → 0, 10 → 1, 11 → 2, 01 → 3 as
/// Q1Q0), i.e. the field angle lies in [90·q, 90·q + 90) up to the Hall misalignment.
[[nodiscard]] constexpr int hall_quadrant(bool q0, bool q1) noexcept {
  return q1 ? (q0 ? 2 : 1) : (q0 ? 3 : 0);
}

}  // namespace agw::calib
