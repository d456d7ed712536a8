// calib/src/motion_basis.hpp — INTERNAL to agw_calib: the columns of the motion model
// (calib/motion_model.hpp) and its evaluation — the time axis, the trend basis (cubic B-splines
// on knots in time, or Legendre polynomials) and the ripple tones. Fixed-size, no allocation.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "calib/motion_model.hpp"

namespace agw::calib::detail {

/// t → τ = (t − t_mid)/(T/2), τ ∈ [−1, 1] over the record.
struct TimeAxis {
  double t_mid = 0.0;
  double inv_half = 0.0;  ///< 2/T
  [[nodiscard]] double tau(double t) const noexcept { return (t - t_mid) * inv_half; }
};

/// Trend columns: cubic B-splines (M intervals → M + 3 functions; they span the cubics) or
/// Legendre P_0..P_d.
class TrendBasis {
 public:
  static constexpr std::size_t kMaxTerms =
      kMaxSplineIntervals + 3 > kMaxTrendDegree + 1 ? kMaxSplineIntervals + 3 : kMaxTrendDegree + 1;

  void set_polynomial(unsigned degree) noexcept {
    spline_ = false;
    degree_ = std::min(degree, kMaxTrendDegree);
    terms_ = degree_ + 1;
  }
  /// `knots_tau`: M + 1 strictly increasing values from −1 to +1 (1 ≤ M ≤ kMaxSplineIntervals).
  /// The knot vector is extended by three knots at each end, spaced as the end intervals.
  void set_spline(const double* knots_tau, std::size_t intervals) noexcept {
    spline_ = true;
    intervals_ = std::clamp<std::size_t>(intervals, 1, kMaxSplineIntervals);
    for (std::size_t i = 0; i <= intervals_; ++i)
      u_[3 + i] = knots_tau[i];
    const double h0 = u_[4] - u_[3], h1 = u_[3 + intervals_] - u_[2 + intervals_];
    for (std::size_t j = 1; j <= 3; ++j) {
      u_[3 - j] = u_[3] - static_cast<double>(j) * h0;
      u_[3 + intervals_ + j] = u_[3 + intervals_] + static_cast<double>(j) * h1;
    }
    terms_ = intervals_ + 3;
    // The six knot differences Cox–de Boor divides by, per span, as reciprocals.
    for (std::size_t i = 3; i < 3 + intervals_; ++i) {
      double* r = inv_[i - 3].data();
      r[0] = 1.0 / (u_[i + 1] - u_[i]);
      r[1] = 1.0 / (u_[i + 1] - u_[i - 1]);
      r[2] = 1.0 / (u_[i + 2] - u_[i]);
      r[3] = 1.0 / (u_[i + 1] - u_[i - 2]);
      r[4] = 1.0 / (u_[i + 2] - u_[i - 1]);
      r[5] = 1.0 / (u_[i + 3] - u_[i]);
    }
  }

  [[nodiscard]] std::size_t terms() const noexcept { return terms_; }
  [[nodiscard]] bool spline() const noexcept { return spline_; }
  [[nodiscard]] std::size_t intervals() const noexcept { return spline_ ? intervals_ : 0; }

  /// All terms at τ into out[0..terms()).
  void values(double tau, double* out) const noexcept {
    if (!spline_) {
      legendre(tau, out);
      return;
    }
    for (std::size_t k = 0; k < terms_; ++k)
      out[k] = 0.0;
    double n[4];
    const std::size_t first = nonzero(tau, n);
    for (std::size_t r = 0; r < 4; ++r)
      out[first + r] = n[r];
  }

  /// Σ coef[k]·term_k(τ) (only the four non-zero B-splines are evaluated).
  [[nodiscard]] double dot(double tau, const double* coef) const noexcept {
    if (!spline_) {
      std::array<double, kMaxTrendDegree + 1> p{};
      legendre(tau, p.data());
      double v = 0.0;
      for (std::size_t k = 0; k < terms_; ++k)
        v += coef[k] * p[k];
      return v;
    }
    double n[4];
    const std::size_t first = nonzero(tau, n);
    return coef[first] * n[0] + coef[first + 1] * n[1] + coef[first + 2] * n[2] +
           coef[first + 3] * n[3];
  }

