#include "calib/ellipse_fit.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace agw::calib {

std::expected<ElectricalFit, FitError> EllipseFit::fit(
    std::span<const Sample> samples) const noexcept {
  const std::size_t n = samples.size();
  if (n < std::max<std::size_t>(options_.min_samples, 6)) {
    return std::unexpected(FitError::kTooFewSamples);
  }

  // Pass 1: centre and scale for the normalisation (Halíř–Flusser need O(1) data). The
  // variance from raw second moments is exact enough here: |mean| ≲ the RMS radius.
  double sx = 0.0, sy = 0.0, sxx = 0.0, syy = 0.0;
  for (const Sample& s : samples) {
    const double x = s.sin_diff();
    const double y = s.cos_diff();
    sx += x;
    sy += y;
    sxx += x * x;
    syy += y * y;
  }
  if (!std::isfinite(sx + sy + sxx + syy)) return std::unexpected(FitError::kNonFiniteInput);
  const double inv_n = 1.0 / static_cast<double>(n);
  const double mx = sx * inv_n;
  const double my = sy * inv_n;
  const double var = (sxx + syy) * inv_n - mx * mx - my * my;
  const double scale = var > 0.0 ? std::sqrt(var) : 0.0;
  if (!(scale > 1e-6 * (std::fabs(mx) + std::fabs(my)) + 1e-9)) {
    return std::unexpected(FitError::kInsufficientArc);  // the points do not move
  }
  const double inv_scale = 1.0 / scale;

  // Pass 2: the moments up to order 4 give the whole 6×6 scatter matrix of
  // D = [x², xy, y², x, y, 1].
  double x4 = 0, x3y = 0, x2y2 = 0, xy3 = 0, y4 = 0;
  double x3 = 0, x2y = 0, xy2 = 0, y3 = 0;
  double x2 = 0, xy = 0, y2 = 0, x1 = 0, y1 = 0;
  for (const Sample& s : samples) {
    const double x = (s.sin_diff() - mx) * inv_scale;
    const double y = (s.cos_diff() - my) * inv_scale;
    const double xx = x * x, xyv = x * y, yy = y * y;
    x4 += xx * xx;
    x3y += xx * xyv;
    x2y2 += xx * yy;
    xy3 += xyv * yy;
    y4 += yy * yy;
    x3 += xx * x;
    x2y += xx * y;
    xy2 += x * yy;
    y3 += yy * y;
    x2 += xx;
    xy += xyv;
    y2 += yy;
    x1 += x;
    y1 += y;
  }
  const double nn = static_cast<double>(n);
  Eigen::Matrix3d s1, s2, s3;
  s1 << x4, x3y, x2y2, x3y, x2y2, xy3, x2y2, xy3, y4;
  s2 << x3, x2y, x2, x2y, xy2, xy, xy2, y3, y2;
  s3 << x2, xy, x1, xy, y2, y1, x1, y1, nn;

  const Eigen::FullPivLU<Eigen::Matrix3d> s3_lu(s3);
  if (!s3_lu.isInvertible() || s3_lu.rank() < 3) return std::unexpected(FitError::kNotAnEllipse);
  const Eigen::Matrix3d t = -s3_lu.solve(s2.transpose());
  const Eigen::Matrix3d m = s1 + s2 * t;
  Eigen::Matrix3d mc;  // C1⁻¹·M with C1 the ellipse constraint 4ac − b² = 1
  mc.row(0) = 0.5 * m.row(2);
  mc.row(1) = -m.row(1);
  mc.row(2) = 0.5 * m.row(0);
  const Eigen::EigenSolver<Eigen::Matrix3d> es(mc);
  if (es.info() != Eigen::Success) return std::unexpected(FitError::kNotAnEllipse);
  int best = -1;
  double best_cond = 0.0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d v = es.eigenvectors().col(i).real();
    const double cond = 4.0 * v(0) * v(2) - v(1) * v(1);
    if (cond > best_cond) {
      best_cond = cond;
      best = i;
    }
  }
  if (best < 0) return std::unexpected(FitError::kNotAnEllipse);
  const Eigen::Vector3d a1 = es.eigenvectors().col(best).real();
  const Eigen::Vector3d a2 = t * a1;
  const double A = a1(0), B = a1(1), C = a1(2), D = a2(0), E = a2(1), F = a2(2);

  // Conic → model (normalised coordinates).
  const double det = 4.0 * A * C - B * B;
  if (!(det > 0.0)) return std::unexpected(FitError::kNotAnEllipse);
  const double x0 = (B * E - 2.0 * C * D) / det;
  const double y0 = (B * D - 2.0 * A * E) / det;
  const double fc = A * x0 * x0 + B * x0 * y0 + C * y0 * y0 + D * x0 + E * y0 + F;
  if (!(fc != 0.0) || !std::isfinite(fc)) return std::unexpected(FitError::kNotAnEllipse);
  const double ap = -A / fc, bp = -B / fc, cp = -C / fc;
  if (!(ap > 0.0) || !(cp > 0.0)) return std::unexpected(FitError::kNotAnEllipse);
  const double sin_beta = -bp / (2.0 * std::sqrt(ap * cp));
  constexpr double kDegToRad = 0.017453292519943295;
  if (!(std::fabs(sin_beta) < std::sin(std::min(options_.max_beta_deg, 44.9) * kDegToRad))) {
    return std::unexpected(FitError::kNotAnEllipse);
  }
  const double cos2 = 1.0 - sin_beta * sin_beta;

  ElectricalParams p;
  p.offset_sin = mx + scale * x0;
  p.offset_cos = my + scale * y0;
  p.amplitude_sin = scale / std::sqrt(ap * cos2);
  p.amplitude_cos = scale / std::sqrt(cp * cos2);
  p.beta_rad = std::asin(sin_beta);
  if (!is_valid(p)) return std::unexpected(FitError::kNotAnEllipse);

  // Pass 3: quality figures.
  ElectricalFit out{p, assess_electrical(samples, p)};
  const double mean_amp = 0.5 * (p.amplitude_sin + p.amplitude_cos);
  if (!(out.quality.rms_radial_residual_v <= options_.max_relative_residual * mean_amp)) {
    return std::unexpected(FitError::kNotAnEllipse);
  }
  if (out.quality.arc_coverage_deg < options_.min_arc_deg) {
    return std::unexpected(FitError::kInsufficientArc);
  }
  return out;
}

}  // namespace agw::calib
