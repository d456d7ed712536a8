#include "calib/angle_processor.hpp"

#include <algorithm>
#include <cmath>

#include "calib/fast_atan2.hpp"
#include "calib/multipoint_table.hpp"

namespace agw::calib {
namespace {

constexpr double kRadToDeg = 57.29577951308232;
constexpr double kDegToRad = 0.017453292519943295;
constexpr double kTwoPi = 6.283185307179586;

FieldAngleTrackerConfig tracker_config(const AngleProcessorConfig& c) noexcept {
  FieldAngleTrackerConfig t;
  t.use_quadrant_counter = c.use_quadrant_counter;
  t.max_gap_s = c.max_gap_s;
  t.hall_tolerance_deg = c.hall_tolerance_deg;
  return t;
}

bool table_usable(const MultipointTable& t) noexcept {
  if (t.count < 2 || t.count > kMaxTablePoints) return false;
  for (std::size_t i = 0; i < t.count; ++i) {
    if (!std::isfinite(t.measured_deg[i]) || !std::isfinite(t.error_deg[i])) return false;
    if (t.measured_deg[i] < 0.0 || t.measured_deg[i] >= 360.0) return false;
    if (i > 0 && !(t.measured_deg[i] > t.measured_deg[i - 1])) return false;
  }
  return true;
}

}  // namespace

AngleProcessor::AngleProcessor(const Calibration& calibration,
                               const AngleProcessorConfig& config) noexcept
    : config_(config), tracker_(tracker_config(config)) {
  calibration_ = calibration;
  prepare_calibration();
}

void AngleProcessor::prepare_calibration() noexcept {
  if (!is_valid(calibration_.electrical)) {
    calibration_.electrical = ElectricalParams{};
    calibration_.calibrated = false;
  }
  electrical_ = ElectricalCorrection(calibration_.electrical);
  cos_by_order_.fill(0.0);
  sin_by_order_.fill(0.0);
  max_order_ = 0;
  if (calibration_.mechanical == MechanicalCorrection::kHarmonic) {
    const std::size_t n = std::min<std::size_t>(calibration_.harmonics.count, kMaxHarmonics);
    bool ok = true;
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned k = calibration_.harmonics.order[i];
      const double c = calibration_.harmonics.cos_coef[i];
      const double s = calibration_.harmonics.sin_coef[i];
      if (k < 1 || k > kMaxHarmonicOrder || !std::isfinite(c) || !std::isfinite(s)) {
        ok = false;
        continue;
      }
      cos_by_order_[k] += c;
      sin_by_order_[k] += s;
      max_order_ = std::max(max_order_, k);
    }
    if (!ok) calibration_.calibrated = false;
  } else if (calibration_.mechanical == MechanicalCorrection::kTable) {
    if (!table_usable(calibration_.table)) {
      calibration_.mechanical = MechanicalCorrection::kNone;
      calibration_.calibrated = false;
    }
  } else if (calibration_.mechanical != MechanicalCorrection::kNone) {
    calibration_.mechanical = MechanicalCorrection::kNone;
    calibration_.calibrated = false;
  }
  direction_ = calibration_.direction < 0 ? -1.0 : 1.0;
  zero_deg_ = std::isfinite(calibration_.zero_offset_deg) ? calibration_.zero_offset_deg : 0.0;
}

void AngleProcessor::set_calibration(const Calibration& calibration) noexcept {
  calibration_ = calibration;
  prepare_calibration();
  rebase_user_ = user_offset_set_;
  pll_rebase_ = pll_init_;
  m_w_ = m_x_ = m_y_ = m_xx_ = m_xy_ = m_yy_ = m_xz_ = m_yz_ = m_z_ = 0.0;
  drift_sin_v_ = drift_cos_v_ = 0.0;
  offset_solve_countdown_ = 0;
  ++counters_.calibration_swaps;
}

void AngleProcessor::reset() noexcept {
  const Calibration c = calibration_;
  const AngleProcessorConfig cfg = config_;
  *this = AngleProcessor(c, cfg);
}

