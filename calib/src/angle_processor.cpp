#include "calib/angle_processor.hpp"

#include <algorithm>
#include <cmath>

#include "calib/fast_math.hpp"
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

double harmonic_error_fast(const double* C, const double* S, unsigned max_order, double c2,
                           double s2, double c1, double s1, bool negate_odd) noexcept {
  // Even orders are powers of z² = e^{i2θ} = (c2, s2), the normalised electrical point, so they
  // do not depend on the 180° branch; odd orders are z^{2m}·z with z = (c1, s1) from the
  // half-angle formulas, and change sign with the branch. Coefficients are dense by order
  // (zero where unused).
  if (max_order <= 8) {  // the default orders 1..8, straight-line
    const double c4 = c2 * c2 - s2 * s2, s4 = 2.0 * c2 * s2;
    const double c6 = c4 * c2 - s4 * s2, s6 = s4 * c2 + c4 * s2;
    const double c8 = c4 * c4 - s4 * s4, s8 = 2.0 * c4 * s4;
    const double c3 = c2 * c1 - s2 * s1, s3 = s2 * c1 + c2 * s1;
    const double c5 = c4 * c1 - s4 * s1, s5 = s4 * c1 + c4 * s1;
    const double c7 = c6 * c1 - s6 * s1, s7 = s6 * c1 + c6 * s1;
    const double even = (C[2] * c2 + S[2] * s2 + C[4] * c4 + S[4] * s4) +
                        (C[6] * c6 + S[6] * s6 + C[8] * c8 + S[8] * s8);
    const double odd = (C[1] * c1 + S[1] * s1 + C[3] * c3 + S[3] * s3) +
                       (C[5] * c5 + S[5] * s5 + C[7] * c7 + S[7] * s7);
    return negate_odd ? even - odd : even + odd;
  }
  // Any order up to kMaxHarmonicOrder: z^{2m} = z^{2⌊m/2⌋}·z^{2⌈m/2⌉} (depth log2 m).
  std::array<double, kMaxHarmonicOrder / 2 + 1> ec, es;
  ec[0] = 1.0;
  es[0] = 0.0;
  ec[1] = c2;
  es[1] = s2;
  const unsigned m_even = max_order / 2;
  for (unsigned m = 2; m <= m_even; ++m) {
    const unsigned a = m >> 1, b = m - a;
    ec[m] = ec[a] * ec[b] - es[a] * es[b];
    es[m] = es[a] * ec[b] + ec[a] * es[b];
  }
  double even = 0.0, odd = 0.0;
  for (unsigned m = 1; m <= m_even; ++m)
    even += C[2 * m] * ec[m] + S[2 * m] * es[m];
  for (unsigned m = 0; 2 * m + 1 <= max_order; ++m) {
    const double oc = ec[m] * c1 - es[m] * s1;
    const double os = es[m] * c1 + ec[m] * s1;
    odd += C[2 * m + 1] * oc + S[2 * m + 1] * os;
  }
  return negate_odd ? even - odd : even + odd;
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
  amp_sin_ = calibration_.electrical.amplitude_sin;
  amp_cos_ = calibration_.electrical.amplitude_cos;
  cos_beta_ = std::cos(calibration_.electrical.beta_rad);
  sin_beta_ = std::sin(calibration_.electrical.beta_rad);
  direction_ = calibration_.direction < 0 ? -1.0 : 1.0;
  // configuration-derived constants (here so that a reset() refreshes them too)
  rail_lo_v_ = config_.rail_margin_fraction * config_.vcc_v;
  rail_hi_v_ = config_.vcc_v - rail_lo_v_;
  diag_lo_v_ = config_.diag_band_low_fraction * config_.vcc_v;
  diag_hi_v_ = config_.diag_band_high_fraction * config_.vcc_v;
  pll_wn_ = kTwoPi * config_.velocity_bandwidth_hz;
  offset_inv_tau_ =
      config_.offset_time_constant_s > 0.0 ? 1.0 / config_.offset_time_constant_s : 0.0;
  hall_mismatch_samples_ = std::max<std::uint32_t>(config_.hall_mismatch_samples, 1);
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
  offset_decimation_ = 0;
  offset_dt_acc_ = 0.0;
  ++counters_.calibration_swaps;
}

