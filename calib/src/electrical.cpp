#include "calib/electrical.hpp"

#include <cmath>

#include "calib/fast_math.hpp"
#include "calib/src/angle_coverage.hpp"

namespace agw::calib {

bool is_valid(const ElectricalParams& p) noexcept {
  return std::isfinite(p.offset_sin) && std::isfinite(p.offset_cos) &&
         std::isfinite(p.amplitude_sin) && std::isfinite(p.amplitude_cos) &&
         std::isfinite(p.beta_rad) && p.amplitude_sin > 0.0 && p.amplitude_cos > 0.0 &&
         std::fabs(p.beta_rad) < kMaxBetaRad;
}

ElectricalCorrection::ElectricalCorrection(const ElectricalParams& p) noexcept
    : params_(is_valid(p) ? p : ElectricalParams{}) {
  offset_sin_ = params_.offset_sin;
  offset_cos_ = params_.offset_cos;
  inv_amp_sin_ = 1.0 / params_.amplitude_sin;
  inv_amp_cos_ = 1.0 / params_.amplitude_cos;
  sec_beta_ = 1.0 / std::cos(params_.beta_rad);
  tan_beta_ = std::tan(params_.beta_rad);
}

ElectricalFitQuality assess_electrical(std::span<const Sample> samples,
                                       const ElectricalParams& params) noexcept {
  constexpr double kRadToDeg = 57.29577951308232;
  const ElectricalCorrection corr(params);
  const double mean_amp = 0.5 * (corr.params().amplitude_sin + corr.params().amplitude_cos);
  AngleCoverage coverage;
  ElectricalFitQuality q;
  double sum_sq = 0.0;
  for (const Sample& s : samples) {
    const double x = s.sin_diff();
    const double y = s.cos_diff();
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    const CorrectedPoint p = corr.apply(x, y);
    const double r = std::sqrt(p.c * p.c + p.s * p.s);
    const double res = (r - 1.0) * mean_amp;
    sum_sq += res * res;
    q.peak_radial_residual_v = std::fmax(q.peak_radial_residual_v, std::fabs(res));
    coverage.add(fast_atan2(p.s, p.c) * kRadToDeg);
    ++q.sample_count;
  }
  if (q.sample_count > 0) {
    q.rms_radial_residual_v = std::sqrt(sum_sq / static_cast<double>(q.sample_count));
  }
  q.arc_coverage_deg = coverage.coverage_deg();
  return q;
}

}  // namespace agw::calib