 private:
  /// The four B-splines that are non-zero at τ: B_first .. B_first+3 into n.
  std::size_t nonzero(double tau, double* n) const noexcept {
    // Knot span i with u_[i] ≤ τ < u_[i+1], 3 ≤ i ≤ 2 + M (τ = +1 belongs to the last span).
    const double* first = u_.data() + 4;
    const double* last = u_.data() + 3 + intervals_;
    const std::size_t i = 3 + static_cast<std::size_t>(std::upper_bound(first, last, tau) - first);
    // Cox–de Boor (The NURBS Book, A2.2), degree 3: n[r] = B_{i−3+r}, divisions precomputed.
    const double* r = inv_[i - 3].data();
    const double l1 = tau - u_[i], l2 = tau - u_[i - 1], l3 = tau - u_[i - 2];
    const double r1 = u_[i + 1] - tau, r2 = u_[i + 2] - tau, r3 = u_[i + 3] - tau;
    // degree 1
    const double a0 = r1 * r[0], a1 = l1 * r[0];
    // degree 2
    const double t0 = a0 * r[1], t1 = a1 * r[2];
    const double b0 = r1 * t0, b1 = l2 * t0 + r2 * t1, b2 = l1 * t1;
    // degree 3
    const double s0 = b0 * r[3], s1 = b1 * r[4], s2 = b2 * r[5];
    n[0] = r1 * s0;
    n[1] = l3 * s0 + r2 * s1;
    n[2] = l2 * s1 + r3 * s2;
    n[3] = l1 * s2;
    return i - 3;
  }

  void legendre(double tau, double* out) const noexcept {
    out[0] = 1.0;
    if (degree_ >= 1) out[1] = tau;
    for (unsigned n = 1; n < degree_; ++n)
      out[n + 1] = ((2.0 * n + 1.0) * tau * out[n] - n * out[n - 1]) / (n + 1.0);
  }

  bool spline_ = false;
  unsigned degree_ = 1;
  std::size_t intervals_ = 1;
  std::size_t terms_ = 2;
  std::array<double, kMaxSplineIntervals + 7> u_{};
  std::array<std::array<double, 6>, kMaxSplineIntervals> inv_{};
};

/// Columns per tone: cos, sin (and τ·cos, τ·sin when the amplitude may change).
inline constexpr std::size_t kMaxColumnsPerTone = 4;

struct ToneSet {
  std::size_t count = 0;
  std::size_t columns_per_tone = 4;
  std::array<double, kMaxRippleTones> omega_rad_s{};

  /// The tone columns at time t into out[0..count·columns_per_tone).
  void values(double t, double tau, const TimeAxis& axis, double* out) const noexcept {
    for (std::size_t j = 0; j < count; ++j) {
      const double ph = omega_rad_s[j] * (t - axis.t_mid);
      const double c = std::cos(ph), s = std::sin(ph);
      double* o = out + j * columns_per_tone;
      o[0] = c;
      o[1] = s;
      if (columns_per_tone == 4) {
        o[2] = tau * c;
        o[3] = tau * s;
      }
    }
  }
};

/// e^{ix} = (cos x, sin x) for a phasor step: Taylor series for |x| < 0.1 (error < 1e-17),
/// else sincos.
inline void unit_rotation(double x, double& c, double& s) noexcept {
  if (std::fabs(x) < 0.1) {
    const double x2 = x * x;
    c = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0)));
    s = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
  } else {
    c = std::cos(x);
    s = std::sin(x);
  }
}