double AngleProcessor::mechanical_error_fast(double cos_t, double sin_t,
                                             double theta_deg) const noexcept {
  if (calibration_.mechanical == MechanicalCorrection::kHarmonic) {
    // z^k by complex multiplication; dense coefficients (zero for unused orders).
    double c = cos_t, s = sin_t, e = 0.0;
    for (unsigned k = 1; k <= max_order_; ++k) {
      e += cos_by_order_[k] * c + sin_by_order_[k] * s;
      const double cn = c * cos_t - s * sin_t;
      s = s * cos_t + c * sin_t;
      c = cn;
    }
    return e;
  }
  if (calibration_.mechanical == MechanicalCorrection::kTable) {
    return table_error_deg(calibration_.table, theta_deg);
  }
  return 0.0;
}

double AngleProcessor::mechanical_error_reference(double theta_deg) const noexcept {
  if (calibration_.mechanical == MechanicalCorrection::kHarmonic) {
    double e = 0.0;
    for (unsigned k = 1; k <= max_order_; ++k) {
      if (cos_by_order_[k] == 0.0 && sin_by_order_[k] == 0.0) continue;
      const double a = k * theta_deg * kDegToRad;
      e += cos_by_order_[k] * std::cos(a) + sin_by_order_[k] * std::sin(a);
    }
    return e;
  }
  if (calibration_.mechanical == MechanicalCorrection::kTable) {
    return table_error_deg(calibration_.table, theta_deg);
  }
  return 0.0;
}

AngleOutput AngleProcessor::process(const Sample& s) noexcept {
  return run<false>(s);
}
AngleOutput AngleProcessor::process_reference(const Sample& s) noexcept {
  return run<true>(s);
}

