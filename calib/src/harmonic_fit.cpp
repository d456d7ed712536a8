#include "calib/harmonic_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

#include "calib/angle_wrap.hpp"
#include "calib/src/angle_coverage.hpp"
#include "calib/src/mechanical_stream.hpp"

namespace agw::calib {
namespace {

constexpr double kDegToRad = 0.017453292519943295;
constexpr int kMaxUnknowns = 1 + 2 * static_cast<int>(kMaxHarmonics);

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  return s;
}

bool parse_order(std::string_view s, unsigned& out) noexcept {
  s = trim(s);
  if (s.empty()) return false;
  const auto* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return r.ec == std::errc{} && r.ptr == end && out >= 1 && out <= kMaxHarmonicOrder;
}

}  // namespace

std::expected<HarmonicOrders, FitError> HarmonicOrders::parse(std::string_view list) noexcept {
  std::uint64_t mask = 0;
  list = trim(list);
  if (list.empty()) return std::unexpected(FitError::kInvalidOrders);
  while (true) {
    const std::size_t comma = list.find(',');
    const std::string_view item = trim(list.substr(0, comma));
    const std::size_t dash = item.find('-');
    unsigned a = 0, b = 0;
    if (dash == std::string_view::npos) {
      if (!parse_order(item, a)) return std::unexpected(FitError::kInvalidOrders);
      b = a;
    } else if (!parse_order(item.substr(0, dash), a) || !parse_order(item.substr(dash + 1), b) ||
               b < a) {
      return std::unexpected(FitError::kInvalidOrders);
    }
    mask |= range(a, b).mask();
    if (comma == std::string_view::npos) break;
    list.remove_prefix(comma + 1);
  }
  const HarmonicOrders o = from_mask(mask);
  if (o.count() == 0 || o.count() > kMaxHarmonics) return std::unexpected(FitError::kInvalidOrders);
  return o;
}

double harmonic_error_deg(const HarmonicCorrection& h, double theta_deg) noexcept {
  double e = 0.0;
  const std::size_t n = std::min<std::size_t>(h.count, kMaxHarmonics);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = h.order[i] * theta_deg * kDegToRad;
    e += h.cos_coef[i] * std::cos(a) + h.sin_coef[i] * std::sin(a);
  }
  return e;
}