/// cos, sin of ω_j·(t − t_mid) for times visited in increasing order: each step rotates by
/// e^{iω·Δt} (Taylor series for small ω·Δt, else sincos), re-anchored exactly every 256 steps,
/// so a pass over a record costs a few multiplications per tone and sample instead of a
/// sincos (error ≤ 1e-12 rad).
class TonePhasors {
 public:
  TonePhasors(const ToneSet& set, const TimeAxis& axis) noexcept : set_(set), axis_(axis) {}
  void at(double t) noexcept {
    if (since_ >= 256 || !(t >= last_)) {
      for (std::size_t j = 0; j < set_.count; ++j) {
        const double ph = set_.omega_rad_s[j] * (t - axis_.t_mid);
        c_[j] = std::cos(ph);
        s_[j] = std::sin(ph);
      }
      since_ = 0;
    } else {
      const double dt = t - last_;
      for (std::size_t j = 0; j < set_.count; ++j) {
        double sc, ss;
        unit_rotation(set_.omega_rad_s[j] * dt, sc, ss);
        const double c = c_[j] * sc - s_[j] * ss;
        s_[j] = s_[j] * sc + c_[j] * ss;
        c_[j] = c;
      }
      ++since_;
    }
    last_ = t;
  }
  [[nodiscard]] double c(std::size_t j) const noexcept { return c_[j]; }
  [[nodiscard]] double s(std::size_t j) const noexcept { return s_[j]; }
  /// The tone columns (as ToneSet::values) at the time of the last at().
  void values(double tau, double* out) const noexcept {
    for (std::size_t j = 0; j < set_.count; ++j) {
      double* o = out + j * set_.columns_per_tone;
      o[0] = c_[j];
      o[1] = s_[j];
      if (set_.columns_per_tone == 4) {
        o[2] = tau * c_[j];
        o[3] = tau * s_[j];
      }
    }
  }

 private:
  const ToneSet& set_;
  const TimeAxis& axis_;
  std::array<double, kMaxRippleTones> c_{}, s_{};
  double last_ = -INFINITY;
  int since_ = 256;
};

/// The fitted motion: trend coefficients and tones, evaluated at any time of the record.
struct MotionSolution {
  TimeAxis axis{};
  TrendBasis trend{};
  std::array<double, TrendBasis::kMaxTerms> trend_coef{};
  ToneSet tones{};
  std::array<double, kMaxRippleTones * kMaxColumnsPerTone> tone_coef{};
  double offset_deg = 0.0;  ///< added to the model (the conditioning shift of θm)

  [[nodiscard]] double tones_deg(double t, double tau) const noexcept {
    std::array<double, kMaxRippleTones * kMaxColumnsPerTone> v{};
    tones.values(t, tau, axis, v.data());
    double m = 0.0;
    for (std::size_t k = 0; k < tones.count * tones.columns_per_tone; ++k)
      m += tone_coef[k] * v[k];
    return m;
  }
  [[nodiscard]] double trend_deg(double tau) const noexcept {
    return offset_deg + trend.dot(tau, trend_coef.data());
  }
  /// Position at the time of the phasors' last at() (a pass in time order).
  [[nodiscard]] double position_deg(double t, const TonePhasors& ph) const noexcept {
    const double tau = axis.tau(t);
    double m = trend_deg(tau);
    for (std::size_t j = 0; j < tones.count; ++j) {
      const double* k = tone_coef.data() + j * tones.columns_per_tone;
      const double ca = tones.columns_per_tone == 4 ? k[0] + k[2] * tau : k[0];
      const double sb = tones.columns_per_tone == 4 ? k[1] + k[3] * tau : k[1];
      m += ca * ph.c(j) + sb * ph.s(j);
    }
    return m;
  }
  [[nodiscard]] double position_deg(double t) const noexcept {
    const double tau = axis.tau(t);
    return trend_deg(tau) + tones_deg(t, tau);
  }
  /// d/dt by a central difference (the model is smooth; step 1e-6 of the record).
  [[nodiscard]] double speed_dps(double t) const noexcept {
    const double h = 1e-6 / axis.inv_half;
    return (position_deg(t + h) - position_deg(t - h)) / (2.0 * h);
  }
  [[nodiscard]] double trend_speed_dps(double t) const noexcept {
    const double h = 1e-6 / axis.inv_half;
    return (trend_deg(axis.tau(t + h)) - trend_deg(axis.tau(t - h))) / (2.0 * h);
  }
};

}  // namespace agw::calib::detail
