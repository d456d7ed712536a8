// calib/sim/src/scenario.cpp — validation of a Scenario: every field finite and in its range,
// windows in order. Messages name the field as it is spelled in a scenario file.
#include "calib/sim/scenario.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>

namespace agw::calib::sim {
namespace {

using Result = std::expected<void, ScenarioError>;

std::unexpected<ScenarioError> fail(std::string field, std::string message) {
  return std::unexpected(ScenarioError{std::move(field), std::move(message)});
}

/// value must be finite and in [lo, hi].
Result in_range(std::string_view field, double value, double lo, double hi) {
  if (!std::isfinite(value)) return fail(std::string(field), "must be a finite number");
  if (value < lo || value > hi)
    return fail(std::string(field), fmt::format("{} is out of range [{}, {}]", value, lo, hi));
  return {};
}

/// value must be finite and > 0 and ≤ hi.
Result positive(std::string_view field, double value, double hi) {
  if (!std::isfinite(value)) return fail(std::string(field), "must be a finite number");
  if (!(value > 0.0) || value > hi)
    return fail(std::string(field), fmt::format("{} is out of range (0, {}]", value, hi));
  return {};
}

#define AGW_CHECK(expr)          \
  do {                           \
    if (auto r_ = (expr); !r_) { \
      return r_;                 \
    }                            \
  } while (false)

constexpr double kMaxDuration = 1e6;  // s
constexpr double kMaxSpeed = 1e6;     // deg/s (≈ 166 000 rpm)

Result validate_segment(const std::string& f, const MotionSegment& segment) {
  struct Visitor {
    const std::string& f;
    Result operator()(const ConstantSpeed& m) const {
      AGW_CHECK(positive(f + ".duration_s", m.duration_s, kMaxDuration));
      return in_range(f + ".speed_dps", m.speed_dps, -kMaxSpeed, kMaxSpeed);
    }
    Result operator()(const Sweep& m) const {
      AGW_CHECK(positive(f + ".amplitude_deg", m.amplitude_deg, 1e7));
      AGW_CHECK(positive(f + ".period_s", m.period_s, kMaxDuration));
      AGW_CHECK(positive(f + ".cycles", m.cycles, 1e6));
      const double peak = (m.shape == SweepShape::kSine ? 2.0 * std::numbers::pi : 4.0) *
                          m.amplitude_deg / m.period_s;
      if (peak > kMaxSpeed)
        return fail(f + ".period_s",
                    fmt::format("peak speed {} deg/s exceeds {} deg/s", peak, kMaxSpeed));
      return positive(f + ".duration_s", m.period_s * m.cycles, kMaxDuration);
    }
    Result operator()(const RandomMotion& m) const {
      AGW_CHECK(positive(f + ".duration_s", m.duration_s, kMaxDuration));
      AGW_CHECK(positive(f + ".max_speed_dps", m.max_speed_dps, kMaxSpeed));
      return positive(f + ".bandwidth_hz", m.bandwidth_hz, 1000.0);
    }
    Result operator()(const Stairs& m) const {
      if (m.steps < 1 || m.steps > 1000000)
        return fail(f + ".steps", fmt::format("{} is out of range [1, 1000000]", m.steps));
      AGW_CHECK(in_range(f + ".step_deg", m.step_deg, -1e6, 1e6));
      AGW_CHECK(in_range(f + ".hold_s", m.hold_s, 0.0, kMaxDuration));
      AGW_CHECK(in_range(f + ".move_s", m.move_s, 0.0, kMaxDuration));
      if (!(m.hold_s + m.move_s > 0.0)) return fail(f + ".hold_s", "hold_s + move_s must be > 0");
      return positive(f + ".duration_s", m.steps * (m.hold_s + m.move_s), kMaxDuration);
    }
    Result operator()(const Hold& m) const {
      return positive(f + ".duration_s", m.duration_s, kMaxDuration);
    }
    Result operator()(const Drive& m) const {
      AGW_CHECK(positive(f + ".duration_s", m.duration_s, kMaxDuration));
      AGW_CHECK(in_range(f + ".start_speed_dps", m.start_speed_dps, -kMaxSpeed, kMaxSpeed));
      AGW_CHECK(in_range(f + ".end_speed_dps", m.end_speed_dps, -kMaxSpeed, kMaxSpeed));
      if (m.ripple.size() > 8)
        return fail(f + ".ripple", fmt::format("{} ripple tones, at most 8", m.ripple.size()));
      double total = 0.0;
      for (std::size_t i = 0; i < m.ripple.size(); ++i) {
        const SpeedRipple& r = m.ripple[i];
        const std::string g = fmt::format("{}.ripple[{}]", f, i);
        AGW_CHECK(in_range(g + ".fraction", r.fraction, -0.9, 0.9));
        AGW_CHECK(in_range(g + ".frequency_hz", r.frequency_hz, 0.0, 1e5));
        AGW_CHECK(in_range(g + ".order", r.order, 0.0, 1000.0));
        AGW_CHECK(in_range(g + ".phase_deg", r.phase_deg, -360.0, 360.0));
        if ((r.frequency_hz > 0.0) == (r.order > 0.0))
          return fail(g, "give exactly one of frequency_hz and order (> 0)");
        total += std::fabs(r.fraction);
      }
      if (total >= 0.9)
        return fail(f + ".ripple", fmt::format("ripple fractions add up to {} (must stay below "
                                               "0.9: the speed would stop or reverse)",
                                               total));
      return {};
    }
    Result operator()(const HandTurned& m) const {
      AGW_CHECK(positive(f + ".duration_s", m.duration_s, kMaxDuration));
      AGW_CHECK(in_range(f + ".mean_speed_dps", m.mean_speed_dps, -kMaxSpeed, kMaxSpeed));
      AGW_CHECK(in_range(f + ".variation", m.variation, 0.0, 0.9));
      return positive(f + ".period_s", m.period_s, kMaxDuration);
    }
  };
  return std::visit(Visitor{f}, segment);
}

Result validate_fault(const std::string& f, const Fault& fault) {
  AGW_CHECK(in_range(f + ".start_s", fault.start_s, 0.0, std::numeric_limits<double>::max()));
  if (std::isnan(fault.end_s) || !(fault.end_s > fault.start_s))
    return fail(f + ".end_s", fmt::format("must be greater than start_s ({})", fault.start_s));
  struct Visitor {
    const std::string& f;
    Result operator()(const RadiusCollapse& a) const {
      return in_range(f + ".scale", a.scale, 0.0, 10.0);
    }
    Result operator()(const OffsetFault& a) const {
      AGW_CHECK(in_range(f + ".sin_v", a.sin_v, -10.0, 10.0));
      AGW_CHECK(in_range(f + ".cos_v", a.cos_v, -10.0, 10.0));
      AGW_CHECK(in_range(f + ".sin_v_per_s", a.sin_v_per_s, -10.0, 10.0));
      return in_range(f + ".cos_v_per_s", a.cos_v_per_s, -10.0, 10.0);
    }
    Result operator()(const HallFault& a) const {
      return in_range(f + ".shift_deg", a.shift_deg, -360.0, 360.0);
    }
    Result operator()(const StuckSignal&) const { return {}; }
    Result operator()(const DiagnosticBandFault&) const { return {}; }
    Result operator()(const Saturation&) const { return {}; }
  };
  return std::visit(Visitor{f}, fault.action);
}

}  // namespace

double segment_duration_s(const MotionSegment& segment) {
  struct Visitor {
    double operator()(const ConstantSpeed& m) const { return m.duration_s; }
    double operator()(const Sweep& m) const { return m.period_s * m.cycles; }
    double operator()(const RandomMotion& m) const { return m.duration_s; }
    double operator()(const Stairs& m) const { return m.steps * (m.hold_s + m.move_s); }
    double operator()(const Hold& m) const { return m.duration_s; }
    double operator()(const Drive& m) const { return m.duration_s; }
    double operator()(const HandTurned& m) const { return m.duration_s; }
  };
  return std::visit(Visitor{}, segment);
}

double motion_duration_s(const MotionPlan& plan) {
  double total = 0.0;
  for (const auto& segment : plan.segments)
    total += segment_duration_s(segment);
  return total;
}

std::expected<void, ScenarioError> validate(const Scenario& sc) {
  AGW_CHECK(positive("sample_rate_hz", sc.sample_rate_hz, 1e6));

  const auto& m = sc.sensor.magnet;
  AGW_CHECK(positive("magnet.field_x_mT", m.field_x_mT, 1000.0));
  AGW_CHECK(positive("magnet.field_y_mT", m.field_y_mT, 1000.0));
  AGW_CHECK(in_range("magnet.eccentricity_deg", m.eccentricity_deg, -10.0, 10.0));
  AGW_CHECK(in_range("magnet.eccentricity_phase_deg", m.eccentricity_phase_deg, -360.0, 360.0));
  AGW_CHECK(in_range("magnet.mount_offset_deg", m.mount_offset_deg, -360.0, 360.0));

  const auto& b = sc.sensor.bridge;
  AGW_CHECK(in_range("bridge.vcc_v", b.vcc_v, 1.0, 6.0));
  AGW_CHECK(positive("bridge.agc_ratio", b.agc_ratio, 1.0));
  AGW_CHECK(in_range("bridge.offset_sin_v", b.offset_sin_v, -b.vcc_v / 2, b.vcc_v / 2));
  AGW_CHECK(in_range("bridge.offset_cos_v", b.offset_cos_v, -b.vcc_v / 2, b.vcc_v / 2));
  AGW_CHECK(in_range("bridge.amplitude_mismatch", b.amplitude_mismatch, -0.5, 0.5));
  AGW_CHECK(in_range("bridge.beta_deg", b.beta_deg, -45.0, 45.0));
  AGW_CHECK(in_range("bridge.harmonic3", b.harmonic3, -0.1, 0.1));
  AGW_CHECK(in_range("bridge.offset_drift_sin_v_per_s", b.offset_drift_sin_v_per_s, -1.0, 1.0));
  AGW_CHECK(in_range("bridge.offset_drift_cos_v_per_s", b.offset_drift_cos_v_per_s, -1.0, 1.0));
  AGW_CHECK(in_range("bridge.noise_rms_v", b.noise_rms_v, 0.0, 0.1 * b.vcc_v));
  if (b.adc_bits > 24)
    return fail("bridge.adc_bits", fmt::format("{} is out of range [0, 24]", b.adc_bits));
  AGW_CHECK(positive("bridge.adc_ref_v", b.adc_ref_v, 10.0));

  const auto& h = sc.sensor.hall;
  AGW_CHECK(in_range("hall.misalignment_deg", h.misalignment_deg, -180.0, 180.0));
  AGW_CHECK(in_range("hall.hysteresis_deg", h.hysteresis_deg, 0.0, 44.0));

  const auto& c = sc.sensor.counter;
  if (c.initial < -1024 || c.initial > 1023)
    return fail("counter.initial", fmt::format("{} is out of range [-1024, 1023]", c.initial));

  AGW_CHECK(in_range("motion.start_deg", sc.motion.start_deg, -1e7, 1e7));
  if (sc.motion.segments.empty()) return fail("motion.segments", "needs at least one segment");
  for (std::size_t i = 0; i < sc.motion.segments.size(); ++i)
    AGW_CHECK(validate_segment(fmt::format("motion.segments[{}]", i), sc.motion.segments[i]));
  if (motion_duration_s(sc.motion) > kMaxDuration)
    return fail("motion", fmt::format("total duration exceeds {} s", kMaxDuration));

  for (std::size_t i = 0; i < sc.faults.size(); ++i)
    AGW_CHECK(validate_fault(fmt::format("faults[{}]", i), sc.faults[i]));

  double previous_end = 0.0;
  for (std::size_t i = 0; i < sc.sleep.size(); ++i) {
    const auto& w = sc.sleep[i];
    const std::string f = fmt::format("sleep[{}]", i);
    if (!c.enabled) return fail(f, "sleep windows need counter.enabled = true (TMAG6181)");
    AGW_CHECK(in_range(f + ".start_s", w.start_s, previous_end, kMaxDuration));
    if (!std::isfinite(w.end_s) || !(w.end_s > w.start_s) || w.end_s > kMaxDuration)
      return fail(f + ".end_s", fmt::format("must be finite, greater than start_s ({}) and ≤ {}",
                                            w.start_s, kMaxDuration));
    if (w.mode == SleepMode::kFixedInterval)
      AGW_CHECK(in_range(f + ".interval_s", w.interval_s, 1e-5, 10.0));
    previous_end = w.end_s;
  }
  return {};
}

#undef AGW_CHECK

}  // namespace agw::calib::sim
