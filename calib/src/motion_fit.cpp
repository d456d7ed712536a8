// calib/src/motion_fit.cpp — self-calibration with the motion model (calib/motion_model.hpp):
// assess_motion() and detail::solve_self_calibration() (the constant-speed reference of
// HarmonicFit). The passes over the record (each one walk of the run-time angle chain):
//   scan      — measured angle per time bin: revolutions, stops, reversals, knot times;
//   static    — normal equations of trend + harmonics (symmetric rank-k updates);
//   residual  — residual per time bin (tone search, unexplained figures) and per 1° of θm;
//   tones     — only the rows of the tone columns (the static block is kept), per round;
// so the cost stays a few passes whatever the number of tone refinements.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <numbers>

#include "calib/fast_math.hpp"
#include "calib/motion_model.hpp"
#include "calib/src/angle_coverage.hpp"
#include "calib/src/mechanical_stream.hpp"
#include "calib/src/motion_basis.hpp"
#include "calib/src/ripple_search.hpp"

namespace agw::calib {
namespace detail {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr int kMaxTrend = static_cast<int>(TrendBasis::kMaxTerms);
constexpr int kMaxHarm = 2 * static_cast<int>(kMaxHarmonics);
constexpr int kMaxTone = static_cast<int>(kMaxRippleTones * kMaxColumnsPerTone);
constexpr int kMaxCols = kMaxTrend + kMaxHarm + kMaxTone;
constexpr int kBatch = 64;

using Matrix = Eigen::Matrix<double, kMaxCols, kMaxCols>;
using Vector = Eigen::Matrix<double, kMaxCols, 1>;
using Dyn = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCols, kMaxCols>;
using DynV = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCols, 1>;

/// The 1° bin of an angle (no fmod: this runs per sample).
inline std::size_t degree_bin(double deg) noexcept {
  const double w = deg - 360.0 * fast_floor(deg * (1.0 / 360.0));
  return std::min<std::size_t>(359, static_cast<std::size_t>(std::max(w, 0.0)));
}

/// The record averaged over kScanBins equal time bins (measured angle and time).
struct Scan {
  MotionScan figures{};
  double t0 = 0.0, t1 = 0.0;
  double theta_first = 0.0, theta_last = 0.0;
  std::array<double, kScanBins> theta{}, t{};
  std::array<std::uint32_t, kScanBins> n{};
};

Scan scan_record(std::span<const Sample> samples, const ElectricalParams& electrical) noexcept {
  Scan sc;
  sc.t0 = samples.front().t_s;
  sc.t1 = samples.back().t_s;
  const double span = sc.t1 - sc.t0;
  const double inv = span > 0.0 ? static_cast<double>(kScanBins) / span : 0.0;
  AngleCoverage coverage;
  double lo = INFINITY, hi = -INFINITY;
  walk_record(samples, electrical, AngleReference::constant_speed(),
              [&](std::size_t i, double t, double theta, double, double, double) noexcept {
                if (i == 0) sc.theta_first = theta;
                sc.theta_last = theta;
                lo = std::min(lo, theta);
                hi = std::max(hi, theta);
                coverage.add(theta);
                const auto b = std::min<std::size_t>(
                    kScanBins - 1, static_cast<std::size_t>(std::max(0.0, (t - sc.t0) * inv)));
                sc.theta[b] += theta;
                sc.t[b] += t;
                ++sc.n[b];
              });
  MotionScan& f = sc.figures;
  f.sample_count = samples.size();
  f.duration_s = span;
  f.revolutions = std::fabs(sc.theta_last - sc.theta_first) / 360.0;
  f.range_revolutions = (hi - lo) / 360.0;
  f.mean_speed_dps = span > 0.0 ? (sc.theta_last - sc.theta_first) / span : 0.0;
  f.coverage_deg = coverage.coverage_deg();
  const double dir = f.mean_speed_dps < 0.0 ? -1.0 : 1.0;
  bool first = true, have_speed = false;
  std::size_t prev = 0;
  for (std::size_t b = 0; b < kScanBins; ++b) {
    if (sc.n[b] == 0) continue;
    sc.theta[b] /= sc.n[b];
    sc.t[b] /= sc.n[b];
    if (!first && sc.t[b] > sc.t[prev]) {
      const double v = dir * (sc.theta[b] - sc.theta[prev]) / (sc.t[b] - sc.t[prev]);
      if (!have_speed || v < f.min_speed_dps) {
        f.min_speed_dps = v;
        f.min_speed_at_s = 0.5 * (sc.t[b] + sc.t[prev]);
      }
      if (!have_speed || v > f.max_speed_dps) f.max_speed_dps = v;
      have_speed = true;
    }
    first = false;
    prev = b;
  }
  f.min_speed_dps *= dir;
  f.max_speed_dps *= dir;
  return sc;
}

/// Normal equations in fixed storage. Static columns [0, ns) by symmetric rank-k updates of
/// 64-row batches; tone columns [ns, nu) as full rows against every column (the static block
/// stays as it is, so a new set of frequencies costs only these rows).
class Normal {
 public:
  void reset_all() noexcept {
    ata_.setZero();
    atb_.setZero();
    block_.setZero();
    filled_ = 0;
  }
  void reset_tones(int ns, int nu) noexcept {
    ata_.block(ns, 0, nu - ns, nu).setZero();
    atb_.segment(ns, nu - ns).setZero();
    filled_ = 0;
  }
  double* column() noexcept { return &block_(0, filled_); }
  /// Row complete with target y; `tones_only` selects which block is accumulated.
  void push(double y, int ns, int nu, bool tones_only) noexcept {
    yb_(filled_) = y;
    if (++filled_ == kBatch) flush(ns, nu, tones_only);
  }
  void flush(int ns, int nu, bool tones_only) noexcept {
    if (filled_ == 0) return;
    if (tones_only) {
      const auto all = block_.topLeftCorner(nu, filled_);
      const auto tones = block_.block(ns, 0, nu - ns, filled_);
      ata_.block(ns, 0, nu - ns, nu).noalias() += tones * all.transpose();
      atb_.segment(ns, nu - ns).noalias() += tones * yb_.head(filled_);
    } else {
      const auto r = block_.topLeftCorner(ns, filled_);
      ata_.topLeftCorner(ns, ns).selfadjointView<Eigen::Lower>().rankUpdate(r);
      atb_.head(ns).noalias() += r * yb_.head(filled_);
    }
    filled_ = 0;
  }
  /// Jacobi-scaled Cholesky (no pivoting, so that L(j,j)² is column j's independence 1 − R²
  /// from the columns before it). False when not positive definite.
  bool solve(int nu, DynV& x, DynV& independence) const noexcept {
    Dyn n(nu, nu);
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j <= i; ++j)
        n(i, j) = n(j, i) = ata_(i, j);
    DynV scale(nu);
    for (int a = 0; a < nu; ++a) {
      if (!(n(a, a) > 0.0)) return false;
      scale(a) = 1.0 / std::sqrt(n(a, a));
    }
    n = scale.asDiagonal() * n * scale.asDiagonal();
    const Eigen::LLT<Dyn> llt(n);
    if (llt.info() != Eigen::Success) return false;
    independence.resize(nu);
    const Dyn& l = llt.matrixLLT();
    for (int j = 0; j < nu; ++j)
      independence(j) = l(j, j) * l(j, j);
    if (!(independence.minCoeff() > 1e-10)) return false;
    DynV rhs = scale.asDiagonal() * atb_.head(nu);
    x = scale.asDiagonal() * llt.solve(rhs);
    return x.allFinite();
  }

