// calib/angle_processor.hpp — the run-time path: one raw Sample in, one AngleOutput out.
//
// Per sample: electrical correction → radius and fast atan2 → 180° angle → 360° and turns
// (FieldAngleTracker: Hall bits away from their edges, continuity, TMAG6181 counter) → mechanical
// correction (harmonics by complex-multiplication recurrence from the half-angle cos θ/sin θ,
// or the table) → tracking filter → direction and zero → health.
//   angle_deg    = wrap360(direction·θc − zero_offset_deg), θc = θm − error(θm)
//   position_deg = the same, continuous over turns; turns = floor(position / 360)
//   velocity_dps = direction · ω̂ of a type-2 PLL on θc (natural frequency ωn =
//                  2π·velocity_bandwidth_hz, damping 0.707; step-limited so ωn·dt ≤ 0.5)
// Health (calib::health bits):
//   kRadiusOutOfRange  radius (1 = calibrated amplitude) outside [radius_min, radius_max]
//   kOffsetDrift       online offset estimate − calibrated offset beyond offset_drift_limit_v;
//                      the estimate is an exponentially weighted circle fit of the corrected
//                      points (time constant offset_time_constant_s), updated only while the
//                      recent samples span about 3/4 of an electrical circle (the offset is
//                      unobservable at rest; shorter arcs bias it)
//   kHallMismatch      the Hall quadrant disagrees with the angle by more than
//                      hall_tolerance_deg for hall_mismatch_samples samples in a row
//   kSaturated         a single-ended output below rail_margin_fraction·Vcc or above
//                      (1 − rail_margin_fraction)·Vcc (at a rail: ADC clipping, short)
//   kDiagnosticBand    a single-ended output below diag_band_low_fraction·Vcc or above
//                      diag_band_high_fraction·Vcc and not at a rail (the device's fault
//                      mode; defaults match calib/sim: band 2–10 % and 90–98 %)
//   kSignalStuck       all four outputs unchanged (≤ stuck_epsilon_v) for ≥ stuck_timeout_s
//   kNotCalibrated     Calibration::calibrated is false
// valid = false on kRadiusOutOfRange, kSaturated, kDiagnosticBand, kSignalStuck: the angle,
// position and velocity then hold their last valid values, and tracking relocks afterwards.
//
// Threading: one owning thread. process() and set_calibration() are noexcept and do not
// allocate, lock or do I/O; swap calibrations between two samples with set_calibration().
#pragma once

#include <array>
#include <cstdint>

#include "calib/electrical.hpp"
#include "calib/field_angle_tracker.hpp"
#include "calib/harmonic_fit.hpp"
#include "calib/types.hpp"

namespace agw::calib {

struct AngleProcessorConfig {
  double vcc_v = 3.3;
  // health
  double radius_min = 0.6;  ///< iC-TW28-like band around the calibrated radius
  double radius_max = 1.2;
  double offset_drift_limit_v = 0.05;
  double offset_time_constant_s = 0.5;
  double hall_tolerance_deg = 45.0;
  std::uint32_t hall_mismatch_samples = 4;
  double rail_margin_fraction = 0.02;
  double diag_band_low_fraction = 0.1;
  double diag_band_high_fraction = 0.9;
  double stuck_timeout_s = 0.05;
  double stuck_epsilon_v = 0.0;
  // tracking
  double velocity_bandwidth_hz = 20.0;
  double max_gap_s = 0.01;  ///< longer sample gaps relock the 360° extension
  bool use_quadrant_counter = true;
};

/// Monotonic counters (never reset except by reset()).
struct AngleProcessorCounters {
  std::uint64_t samples = 0;
  std::uint64_t invalid_samples = 0;
  std::uint64_t relocks = 0;  ///< 360° extension retaken from Hall / counter
  std::uint64_t hall_mismatch_samples = 0;
  std::uint64_t counter_corrections = 0;  ///< quadrant counter overruled continuity
  std::uint64_t calibration_swaps = 0;
};

class AngleProcessor {
 public:
  explicit AngleProcessor(const Calibration& calibration = {},
                          const AngleProcessorConfig& config = {}) noexcept;