template <bool kReference>
AngleOutput AngleProcessor::run(const Sample& s) noexcept {
  ++counters_.samples;
  AngleOutput out = last_;  // held values unless this sample is valid
  out.t_s = s.t_s;
  out.valid = false;
  std::uint32_t flags = calibration_.calibrated ? 0u : health::kNotCalibrated;

  // --- raw-signal health ---------------------------------------------------------------
  const std::array<double, 4> raw{s.sin_p, s.sin_n, s.cos_p, s.cos_n};
  const double sat_lo = config_.saturation_margin_v;
  const double sat_hi = config_.vcc_v - config_.saturation_margin_v;
  const double diag_lo = config_.diag_band_low_fraction * config_.vcc_v;
  const double diag_hi = config_.diag_band_high_fraction * config_.vcc_v;
  bool finite = std::isfinite(s.t_s), sat = false, diag = false, same = has_last_raw_;
  for (std::size_t i = 0; i < 4; ++i) {
    const double v = raw[i];
    finite = finite && std::isfinite(v);
    sat = sat || v <= sat_lo || v >= sat_hi;
    diag = diag || v < diag_lo || v > diag_hi;
    same = same && std::fabs(v - last_raw_[i]) <= config_.stuck_epsilon_v;
  }
  if (sat) {
    flags |= health::kSaturated;
  } else if (diag) {
    flags |= health::kDiagnosticBand;
  }
  if (same) {
    if (!stuck_run_) {
      stuck_run_ = true;
      stuck_since_t_ = last_raw_t_;
    }
    if (s.t_s - stuck_since_t_ >= config_.stuck_timeout_s) flags |= health::kSignalStuck;
  } else {
    stuck_run_ = false;
  }
  last_raw_ = raw;
  last_raw_t_ = s.t_s;
  has_last_raw_ = true;

  // --- electrical correction and radius ----------------------------------------------------
  const CorrectedPoint p = electrical_.apply(s.sin_diff(), s.cos_diff());
  const double r = std::sqrt(p.c * p.c + p.s * p.s);
  if (std::isfinite(r)) out.radius = r;
  if (!(r >= config_.radius_min && r <= config_.radius_max)) flags |= health::kRadiusOutOfRange;

  constexpr std::uint32_t kInvalidating = health::kRadiusOutOfRange | health::kSaturated |
                                          health::kDiagnosticBand | health::kSignalStuck;
  if (!finite || !(r > 1e-12) || (flags & kInvalidating) != 0) {
    ++counters_.invalid_samples;
    tracker_.invalidate();
    hall_bad_run_ = 0;
    out.flags = flags | (last_.flags & (health::kOffsetDrift | health::kHallMismatch));
    return out;
  }

  // --- 180° angle, 360° extension, turns ---------------------------------------------------------
  const double phi = kReference ? std::atan2(p.s, p.c) : fast_atan2(p.s, p.c);  // (−π, π]
  double ha = 0.5 * phi * kRadToDeg;  // θa = φ/2 in (−90°, 90°]
  bool flip = false;                  // half = θa + 180°·flip in [0°, 180°)
  if (ha < 0.0) {
    ha += 180.0;
    flip = true;
    if (ha >= 180.0) {
      ha = 0.0;
      flip = false;
    }
  }
  const FieldAngleStep st = tracker_.update(ha, s);
  if (st.relocked) ++counters_.relocks;
  if (st.counter_corrected) ++counters_.counter_corrections;
  if (!st.hall_consistent) {
    ++hall_bad_run_;
    ++counters_.hall_mismatch_samples;
  } else {
    hall_bad_run_ = 0;
  }
  if (hall_bad_run_ >= std::max<std::uint32_t>(config_.hall_mismatch_samples, 1)) {
    flags |= health::kHallMismatch;
  }
  double theta_m = st.position_deg - 360.0 * std::floor(st.position_deg / 360.0);
  if (theta_m >= 360.0) theta_m = 0.0;
  measured_deg_ = theta_m;

  // --- mechanical correction ------------------------------------------------------------------
  double err = 0.0;
  if constexpr (kReference) {
    err = mechanical_error_reference(theta_m);
  } else {
    double ct = 1.0, stt = 0.0;
    if (calibration_.mechanical == MechanicalCorrection::kHarmonic) {
      // cos θ, sin θ from cos φ, sin φ by the half-angle formulas; the branch of θ = θa + 180°·j
      // is known from the tracker, so no trigonometric call is needed.
      const double inv_r = 1.0 / r;
      const double cphi = p.c * inv_r;
      const double sphi = p.s * inv_r;
      if (cphi >= 0.0) {
        ct = std::sqrt(0.5 * (1.0 + cphi));
        stt = sphi / (2.0 * ct);
      } else {
        stt = std::copysign(std::sqrt(0.5 * (1.0 - cphi)), sphi);
        ct = sphi / (2.0 * stt);
      }
      if (((st.half_turns + (flip ? 1 : 0)) & 1) != 0) {
        ct = -ct;
        stt = -stt;
      }
    }
    err = mechanical_error_fast(ct, stt, theta_m);
  }
  const double pos_c = st.position_deg - err;  // corrected continuous field angle

  // --- tracking filter (type-2 PLL / alpha-beta on the corrected position) -------------------
  const double dt = has_last_t_ ? s.t_s - last_t_ : 0.0;
  if (!pll_init_) {
    pll_pos_ = pos_c;
    pll_vel_ = 0.0;
    pll_init_ = true;
  } else if (pll_rebase_ || st.relocked) {
    if (st.relocked && dt > 0.0) pll_vel_ = (pos_c - pll_pos_) / dt;
    pll_pos_ = pos_c;
    pll_rebase_ = false;
  } else if (dt > 0.0) {
    double wn = kTwoPi * config_.velocity_bandwidth_hz;
    if (wn * dt > 0.5) wn = 0.5 / dt;
    constexpr double kZeta = 0.7071067811865476;
    const double pred = pll_pos_ + pll_vel_ * dt;
    const double e = pos_c - pred;
    pll_pos_ = pred + 2.0 * kZeta * wn * dt * e;
    pll_vel_ += wn * wn * dt * e;
  }
  last_t_ = s.t_s;
  has_last_t_ = true;

  // --- user mapping: direction, zero, turns ---------------------------------------------------
  const double u = direction_ * pos_c - zero_deg_;
  if (!user_offset_set_) {
    user_turn_offset_deg_ = -360.0 * std::floor(u / 360.0);
    user_offset_set_ = true;
  } else if (rebase_user_) {
    user_turn_offset_deg_ +=
        360.0 * std::round((last_.position_deg - (u + user_turn_offset_deg_)) / 360.0);
    rebase_user_ = false;
  }
  const double pos = u + user_turn_offset_deg_;
  double fl = std::floor(pos / 360.0);
  double angle = pos - 360.0 * fl;
  if (angle >= 360.0) {
    angle -= 360.0;
    fl += 1.0;
  }
  if (angle < 0.0) angle = 0.0;
  out.angle_deg = angle;
  out.position_deg = pos;
  out.turns = static_cast<std::int32_t>(std::clamp(fl, -2147483648.0, 2147483647.0));
  out.velocity_dps = direction_ * pll_vel_;

  // --- online offset estimate: exponentially weighted circle fit (Kåsa) --------------------
  {
    const double tau = config_.offset_time_constant_s;
    double a = (tau > 0.0 && dt > 0.0) ? dt / tau : 1.0;
    a = std::min(a, 1.0);
    const double b = 1.0 - a;
    const double x = p.c, y = p.s, z = x * x + y * y;
    m_w_ = b * m_w_ + a;
    m_x_ = b * m_x_ + a * x;
    m_y_ = b * m_y_ + a * y;
    m_xx_ = b * m_xx_ + a * x * x;
    m_xy_ = b * m_xy_ + a * x * y;
    m_yy_ = b * m_yy_ + a * y * y;
    m_xz_ = b * m_xz_ + a * x * z;
    m_yz_ = b * m_yz_ + a * y * z;
    m_z_ = b * m_z_ + a * z;
    if (offset_solve_countdown_ == 0) {
      offset_solve_countdown_ = 8;
      const double iw = 1.0 / m_w_;
      const double mx = m_x_ * iw, my = m_y_ * iw, mz = m_z_ * iw;
      const double cxx = m_xx_ * iw - mx * mx;
      const double cxy = m_xy_ * iw - mx * my;
      const double cyy = m_yy_ * iw - my * my;
      const double dx = m_xz_ * iw - mx * mz;
      const double dy = m_yz_ * iw - my * mz;
      const double tr = cxx + cyy;
      const double lmin = 0.5 * (tr - std::sqrt((cxx - cyy) * (cxx - cyy) + 4.0 * cxy * cxy));
      const double det = cxx * cyy - cxy * cxy;
      // Only with enough arc in the window (a half circle gives λmin ≈ 0.095·r²).
      if (lmin >= 0.08 * mz && det > 0.0) {
        // Centre (a, b) on the (c, s) axes → raw volts: δcos = A_cos·a,
        // δsin = A_sin·(b·cos β + a·sin β) (inverse of ElectricalCorrection::apply).
        const double ca = 0.5 * (dx * cyy - dy * cxy) / det;
        const double cb = 0.5 * (cxx * dy - cxy * dx) / det;
        const ElectricalParams& ep = electrical_.params();
        drift_cos_v_ = ep.amplitude_cos * ca;
        drift_sin_v_ = ep.amplitude_sin * (cb * std::cos(ep.beta_rad) + ca * std::sin(ep.beta_rad));
      }
    }
    --offset_solve_countdown_;
    out.offset_drift_cos_v = drift_cos_v_;
    out.offset_drift_sin_v = drift_sin_v_;
    if (std::fabs(out.offset_drift_sin_v) > config_.offset_drift_limit_v ||
        std::fabs(out.offset_drift_cos_v) > config_.offset_drift_limit_v) {
      flags |= health::kOffsetDrift;
    }
  }

  out.flags = flags;
  out.valid = true;
  last_ = out;
  return out;
}

template AngleOutput AngleProcessor::run<false>(const Sample&) noexcept;
template AngleOutput AngleProcessor::run<true>(const Sample&) noexcept;

}  // namespace agw::calib