 private:
  Matrix ata_;
  Vector atb_;
  Eigen::Matrix<double, kMaxCols, kBatch> block_;
  Eigen::Matrix<double, kBatch, 1> yb_;
  int filled_ = 0;
};

/// What one residual pass measures.
/// First and last measured angle in each time bin of a BinnedResidual (the motion is
/// monotonic, so a bin covers the angles in between).
class ThetaSpan {
 public:
  void reset(double t0, double t1) noexcept {
    t0_ = t0;
    inv_dt_ = t1 > t0 ? static_cast<double>(BinnedResidual::kBins) / (t1 - t0) : 0.0;
    seen_.fill(false);
  }
  void add(double t, double theta) noexcept {
    const double x = (t - t0_) * inv_dt_;
    auto b = static_cast<std::size_t>(x < 0.0 ? 0.0 : x);
    if (b >= BinnedResidual::kBins) b = BinnedResidual::kBins - 1;
    if (!seen_[b]) first_[b] = theta;
    seen_[b] = true;
    last_[b] = theta;
  }
  [[nodiscard]] double first(std::size_t b) const noexcept { return first_[b]; }
  [[nodiscard]] double last(std::size_t b) const noexcept { return last_[b]; }

 private:
  double t0_ = 0.0, inv_dt_ = 0.0;
  std::array<double, BinnedResidual::kBins> first_{}, last_{};
  std::array<bool, BinnedResidual::kBins> seen_{};
};

struct Residual {
  double sum_sq = 0.0, peak = 0.0, diff_sq = 0.0;
  std::size_t n = 0;
  BinnedResidual binned{};
  ThetaSpan theta_span{};
  std::array<double, 360> theta_sum{};
  std::array<std::uint32_t, 360> theta_n{};
};

struct Columns {
  std::size_t nt = 0;  ///< trend
  std::size_t nh = 0;  ///< harmonic orders
  std::array<unsigned, kMaxHarmonics> order{};
  unsigned max_order = 0;
  [[nodiscard]] int ns() const noexcept { return static_cast<int>(nt + 2 * nh); }
};

}  // namespace