  /// Processes the next sample (t_s increasing). Fast path: polynomial atan2, recurrence.
  AngleOutput process(const Sample& s) noexcept;

  /// The same contract computed with std::atan2 and one std::sin/std::cos per harmonic — the
  /// reference for tests and the naive baseline of the benchmark. Do not mix with process()
  /// on one instance.
  AngleOutput process_reference(const Sample& s) noexcept;

  /// Installs a new calibration before the next sample. Keeps the tracking state: the position
  /// continues within ±180° of the last one (turns change by at most one, and only if the new
  /// zero/direction moves the angle across 0°), the velocity carries on, the online offset
  /// estimate restarts. An invalid electrical part (is_valid() false) is replaced by defaults
  /// and the output flagged kNotCalibrated.
  void set_calibration(const Calibration& calibration) noexcept;
  [[nodiscard]] const Calibration& calibration() const noexcept { return calibration_; }

  /// Forgets all tracking state (next sample starts at a position in [0, 360)) and counters.
  void reset() noexcept;

  /// θm of the last valid sample: electrically corrected 360° field angle, before mechanical
  /// correction, zero and direction, in [0, 360) — what a ReferencePoint needs.
  [[nodiscard]] double measured_deg() const noexcept { return measured_deg_; }

  [[nodiscard]] const AngleProcessorCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const AngleProcessorConfig& config() const noexcept { return config_; }

 private:
  template <bool kReference>
  AngleOutput run(const Sample& s) noexcept;
  void prepare_calibration() noexcept;
  void solve_offset() noexcept;
  [[nodiscard]] double mechanical_error_reference(double theta_deg) const noexcept;

  AngleProcessorConfig config_;
  Calibration calibration_{};
  ElectricalCorrection electrical_{};
  FieldAngleTracker tracker_;
  AngleProcessorCounters counters_{};

  // prepared mechanical correction: dense coefficient arrays indexed by order
  unsigned max_order_ = 0;
  std::array<double, kMaxHarmonicOrder + 1> cos_by_order_{};
  std::array<double, kMaxHarmonicOrder + 1> sin_by_order_{};

  // user mapping
  double direction_ = 1.0;
  double zero_deg_ = 0.0;
  double user_turn_offset_deg_ = 0.0;  // 360·m so that the first position is in [0, 360)
  bool user_offset_set_ = false;
  bool rebase_user_ = false;  // after a swap: keep the position continuous

  // tracking filter (type-2 PLL on θc)
  bool pll_init_ = false;
  bool pll_rebase_ = false;
  double pll_pos_ = 0.0, pll_vel_ = 0.0;
  double last_t_ = 0.0;
  bool has_last_t_ = false;

  // online offset estimate (exponentially weighted moments of the corrected point)
  double m_w_ = 0.0, m_x_ = 0.0, m_y_ = 0.0, m_xx_ = 0.0, m_xy_ = 0.0, m_yy_ = 0.0;
  double m_xz_ = 0.0, m_yz_ = 0.0, m_z_ = 0.0;
  double drift_sin_v_ = 0.0, drift_cos_v_ = 0.0;  // last estimate, volts
  double amp_sin_ = 1.0, amp_cos_ = 1.0, cos_beta_ = 1.0, sin_beta_ = 0.0;
  double rail_lo_v_ = 0.0, rail_hi_v_ = 0.0, diag_lo_v_ = 0.0, diag_hi_v_ = 0.0;
  double pll_wn_ = 0.0, offset_inv_tau_ = 0.0;
  std::uint32_t hall_mismatch_samples_ = 1;
  std::uint32_t offset_solve_countdown_ = 0;
  std::uint32_t offset_decimation_ = 0;
  double offset_dt_acc_ = 0.0;

  // stuck detection
  std::array<double, 4> last_raw_{};
  bool has_last_raw_ = false;
  double last_raw_t_ = 0.0;
  double stuck_since_t_ = 0.0;
  bool stuck_run_ = false;

  std::uint32_t hall_bad_run_ = 0;

  // last valid output (held while invalid)
  AngleOutput last_{};
  double measured_deg_ = 0.0;
};

}  // namespace agw::calib
