#include "calib/multipoint_table.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "calib/angle_wrap.hpp"
#include "calib/src/mechanical_stream.hpp"

namespace agw::calib {
namespace {

double effective_spacing(const MultipointTableOptions& o) noexcept {
  return (o.max_spacing_deg > 0.0 && o.max_spacing_deg < kMaxTableSpacingDeg) ? o.max_spacing_deg
                                                                              : kMaxTableSpacingDeg;
}

// Symmetric cyclic tridiagonal solve (diag d, off-diagonal e[i] between i and i+1 mod n),
// Sherman–Morrison on top of the Thomas algorithm. n ≥ 3. Returns false if singular.
bool solve_cyclic(std::size_t n, const std::array<double, kMaxTablePoints>& d,
                  const std::array<double, kMaxTablePoints>& e,
                  const std::array<double, kMaxTablePoints>& rhs,
                  std::array<double, kMaxTablePoints>& x) noexcept {
  // A = T + u·vᵀ with u = (γ, 0…0, e[n−1]), v = (1, 0…0, e[n−1]/γ).
  const double gamma = -d[0];
  std::array<double, kMaxTablePoints> bb{}, cp{}, y{}, z{}, u{};
  for (std::size_t i = 0; i < n; ++i)
    bb[i] = d[i];
  bb[0] = d[0] - gamma;
  bb[n - 1] = d[n - 1] - e[n - 1] * e[n - 1] / gamma;
  u[0] = gamma;
  u[n - 1] = e[n - 1];
  // Thomas for T·y = rhs and T·z = u (sub = super = e).
  double denom = bb[0];
  if (!(std::fabs(denom) > 0.0)) return false;
  cp[0] = e[0] / denom;
  y[0] = rhs[0] / denom;
  z[0] = u[0] / denom;
  for (std::size_t i = 1; i < n; ++i) {
    denom = bb[i] - e[i - 1] * cp[i - 1];
    if (!(std::fabs(denom) > 0.0)) return false;
    cp[i] = i + 1 < n ? e[i] / denom : 0.0;
    y[i] = (rhs[i] - e[i - 1] * y[i - 1]) / denom;
    z[i] = (u[i] - e[i - 1] * z[i - 1]) / denom;
  }
  for (std::size_t i = n - 1; i-- > 0;) {
    y[i] -= cp[i] * y[i + 1];
    z[i] -= cp[i] * z[i + 1];
  }
  const double vy = y[0] + e[n - 1] / gamma * y[n - 1];
  const double vz = z[0] + e[n - 1] / gamma * z[n - 1];
  if (!(std::fabs(1.0 + vz) > 0.0)) return false;
  const double f = vy / (1.0 + vz);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = y[i] - f * z[i];
  return true;
}

}  // namespace

double table_error_deg(const MultipointTable& t, double theta_deg) noexcept {
  const std::size_t n = std::min<std::size_t>(t.count, kMaxTablePoints);
  if (n == 0) return 0.0;
  if (n == 1) return t.error_deg[0];
  const double th = wrap360(theta_deg);
  const double* m = t.measured_deg.data();
  const std::size_t hi = static_cast<std::size_t>(std::upper_bound(m, m + n, th) - m);
  std::size_t i0, i1;
  double x0, x1;
  if (hi == 0 || hi == n) {  // between the last point and the first one, across 360°
    i0 = n - 1;
    i1 = 0;
    x0 = m[n - 1];
    x1 = m[0] + 360.0;
  } else {
    i0 = hi - 1;
    i1 = hi;
    x0 = m[i0];
    x1 = m[i1];
  }
  double x = th;
  if (x < x0) x += 360.0;
  const double span = x1 - x0;
  const double f = span > 0.0 ? (x - x0) / span : 0.0;
  return t.error_deg[i0] + f * (t.error_deg[i1] - t.error_deg[i0]);
}

std::expected<MultipointFitResult, FitError> MultipointTableBuilder::build(
    std::span<const ReferencePoint> points) const noexcept {
  const std::size_t n = points.size();
  if (n < 2) return std::unexpected(FitError::kTooFewPoints);
  if (n > kMaxTablePoints) return std::unexpected(FitError::kTooManyPoints);
  std::array<ReferencePoint, kMaxTablePoints> p{};
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(points[i].measured_deg) || !std::isfinite(points[i].reference_deg)) {
      return std::unexpected(FitError::kNonFiniteInput);
    }
    p[i] = {wrap360(points[i].measured_deg), points[i].reference_deg};
  }
  std::sort(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n),
            [](const ReferencePoint& a, const ReferencePoint& b) {
              return a.measured_deg < b.measured_deg;
            });
  const double limit = effective_spacing(options_);
  double max_gap = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double next = i + 1 < n ? p[i + 1].measured_deg : p[0].measured_deg + 360.0;
    const double gap = next - p[i].measured_deg;
    if (gap < 1e-6) return std::unexpected(FitError::kDuplicatePoint);
    max_gap = std::max(max_gap, gap);
  }
  if (max_gap > limit + 1e-9) return std::unexpected(FitError::kPointSpacing);

  MultipointFitResult out;
  // Errors made continuous around the circle (the reference may have any zero).
  const double e0 = wrap180(p[0].measured_deg - p[0].reference_deg);
  double mean = 0.0;
  std::array<double, kMaxTablePoints> e{};
  for (std::size_t i = 0; i < n; ++i) {
    e[i] = e0 + wrap180(p[i].measured_deg - p[i].reference_deg - e0);
    mean += e[i];
  }
  mean /= static_cast<double>(n);
  out.table.count = static_cast<std::uint16_t>(n);
  for (std::size_t i = 0; i < n; ++i) {
    out.table.measured_deg[i] = p[i].measured_deg;
    out.table.error_deg[i] = e[i] - mean;
  }
  out.zero_offset_deg = wrap360(mean);
  out.quality.point_count = n;
  out.quality.sample_count = n;
  out.quality.coverage_deg = 360.0 - max_gap;
  return out;
}