std::expected<HarmonicSolution, FitError> solve_self_calibration(
    std::span<const Sample> samples, const ElectricalParams& electrical,
    const HarmonicFitOptions& options) noexcept {
  const MotionModelOptions& mo = options.motion;
  if (mo.max_tones > kMaxRippleTones || mo.trend_degree < 1 || mo.trend_degree > kMaxTrendDegree ||
      !(mo.spline_knot_revolutions == 0.0 || mo.spline_knot_revolutions >= 1.0) ||
      !std::isfinite(mo.spline_knot_revolutions)) {
    return std::unexpected(FitError::kInvalidOptions);
  }
  // The model always holds orders 1–8 besides the requested ones (up to kMaxHarmonics in
  // all): sensor error of an order not requested must not pass for motion. Only the
  // requested orders go into the correction.
  Columns cols;
  std::array<bool, kMaxHarmonics> requested{};
  std::uint64_t model_mask = options.orders.mask();
  for (unsigned k = 1;
       k <= 8 && static_cast<std::size_t>(std::popcount(model_mask)) < kMaxHarmonics; ++k)
    model_mask |= std::uint64_t{1} << (k - 1);
  const HarmonicOrders model_orders = HarmonicOrders::from_mask(model_mask);
  for (unsigned k = 1; k <= kMaxHarmonicOrder; ++k) {
    if (model_orders.contains(k)) {
      requested[cols.nh] = options.orders.contains(k);
      cols.order[cols.nh++] = k;
      cols.max_order = k;
    }
  }

  // ---- scan: what kind of run is this? --------------------------------------------------
  const Scan sc = scan_record(samples, electrical);
  const MotionScan& sf = sc.figures;
  HarmonicSolution sol;
  sol.self_calibration = true;
  MechanicalFitQuality& q = sol.result.quality;
  MotionFitQuality& mq = q.motion;
  q.sample_count = samples.size();
  q.coverage_deg = sf.coverage_deg;
  q.turns = sf.range_revolutions;
  mq.modelled = true;
  mq.duration_s = sf.duration_s;
  mq.revolutions = sf.revolutions;
  if (sf.revolutions < 0.01) return std::unexpected(FitError::kNoMotion);
  if (sf.coverage_deg < options.min_coverage_deg) {
    return std::unexpected(FitError::kInsufficientCoverage);
  }
  const double mean_abs = std::fabs(sf.mean_speed_dps);
  if (sf.range_revolutions > sf.revolutions + 0.05 ||
      sf.min_speed_dps * (sf.mean_speed_dps < 0 ? -1.0 : 1.0) < -kReversalFraction * mean_abs) {
    return std::unexpected(FitError::kDirectionReversal);
  }
  if (sf.revolutions < std::max(options.min_turns, mo.min_revolutions)) {
    return std::unexpected(FitError::kTooFewRevolutions);
  }
  if (std::fabs(sf.min_speed_dps) < mo.min_speed_fraction * mean_abs) {
    return std::unexpected(FitError::kShaftStopped);
  }

  // ---- the model's columns ----------------------------------------------------------------
  MotionSolution& m = sol.motion;
  m.axis.t_mid = 0.5 * (sc.t0 + sc.t1);
  m.axis.inv_half = 2.0 / (sc.t1 - sc.t0);
  if (mo.spline_knot_revolutions > 0.0) {
    const auto intervals = static_cast<std::size_t>(
        std::clamp(std::floor(sf.revolutions / mo.spline_knot_revolutions + 1e-9), 1.0,
                   static_cast<double>(kMaxSplineIntervals)));
    // Knots at equal steps of the measured angle (each interval the same number of
    // revolutions whatever the speed), their times interpolated between the scan bins.
    std::array<double, kMaxSplineIntervals + 1> knots{};
    knots[0] = -1.0;
    knots[intervals] = 1.0;
    std::size_t b = 0;
    std::size_t prev = kScanBins;
    for (std::size_t j = 1; j < intervals; ++j) {
      const double target = sc.theta_first + (sc.theta_last - sc.theta_first) *
                                                 static_cast<double>(j) /
                                                 static_cast<double>(intervals);
      const double dir = sc.theta_last > sc.theta_first ? 1.0 : -1.0;
      for (; b < kScanBins; ++b) {
        if (sc.n[b] == 0) continue;
        if (dir * (sc.theta[b] - target) >= 0.0) break;
        prev = b;
      }
      double tk = b < kScanBins ? sc.t[b] : sc.t1;
      if (b < kScanBins && prev < kScanBins && sc.theta[b] != sc.theta[prev]) {
        const double f = (target - sc.theta[prev]) / (sc.theta[b] - sc.theta[prev]);
        tk = sc.t[prev] + f * (sc.t[b] - sc.t[prev]);
      }
      knots[j] = std::clamp(m.axis.tau(tk), knots[j - 1] + 1e-6, 1.0 - 1e-6);
    }
    m.trend.set_spline(knots.data(), intervals);
  } else {
    m.trend.set_polynomial(mo.trend_degree);
  }
  cols.nt = m.trend.terms();
  const int ns = cols.ns();
  const std::size_t cpt = mo.tone_amplitude_trend ? 4 : 2;
  m.tones.columns_per_tone = cpt;
  if (samples.size() < 4 * static_cast<std::size_t>(ns + static_cast<int>(mo.max_tones * cpt))) {
    return std::unexpected(FitError::kTooFewSamples);
  }

  std::array<double, kMaxHarmonicOrder + 1> ck{}, sk{};
  double y_first = 0.0;
  auto fill = [&](double* col, double t, double ct, double st, TonePhasors& ph) noexcept {
    const double tau = m.axis.tau(t);
    m.trend.values(tau, col);
    harmonic_powers(ct, st, cols.max_order, ck, sk);
    double* h = col + cols.nt;
    for (std::size_t i = 0; i < cols.nh; ++i) {
      h[2 * i] = ck[cols.order[i]];
      h[2 * i + 1] = sk[cols.order[i]];
    }
    ph.at(t);
    ph.values(tau, col + ns);
  };

  // The search for tones runs on every `stride`-th sample (≥ 4096 of them, the angle moving
  // ≤ 20° and the time ≤ 4 ms between them); the final fit on all. So the static normal
  // equations are accumulated twice in the one pass: all rows, and the visited rows.
  const double mean_dt = sf.duration_s / static_cast<double>(samples.size() - 1);
  const double max_step = std::max(std::fabs(sf.max_speed_dps), mean_abs) * mean_dt;
  const auto stride = static_cast<std::size_t>(
      std::clamp(std::min({20.0 / std::max(max_step, 1e-9), 4e-3 / std::max(mean_dt, 1e-12),
                           static_cast<double>(samples.size()) / 4096.0}),
                 1.0, 8.0));
  Normal normal, coarse;
  normal.reset_all();
  coarse.reset_all();
  const AngleReference cs = AngleReference::constant_speed();
  TonePhasors none(m.tones, m.axis);  // no tones yet
  walk_record(samples, electrical, cs,
              [&](std::size_t i, double t, double, double y, double ct, double st) noexcept {
                if (i == 0) y_first = y;
                double* col = normal.column();
                fill(col, t, ct, st, none);
                if (i % stride == 0) {
                  std::copy(col, col + ns, coarse.column());
                  coarse.push(y - y_first, ns, ns, false);
                }
                normal.push(y - y_first, ns, ns, false);
              });
  normal.flush(ns, ns, false);
  coarse.flush(ns, ns, false);
  m.offset_deg = y_first;

  HarmonicCorrection& hc = sol.result.correction;  // the requested orders
  HarmonicCorrection all;                          // every order of the model
  DynV x, independence;
  auto take = [&](int nu) noexcept {
    for (std::size_t k = 0; k < cols.nt; ++k)
      m.trend_coef[k] = x(static_cast<int>(k));
    all.count = static_cast<std::uint8_t>(cols.nh);
    hc.count = 0;
    for (std::size_t i = 0; i < cols.nh; ++i) {
      all.order[i] = static_cast<std::uint8_t>(cols.order[i]);
      all.cos_coef[i] = x(static_cast<int>(cols.nt + 2 * i));
      all.sin_coef[i] = x(static_cast<int>(cols.nt + 2 * i + 1));
      if (!requested[i]) continue;
      hc.order[hc.count] = all.order[i];
      hc.cos_coef[hc.count] = all.cos_coef[i];
      hc.sin_coef[hc.count] = all.sin_coef[i];
      ++hc.count;
    }
    for (int k = ns; k < nu; ++k)
      m.tone_coef[static_cast<std::size_t>(k - ns)] = x(k);
  };
  if (!normal.solve(ns, x, independence)) return std::unexpected(FitError::kIllConditioned);
  mq.min_harmonic_independence = 1.0;
  for (std::size_t i = 0; i < cols.nh; ++i) {
    if (!requested[i]) continue;
    for (int c = 0; c < 2; ++c) {
      mq.min_harmonic_independence = std::min(mq.min_harmonic_independence,
                                              independence(static_cast<int>(cols.nt + 2 * i) + c));
    }
  }
  if (mq.min_harmonic_independence < mo.min_harmonic_independence) {
    return std::unexpected(FitError::kTooFewRevolutions);  // the trend could take the error
  }
  m.tones.count = 0;
  take(ns);

  // ---- residual pass ----------------------------------------------------------------------
  Residual res;
  std::size_t pass_stride = stride;  // the search rounds; 1 for the final fit
  auto residual_pass = [&]() noexcept {
    res.sum_sq = res.peak = res.diff_sq = 0.0;
    res.n = 0;
    res.binned.reset(sc.t0, sc.t1, m.axis.t_mid);
    res.theta_span.reset(sc.t0, sc.t1);
    res.theta_sum.fill(0.0);
    res.theta_n.fill(0);
    double previous = 0.0;
    TonePhasors ph(m.tones, m.axis);
    walk_record(
        samples, electrical, cs,
        [&](std::size_t i, double t, double theta, double y, double ct, double st) noexcept {
          harmonic_powers(ct, st, cols.max_order, ck, sk);
          double e = 0.0, e_requested = 0.0;
          for (std::size_t h = 0; h < cols.nh; ++h) {
            const double v =
                all.cos_coef[h] * ck[cols.order[h]] + all.sin_coef[h] * sk[cols.order[h]];
            e += v;
            e_requested += requested[h] ? v : 0.0;
          }
          ph.at(t);
          const double motion = m.position_deg(t, ph);
          const double r = y - motion - e;             // what the model leaves
          const double rc = y - motion - e_requested;  // what the correction leaves
          res.sum_sq += rc * rc;
          res.peak = std::max(res.peak, std::fabs(rc));
          if (i > 0) res.diff_sq += (r - previous) * (r - previous);
          previous = r;
          res.binned.add(t, r);
          res.theta_span.add(t, theta);
          const auto b = degree_bin(theta);
          res.theta_sum[b] += r;
          ++res.theta_n[b];
          ++res.n;
        },
        pass_stride);
    res.binned.finish();
  };
  residual_pass();

  // ---- ripple tones -----------------------------------------------------------------------
  const double rotation_hz = mean_abs / 360.0;
  FftWorkspace fft;
  ToneSearchParams tp;
  tp.rotation_hz = rotation_hz;
  tp.inv_half = m.axis.inv_half;
  tp.amplitude_trend = mo.tone_amplitude_trend;
  tp.max_tones = mo.max_tones;
  tp.detection_ratio = mo.tone_detection_ratio;
  tp.min_amplitude_deg = mo.min_tone_amplitude_deg;
  tp.min_cycles_from_harmonic = mo.min_tone_cycles_from_harmonic;
  tp.fitted_orders_mask = model_mask;
  // Tones are added one at a time, strongest first, each time on the residual of the joint fit
  // with the tones found so far: before a tone is in the model the harmonics take part of it,
  // and the residual shows that part, negated, at their orders (a false peak for a CLEAN-style
  // search of the first residual). Peaks at whole orders are never tones (the final residual
  // decides whether one is a refusal). Every round also refines the frequencies found so far
  // (Gauss–Newton against residual + fitted tones, i.e. one backfitting step).
  std::array<ToneEstimate, kMaxRippleTones> tones{};
  std::size_t tone_count = 0;
  std::array<double, kMaxRippleTones> tone_independence{};
  // Candidates the model could not separate are not searched for again.
  std::array<ToneEstimate, 2 * kMaxRippleTones + 4> rejected{};
  std::size_t rejected_count = 0;
  double inseparable_deg = 0.0;  // largest candidate that could not be separated
  // Joint fit with tones[0..tone_count): false when one tone is not independent of the rest
  // of the model (it is removed then; the caller fits again).
  auto fit_with_tones = [&]() noexcept -> std::expected<bool, FitError> {
    // A tone refined into a whole order's neighbourhood is synchronous after all.
    for (std::size_t j = 0; j < tone_count; ++j) {
      const double f = tones[j].omega_rad_s / kTwoPi;
      const double whole = std::round(f / rotation_hz);
      if (whole >= 1.0 &&
          std::fabs(f - whole * rotation_hz) * sf.duration_s < mo.min_tone_cycles_from_harmonic) {
        if (rejected_count < rejected.size()) rejected[rejected_count++] = tones[j];
        inseparable_deg = std::max(inseparable_deg, tones[j].amplitude());
        for (std::size_t k = j; k + 1 < tone_count; ++k)
          tones[k] = tones[k + 1];
        --tone_count;
        return false;
      }
    }
    m.tones.count = tone_count;
    for (std::size_t j = 0; j < tone_count; ++j)
      m.tones.omega_rad_s[j] = tones[j].omega_rad_s;
    const int nu = ns + static_cast<int>(tone_count * cpt);
    Normal& eq = pass_stride == 1 ? normal : coarse;
    if (tone_count > 0) {
      eq.reset_tones(ns, nu);
      TonePhasors ph(m.tones, m.axis);
      walk_record(
          samples, electrical, cs,
          [&](std::size_t, double t, double, double y, double ct, double st) noexcept {
            fill(eq.column(), t, ct, st, ph);
            eq.push(y - y_first, ns, nu, true);
          },
          pass_stride);
      eq.flush(ns, nu, true);
    }
    if (!eq.solve(nu, x, independence)) return std::unexpected(FitError::kIllConditioned);
    std::size_t weakest = kMaxRippleTones;
    double weakest_independence = mo.min_tone_independence;
    for (std::size_t j = 0; j < tone_count; ++j) {
      double ind = 1.0;
      for (std::size_t c = 0; c < cpt; ++c)
        ind = std::min(ind, independence(ns + static_cast<int>(j * cpt + c)));
      tone_independence[j] = ind;
      if (ind < weakest_independence) {
        weakest_independence = ind;
        weakest = j;
      }
    }
    if (weakest < kMaxRippleTones) {
      if (rejected_count < rejected.size()) rejected[rejected_count++] = tones[weakest];
      // Slower than half the rotation it is the trend's business (motion not explained).
      if (tones[weakest].omega_rad_s / kTwoPi >= 0.5 * rotation_hz)
        inseparable_deg = std::max(inseparable_deg, tones[weakest].amplitude());
      for (std::size_t j = weakest; j + 1 < tone_count; ++j)
        tones[j] = tones[j + 1];
      --tone_count;
      return false;
    }
    take(nu);
    residual_pass();
    for (std::size_t j = 0; j < tone_count; ++j) {
      ToneEstimate& e = tones[j];
      const std::size_t o = j * cpt;
      e.a = m.tone_coef[o];
      e.b = m.tone_coef[o + 1];
      e.c = cpt == 4 ? m.tone_coef[o + 2] : 0.0;
      e.d = cpt == 4 ? m.tone_coef[o + 3] : 0.0;
    }
    return true;
  };
  const int max_rounds = static_cast<int>(mo.max_tones) + 2;
  for (int round = 0; round < max_rounds && mo.max_tones > 0; ++round) {
    if (tone_count > 0) {
      auto ok = fit_with_tones();
      if (!ok) return std::unexpected(ok.error());
      if (!*ok) continue;  // one tone removed: fit again without it
    }
    std::array<ToneEstimate, kMaxRippleTones> next = tones;
    double moved = 0.0;  // phase change over the run
    if (tone_count > 0) {
      refine_tones(res.binned, std::span(next.data(), tone_count), tp, 4);
      for (std::size_t j = 0; j < tone_count; ++j)
        moved =
            std::max(moved, std::fabs(next[j].omega_rad_s - tones[j].omega_rad_s) * sf.duration_s);
    }
    std::size_t count = tone_count;
    // New tones only once the frequencies found so far have settled: before that the residual
    // still holds their remains, which would pass for tones.
    if (tone_count < mo.max_tones && moved < 0.02) {
      std::array<ToneEstimate, 3 * kMaxRippleTones + 4> avoid{};
      std::copy(tones.begin(), tones.begin() + static_cast<std::ptrdiff_t>(tone_count),
                avoid.begin());
      std::copy(rejected.begin(), rejected.begin() + static_cast<std::ptrdiff_t>(rejected_count),
                avoid.begin() + static_cast<std::ptrdiff_t>(tone_count));
      ToneSearchParams one = tp;
      one.max_tones = 1;
      const ToneSearchResult f =
          search_tones(res.binned, one, std::span(avoid.data(), tone_count + rejected_count), fft);
      if (f.count == 1) next[count++] = f.tones[0];
    }
    if (count == tone_count && moved < 0.02) break;  // nothing new, frequencies settled
    tones = next;
    tone_count = count;
  }
  // The final fit, on every sample, with the tones as they are now.
  pass_stride = 1;
  for (;;) {
    auto ok = fit_with_tones();
    if (!ok) return std::unexpected(ok.error());
    if (*ok) break;
  }

  // ---- figures ----------------------------------------------------------------------------
  const double n = static_cast<double>(res.n);
  q.rms_residual_deg = std::sqrt(res.sum_sq / n);
  q.peak_residual_deg = res.peak;
  const double noise_sq = res.n > 1 ? res.diff_sq / (2.0 * (n - 1.0)) : 0.0;
  mq.noise_rms_deg = std::sqrt(noise_sq);
  // What the model leaves: significant peaks of the final residual (none is modelled now).
  ToneSearchParams look = tp;
  look.max_tones = 0;
  const ToneSearchResult left =
      search_tones(res.binned, look, std::span(tones.data(), m.tones.count), fft);
  mq.largest_unmodelled_peak_hz = left.unmodelled_peak_hz;
  mq.largest_unmodelled_peak_deg = left.unmodelled_peak_deg;
  double periodic = 0.0;
  std::size_t theta_bins = 0;
  std::array<double, 360> theta_mean{};
  for (std::size_t b = 0; b < 360; ++b) {
    if (res.theta_n[b] == 0) continue;
    theta_mean[b] = res.theta_sum[b] / res.theta_n[b];
    periodic += res.theta_sum[b] * theta_mean[b];
    ++theta_bins;
  }
  const double periodic_sq =
      std::max(0.0, (periodic - static_cast<double>(theta_bins) * noise_sq) / n);
  mq.unexplained_periodic_rms_deg = std::sqrt(periodic_sq);
  // The motion part: each time bin's mean residual less the mean of the periodic part (per 1°
  // of θm) over the angles the bin covers — what is left is not a function of the angle.
  std::array<double, 721> periodic_prefix{};  // Σ of the 1° means over two turns, for ranges
  for (std::size_t k = 0; k < 720; ++k)
    periodic_prefix[k + 1] = periodic_prefix[k] + theta_mean[k % 360];
  auto periodic_mean = [&](double a, double b) noexcept {
    if (a > b) std::swap(a, b);
    if (b - a >= 360.0) return periodic_prefix[360] / 360.0;
    const double lo = wrap360(a);
    const double hi = lo + (b - a);
    const auto i0 = static_cast<std::size_t>(lo), i1 = static_cast<std::size_t>(hi);
    if (i1 >= 720) return periodic_prefix[360] / 360.0;
    return (periodic_prefix[i1 + 1] - periodic_prefix[i0]) / static_cast<double>(i1 - i0 + 1);
  };
  BinnedResidual& motion_residual = res.binned;
  for (std::size_t bin = 0; bin < BinnedResidual::kBins; ++bin) {
    if (motion_residual.n(bin) == 0) continue;
    motion_residual.set_r(bin, motion_residual.r(bin) - periodic_mean(res.theta_span.first(bin),
                                                                      res.theta_span.last(bin)));
  }
  const double motion_sq = (motion_residual.weighted_square_sum() -
                            static_cast<double>(motion_residual.occupied()) * noise_sq) /
                           n;
  mq.unexplained_rms_deg = std::sqrt(std::max(0.0, motion_sq));
  mq.leakage_estimate_deg =
      leakage_estimate_deg(motion_residual, rotation_hz, options.orders.mask(), fft);

  mq.trend_terms = cols.nt;
  mq.spline_intervals = m.trend.intervals();
  const double trend_t0 = m.trend_deg(-1.0), trend_t1 = m.trend_deg(1.0);
  mq.mean_speed_dps = (trend_t1 - trend_t0) / sf.duration_s;
  q.speed_dps = mq.mean_speed_dps;
  if (std::fabs(trend_t1 - trend_t0) < 0.01 * 360.0) return std::unexpected(FitError::kNoMotion);
  mq.start_speed_dps = m.trend_speed_dps(sc.t0);
  mq.end_speed_dps = m.trend_speed_dps(sc.t1);
  mq.min_speed_dps = mq.max_speed_dps = mq.start_speed_dps;
  constexpr int kSpeedChecks = 4 * static_cast<int>(kSpeedProfilePoints);
  for (int k = 0; k <= kSpeedChecks; ++k) {
    const double t = sc.t0 + sf.duration_s * k / kSpeedChecks;
    const double v = m.speed_dps(t);
    if (std::fabs(v) < std::fabs(mq.min_speed_dps)) mq.min_speed_dps = v;
    if (std::fabs(v) > std::fabs(mq.max_speed_dps)) mq.max_speed_dps = v;
    if (k % 4 == 0 && k / 4 < static_cast<int>(kSpeedProfilePoints)) {
      const auto p = static_cast<std::size_t>(k / 4);
      mq.profile_t_s[p] = sc.t0 + sf.duration_s * static_cast<double>(p) /
                                      static_cast<double>(kSpeedProfilePoints - 1);
      mq.profile_speed_dps[p] = m.speed_dps(mq.profile_t_s[p]);
    }
  }
  mq.tone_count = m.tones.count;
  for (std::size_t j = 0; j < m.tones.count; ++j) {
    RippleTone& rt = mq.tones[j];
    const std::size_t o = j * cpt;
    const double a = m.tone_coef[o], b = m.tone_coef[o + 1];
    const double c = cpt == 4 ? m.tone_coef[o + 2] : 0.0, d = cpt == 4 ? m.tone_coef[o + 3] : 0.0;
    rt.frequency_hz = m.tones.omega_rad_s[j] / kTwoPi;
    rt.order = rt.frequency_hz / rotation_hz;
    rt.amplitude_deg = std::hypot(a, b);
    rt.speed_fraction = m.tones.omega_rad_s[j] * rt.amplitude_deg / mean_abs;
    rt.amplitude_change =
        rt.amplitude_deg > 0.0
            ? (std::hypot(a + c, b + d) - std::hypot(a - c, b - d)) / rt.amplitude_deg
            : 0.0;
    rt.independence = tone_independence[j];
  }
  if (mq.unexplained_rms_deg > mo.warn_unexplained_rms_deg) {
    mq.warnings |= motion_warning::kUnexplainedResidual;
  }
  if (left.limit_reached && m.tones.count == mo.max_tones && mo.max_tones > 0) {
    mq.warnings |= motion_warning::kToneLimitReached;
  }
  if (left.synchronous_peak_deg > mo.min_tone_amplitude_deg) {
    mq.warnings |= motion_warning::kSynchronousResidual;
  }
  // Ripple next to a fitted order that the tones could not take: part of it is in the
  // correction, and what is left shows how much (calib/DESIGN.md).
  if (left.fitted_order_peak_deg > mo.max_inseparable_amplitude_deg) {
    return std::unexpected(FitError::kRippleNotSeparable);
  }
  if (sf.revolutions < 3.0) mq.warnings |= motion_warning::kFewRevolutions;
  if (mq.unexplained_rms_deg > mo.max_unexplained_rms_deg) {
    // Named for its cause when a large ripple candidate could not be separated.
    return std::unexpected(inseparable_deg > mo.max_inseparable_amplitude_deg
                               ? FitError::kRippleNotSeparable
                               : FitError::kMotionNotExplained);
  }
  return sol;
}

}  // namespace detail

std::expected<MotionScan, FitError> assess_motion(std::span<const Sample> samples,
                                                  const ElectricalParams& electrical) noexcept {
  if (auto ok =
          detail::check_mechanical_input(samples, electrical, AngleReference::constant_speed(), 8);
      !ok) {
    return std::unexpected(ok.error());
  }
  return detail::scan_record(samples, electrical).figures;
}

}  // namespace agw::calib