namespace detail {

void harmonic_powers(double c1, double s1, unsigned max_order,
                     std::array<double, kMaxHarmonicOrder + 1>& ck,
                     std::array<double, kMaxHarmonicOrder + 1>& sk) noexcept {
  ck[1] = c1;
  sk[1] = s1;
  if (max_order <= 8) {  // the default orders, straight-line
    ck[2] = c1 * c1 - s1 * s1, sk[2] = 2.0 * c1 * s1;
    ck[3] = ck[2] * c1 - sk[2] * s1, sk[3] = sk[2] * c1 + ck[2] * s1;
    ck[4] = ck[2] * ck[2] - sk[2] * sk[2], sk[4] = 2.0 * ck[2] * sk[2];
    ck[5] = ck[4] * c1 - sk[4] * s1, sk[5] = sk[4] * c1 + ck[4] * s1;
    ck[6] = ck[4] * ck[2] - sk[4] * sk[2], sk[6] = sk[4] * ck[2] + ck[4] * sk[2];
    ck[7] = ck[4] * ck[3] - sk[4] * sk[3], sk[7] = sk[4] * ck[3] + ck[4] * sk[3];
    ck[8] = ck[4] * ck[4] - sk[4] * sk[4], sk[8] = 2.0 * ck[4] * sk[4];
    return;
  }
  for (unsigned k = 2; k <= max_order; ++k) {
    const unsigned a = k >> 1, b = k - a;
    ck[k] = ck[a] * ck[b] - sk[a] * sk[b];
    sk[k] = sk[a] * ck[b] + ck[a] * sk[b];
  }
}

std::expected<void, FitError> check_mechanical_input(std::span<const Sample> samples,
                                                     const ElectricalParams& electrical,
                                                     const AngleReference& reference,
                                                     std::size_t min_samples) noexcept {
  if (!is_valid(electrical)) return std::unexpected(FitError::kInvalidParameters);
  if (samples.size() < std::max<std::size_t>(min_samples, 8)) {
    return std::unexpected(FitError::kTooFewSamples);
  }
  if (!reference.is_constant_speed() && reference.reference_deg.size() != samples.size()) {
    return std::unexpected(FitError::kReferenceMismatch);
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    if (!std::isfinite(s.t_s) || !std::isfinite(s.sin_diff()) || !std::isfinite(s.cos_diff())) {
      return std::unexpected(FitError::kNonFiniteInput);
    }
    if (!reference.is_constant_speed() && !std::isfinite(reference.reference_deg[i])) {
      return std::unexpected(FitError::kNonFiniteInput);
    }
    if (reference.is_constant_speed() && i > 0 && !(s.t_s > samples[i - 1].t_s)) {
      return std::unexpected(FitError::kTimeNotIncreasing);
    }
  }
  return {};
}

std::expected<HarmonicSolution, FitError> solve_harmonics(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const AngleReference& reference, const HarmonicFitOptions& options) noexcept {
  const HarmonicOrders orders = options.orders;
  if (orders.count() == 0 || orders.count() > kMaxHarmonics) {
    return std::unexpected(FitError::kInvalidOrders);
  }
  if (auto ok = check_mechanical_input(samples, electrical, reference, options.min_samples); !ok) {
    return std::unexpected(ok.error());
  }
  if (reference.is_constant_speed()) return solve_self_calibration(samples, electrical, options);

  // Unknowns: [θ0, c_k, s_k ...].
  std::array<unsigned, kMaxHarmonics> order_list{};
  unsigned nh = 0, max_order = 0;
  for (unsigned k = 1; k <= kMaxHarmonicOrder; ++k) {
    if (orders.contains(k)) {
      order_list[nh++] = k;
      max_order = k;
    }
  }
  constexpr int lin = 1;
  const int nu = lin + 2 * static_cast<int>(nh);

  // Normal equations in fixed storage (no allocation). Design-matrix rows are collected in
  // blocks of kBatch and added with a symmetric rank-k update (Eigen's SYRK kernel), which is
  // several times faster than a rank-1 update per sample.
  constexpr int kBatch = 64;
  Eigen::Matrix<double, kMaxUnknowns, kMaxUnknowns> ata;
  Eigen::Matrix<double, kMaxUnknowns, 1> atb;
  Eigen::Matrix<double, kMaxUnknowns, kBatch> block;
  Eigen::Matrix<double, kBatch, 1> yb;
  ata.setZero();
  atb.setZero();
  block.setZero();
  int filled = 0;
  auto flush = [&]() noexcept {
    if (filled == 0) return;
    const auto r = block.topLeftCorner(nu, filled);
    ata.topLeftCorner(nu, nu).selfadjointView<Eigen::Lower>().rankUpdate(r);
    atb.head(nu).noalias() += r * yb.head(filled);
    filled = 0;
  };
  std::array<double, kMaxHarmonicOrder + 1> ck{}, sk{};
  AngleCoverage coverage;
  double theta_min = INFINITY, theta_max = -INFINITY, y_min = INFINITY, y_max = -INFINITY;
  double y_first = 0.0;

  walk_record(samples, electrical, reference,
              [&](std::size_t i, double, double theta, double y, double ct, double st) noexcept {
                if (i == 0) y_first = y;
                y -= y_first;  // conditioning: the constant goes into θ0
                theta_min = std::min(theta_min, theta);
                theta_max = std::max(theta_max, theta);
                y_min = std::min(y_min, y);
                y_max = std::max(y_max, y);
                coverage.add(theta);
                harmonic_powers(ct, st, max_order, ck, sk);
                double* col = &block(0, filled);
                col[0] = 1.0;
                for (unsigned h = 0; h < nh; ++h) {
                  col[lin + 2 * static_cast<int>(h)] = ck[order_list[h]];
                  col[lin + 2 * static_cast<int>(h) + 1] = sk[order_list[h]];
                }
                yb(filled) = y;
                if (++filled == kBatch) flush();
              });
  flush();

  HarmonicSolution sol;
  MechanicalFitQuality& q = sol.result.quality;
  q.sample_count = samples.size();
  q.coverage_deg = coverage.coverage_deg();
  q.turns = (theta_max - theta_min) / 360.0;
  if (q.coverage_deg < options.min_coverage_deg) {
    return std::unexpected(FitError::kInsufficientCoverage);
  }
  // A column reference must follow θm: θm − ref stays within a few degrees of a constant.
  if (y_max - y_min > 90.0) {
    return std::unexpected(FitError::kReferenceMismatch);
  }

  // Jacobi-scaled LDLT on the used block.
  using Dyn = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxUnknowns, kMaxUnknowns>;
  using DynV = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxUnknowns, 1>;
  Dyn n = ata.topLeftCorner(nu, nu).selfadjointView<Eigen::Lower>();
  DynV rhs = atb.head(nu);
  DynV scale(nu);
  for (int a = 0; a < nu; ++a) {
    if (!(n(a, a) > 0.0)) return std::unexpected(FitError::kIllConditioned);
    scale(a) = 1.0 / std::sqrt(n(a, a));
  }
  n = scale.asDiagonal() * n * scale.asDiagonal();
  rhs = scale.asDiagonal() * rhs;
  const Eigen::LDLT<Dyn> ldlt(n);
  if (ldlt.info() != Eigen::Success) return std::unexpected(FitError::kIllConditioned);
  const DynV d = ldlt.vectorD().cwiseAbs();
  if (!(d.minCoeff() > 1e-10 * d.maxCoeff())) return std::unexpected(FitError::kIllConditioned);
  const DynV x = scale.asDiagonal() * ldlt.solve(rhs);
  if (!x.allFinite()) return std::unexpected(FitError::kIllConditioned);

  sol.theta0_deg = x(0) + y_first;

  HarmonicCorrection& hc = sol.result.correction;
  hc.count = static_cast<std::uint8_t>(nh);
  for (unsigned h = 0; h < nh; ++h) {
    hc.order[h] = static_cast<std::uint8_t>(order_list[h]);
    hc.cos_coef[h] = x(lin + 2 * static_cast<int>(h));
    hc.sin_coef[h] = x(lin + 2 * static_cast<int>(h) + 1);
  }
  sol.result.zero_offset_deg = wrap360(sol.theta0_deg);

  // Pass 2: residuals after correction.
  double sum_sq = 0.0, peak = 0.0;
  walk_record(samples, electrical, reference,
              [&](std::size_t, double, double, double y, double ct, double st) noexcept {
                harmonic_powers(ct, st, max_order, ck, sk);
                double e = 0.0;
                for (unsigned h = 0; h < nh; ++h) {
                  e += hc.cos_coef[h] * ck[order_list[h]] + hc.sin_coef[h] * sk[order_list[h]];
                }
                const double r = y - sol.theta0_deg - e;
                sum_sq += r * r;
                peak = std::max(peak, std::fabs(r));
              });
  q.rms_residual_deg = std::sqrt(sum_sq / static_cast<double>(samples.size()));
  q.peak_residual_deg = peak;
  return sol;
}

}  // namespace detail

std::expected<HarmonicFitResult, FitError> HarmonicFit::fit(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const AngleReference& reference) const noexcept {
  auto sol = detail::solve_harmonics(samples, electrical, reference, options_);
  if (!sol) return std::unexpected(sol.error());
  return sol->result;
}

}  // namespace agw::calib