std::expected<MultipointFitResult, FitError> MultipointTableBuilder::fit(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const AngleReference& reference, std::size_t points) const noexcept {
  if (points < 3) return std::unexpected(FitError::kTooFewPoints);
  if (points > kMaxTablePoints) return std::unexpected(FitError::kTooManyPoints);
  const double w = 360.0 / static_cast<double>(points);
  if (w > effective_spacing(options_) + 1e-9) return std::unexpected(FitError::kPointSpacing);

  // The line (θ0, ω) from a harmonic fit; the table then models everything periodic.
  HarmonicFitOptions hopt;
  hopt.motion = options_.motion;
  auto line = detail::solve_harmonics(samples, electrical, reference, hopt);
  if (!line) return std::unexpected(line.error());

  std::array<double, kMaxTablePoints> diag{}, off{}, rhs{}, x{};
  const double inv_w = 1.0 / w;
  auto weights = [&](double theta, std::size_t& j0, std::size_t& j1, double& f) noexcept {
    const double u = wrap360(theta) * inv_w - 0.5;
    const double fl = std::floor(u);
    f = u - fl;
    const auto j = static_cast<std::ptrdiff_t>(fl);
    const auto np = static_cast<std::ptrdiff_t>(points);
    j0 = static_cast<std::size_t>((j % np + np) % np);
    j1 = (j0 + 1) % points;
  };
  detail::walk_record(samples, electrical, reference,
                      [&](std::size_t, double t, double theta, double y, double, double) noexcept {
                        const double err = y - detail::baseline_deg(*line, t);
                        std::size_t j0 = 0, j1 = 0;
                        double f = 0.0;
                        weights(theta, j0, j1, f);
                        const double g = 1.0 - f;
                        diag[j0] += g * g;
                        diag[j1] += f * f;
                        off[j0] += g * f;  // between j0 and j0 + 1
                        rhs[j0] += g * err;
                        rhs[j1] += f * err;
                      });
  double dmax = 0.0;
  for (std::size_t j = 0; j < points; ++j)
    dmax = std::max(dmax, diag[j]);
  for (std::size_t j = 0; j < points; ++j) {
    if (!(diag[j] > 1e-6 * dmax)) return std::unexpected(FitError::kInsufficientCoverage);
  }
  if (!solve_cyclic(points, diag, off, rhs, x)) return std::unexpected(FitError::kIllConditioned);

  MultipointFitResult out;
  double mean = 0.0;
  for (std::size_t j = 0; j < points; ++j)
    mean += x[j];
  mean /= static_cast<double>(points);
  out.table.count = static_cast<std::uint16_t>(points);
  for (std::size_t j = 0; j < points; ++j) {
    if (!std::isfinite(x[j])) return std::unexpected(FitError::kIllConditioned);
    out.table.measured_deg[j] = (static_cast<double>(j) + 0.5) * w;
    out.table.error_deg[j] = x[j] - mean;
  }
  const double constant = line->theta0_deg + mean;  // removed constant of the model
  out.zero_offset_deg = reference.is_constant_speed() ? 0.0 : wrap360(constant);

  // Residuals after correction.
  double sum_sq = 0.0, peak = 0.0;
  detail::walk_record(samples, electrical, reference,
                      [&](std::size_t, double t, double theta, double y, double, double) noexcept {
                        const double r = y - detail::baseline_deg(*line, t) - mean -
                                         table_error_deg(out.table, theta);
                        sum_sq += r * r;
                        peak = std::max(peak, std::fabs(r));
                      });
  out.quality = line->result.quality;
  out.quality.rms_residual_deg = std::sqrt(sum_sq / static_cast<double>(samples.size()));
  out.quality.peak_residual_deg = peak;
  out.quality.point_count = points;
  return out;
}

}  // namespace agw::calib