void AngleProcessor::reset() noexcept {
  const Calibration c = calibration_;
  const AngleProcessorConfig cfg = config_;
  *this = AngleProcessor(c, cfg);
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
  std::uint32_t flags = calibration_.calibrated ? 0u : health::kNotCalibrated;
  const double dt = has_last_t_ ? s.t_s - last_t_ : 0.0;

  // --- raw-signal health ---------------------------------------------------------------
  const std::array<double, 4> raw{s.sin_p, s.sin_n, s.cos_p, s.cos_n};
  // Branch-free over the four outputs: extremes for the bands, sum for finiteness (a NaN or
  // infinity in any output makes it non-finite), largest change for "stuck".
  const double lo = std::min(std::min(raw[0], raw[1]), std::min(raw[2], raw[3]));
  const double hi = std::max(std::max(raw[0], raw[1]), std::max(raw[2], raw[3]));
  const double moved =
      std::max(std::max(std::fabs(raw[0] - last_raw_[0]), std::fabs(raw[1] - last_raw_[1])),
               std::max(std::fabs(raw[2] - last_raw_[2]), std::fabs(raw[3] - last_raw_[3])));
  const bool finite = std::isfinite(raw[0] + raw[1] + raw[2] + raw[3] + s.t_s);
  const bool sat = lo <= rail_lo_v_ || hi >= rail_hi_v_;
  const bool diag = lo < diag_lo_v_ || hi > diag_hi_v_;
  // A non-finite output breaks a run (std::max would drop a NaN in its second argument).
  const bool same = finite && has_last_raw_ && moved <= config_.stuck_epsilon_v;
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
  has_last_raw_ = finite;  // never compare against a NaN

  // --- electrical correction and radius ----------------------------------------------------
  const CorrectedPoint p = electrical_.apply(s.sin_diff(), s.cos_diff());
  const double r = std::sqrt(p.c * p.c + p.s * p.s);
  if (!(r >= config_.radius_min && r <= config_.radius_max)) flags |= health::kRadiusOutOfRange;

  constexpr std::uint32_t kInvalidating = health::kRadiusOutOfRange | health::kSaturated |
                                          health::kDiagnosticBand | health::kSignalStuck;
  if (!finite || !(r > 1e-12) || (flags & kInvalidating) != 0) {
    ++counters_.invalid_samples;
    tracker_.invalidate();
    hall_bad_run_ = 0;
    AngleOutput held = last_;  // angle, position, velocity held
    held.t_s = s.t_s;
    if (std::isfinite(r)) held.radius = r;
    held.flags = flags | (last_.flags & (health::kOffsetDrift | health::kHallMismatch));
    held.valid = false;
    return held;
  }

  // --- 180° angle, 360° extension, turns ---------------------------------------------------
  HalfAngle h;
  if constexpr (kReference) {
    h.deg = 0.5 * std::atan2(p.s, p.c) * kRadToDeg;
    if (h.deg < 0.0) h.deg += 180.0;
    if (h.deg >= 180.0) h.deg = 0.0;
  } else {
    h = half_angle(p, r);
  }
  const FieldAngleStep st = tracker_.update(h.deg, s);
  if (st.relocked) ++counters_.relocks;
  if (st.counter_corrected) ++counters_.counter_corrections;
  if (!st.hall_consistent) {
    ++hall_bad_run_;
    ++counters_.hall_mismatch_samples;
  } else {
    hall_bad_run_ = 0;
  }
  if (hall_bad_run_ >= hall_mismatch_samples_) flags |= health::kHallMismatch;
  // θm = θ180 + 180°·half_turns, wrapped to [0, 360).
  const bool odd_branch = (st.half_turns & 1) != 0;
  const double theta_m = odd_branch ? h.deg + 180.0 : h.deg;
  measured_deg_ = theta_m;

  // --- mechanical correction ------------------------------------------------------------------
  double err = 0.0;
  if (calibration_.mechanical == MechanicalCorrection::kHarmonic) {
    if constexpr (kReference) {
      err = mechanical_error_reference(theta_m);
    } else {
      const double inv_r = 1.0 / r;
      err = harmonic_error_fast(cos_by_order_.data(), sin_by_order_.data(), max_order_, p.c * inv_r,
                                p.s * inv_r, h.cos, h.sin, odd_branch != h.flipped);
    }
  } else if (calibration_.mechanical == MechanicalCorrection::kTable) {
    err = table_error_deg(calibration_.table, theta_m);
  }
  const double pos_c = st.position_deg - err;  // corrected continuous field angle

  // --- tracking filter (type-2 PLL / alpha-beta on the corrected position) -------------------
  if (!pll_init_) {
    pll_pos_ = pos_c;
    pll_vel_ = 0.0;
    pll_init_ = true;
  } else if (pll_rebase_ || st.relocked) {
    if (st.relocked && dt > 0.0) pll_vel_ = (pos_c - pll_pos_) / dt;
    pll_pos_ = pos_c;
    pll_rebase_ = false;
  } else if (dt > 0.0) {
    double wn = pll_wn_;
    if (wn * dt > 0.5) wn = 0.5 / dt;
    constexpr double kTwoZeta = 1.4142135623730951;  // ζ = 1/√2
    const double pred = pll_pos_ + pll_vel_ * dt;
    const double e = pos_c - pred;
    pll_pos_ = pred + kTwoZeta * wn * dt * e;
    pll_vel_ += wn * wn * dt * e;
  }
  last_t_ = s.t_s;
  has_last_t_ = true;

  // --- user mapping: direction, zero, turns ---------------------------------------------------
  AngleOutput out;
  out.t_s = s.t_s;
  out.radius = r;
  constexpr double kInv360 = 1.0 / 360.0;
  const double u = direction_ * pos_c - zero_deg_;
  if (!user_offset_set_) {
    user_turn_offset_deg_ = -360.0 * fast_floor(u * kInv360);
    user_offset_set_ = true;
  } else if (rebase_user_) {
    user_turn_offset_deg_ +=
        360.0 * fast_round((last_.position_deg - (u + user_turn_offset_deg_)) * kInv360);
    rebase_user_ = false;
  }
  const double pos = u + user_turn_offset_deg_;
  double fl = fast_floor(pos * kInv360);
  double angle = pos - 360.0 * fl;
  if (angle >= 360.0) {
    angle -= 360.0;
    fl += 1.0;
  } else if (angle < 0.0) {
    angle += 360.0;
    fl -= 1.0;
  }
  if (angle >= 360.0 || angle < 0.0) angle = 0.0;  // rounding at the seam
  out.angle_deg = angle;
  out.position_deg = pos;
  out.turns = static_cast<std::int32_t>(std::clamp(fl, -2147483648.0, 2147483647.0));
  out.velocity_dps = direction_ * pll_vel_;

  // --- online offset estimate: exponentially weighted circle fit (Kåsa) --------------------
  // Every 4th sample feeds the moments (the window holds thousands of samples; decimation
  // loses nothing but costs a quarter), the circle is solved every 8th update.
  offset_dt_acc_ += dt;
  if (++offset_decimation_ >= 4) {
    offset_decimation_ = 0;
    double a =
        (offset_inv_tau_ > 0.0 && offset_dt_acc_ > 0.0) ? offset_dt_acc_ * offset_inv_tau_ : 1.0;
    offset_dt_acc_ = 0.0;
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
      solve_offset();
    }
    --offset_solve_countdown_;
  }
  {
    out.offset_drift_cos_v = drift_cos_v_;
    out.offset_drift_sin_v = drift_sin_v_;
    if (std::fabs(drift_sin_v_) > config_.offset_drift_limit_v ||
        std::fabs(drift_cos_v_) > config_.offset_drift_limit_v) {
      flags |= health::kOffsetDrift;
    }
  }

  out.flags = flags;
  out.valid = true;
  last_ = out;
  return out;
}

void AngleProcessor::solve_offset() noexcept {
  // Circle x² + y² = 2a·x + 2b·y + c through the weighted moments (centred form).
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
  // Only with about 3/4 of a circle in the window (a full circle gives λmin = r²/2, a half
  // circle ≈ 0.095·r²): over shorter arcs an uncorrected amplitude mismatch or β (a
  // MULTIPOINT-only calibration) biases the centre by tens of mV. The estimate holds its last
  // value meanwhile (held steps, slow motion).
  if (!(lmin >= 0.25 * mz && det > 0.0)) return;
  // Centre (a, b) on the (c, s) axes → raw volts: δcos = A_cos·a, δsin = A_sin·(b·cos β +
  // a·sin β) (the inverse of ElectricalCorrection::apply).
  const double ca = 0.5 * (dx * cyy - dy * cxy) / det;
  const double cb = 0.5 * (cxx * dy - cxy * dx) / det;
  drift_cos_v_ = amp_cos_ * ca;
  drift_sin_v_ = amp_sin_ * (cb * cos_beta_ + ca * sin_beta_);
}

template AngleOutput AngleProcessor::run<false>(const Sample&) noexcept;
template AngleOutput AngleProcessor::run<true>(const Sample&) noexcept;

}  // namespace agw::calib
