// Black-box tests of the run-time path (AngleProcessor): 360° extension and turns at speed with
// misaligned Hall latches (acceptance 3), each health flag raised by a simulated fault and not
// raised without one, velocity, calibration swap, direction/zero, the libm reference.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "calib/angle_processor.hpp"
#include "calib/calibrate.hpp"
#include "calib/tests/support.hpp"

namespace agw::calib {
namespace {

// The app-note sensor calibrated the product's way (ellipse + harmonics 1–8, constant speed).
const Calibration& app_note_calibration() {
  static const Calibration cal = [] {
    const test::Run r = test::run("app-note");
    CalibrationRequest req;
    req.mechanical = MechanicalCorrection::kHarmonic;
    const auto c = calibrate(r.samples, req);
    EXPECT_TRUE(c.has_value());
    return c ? c->calibration : Calibration{};
  }();
  return cal;
}

struct TurnCheck {
  std::size_t samples = 0, invalid = 0, flips = 0, turn_errors = 0;
  double worst_deg = 0.0;  ///< max |position − shaft − c|
};

// Position must follow the shaft up to one constant c (set by the first sample) everywhere; a
// 180° flip or a lost turn shows as ≥ 90° of error. Turns must be floor((shaft + c)/360),
// except within 1° of a turn boundary (where the residual error may decide either way).
TurnCheck check_turns(const test::Run& r, const Calibration& cal,
                      const AngleProcessorConfig& cfg = {}) {
  AngleProcessor p(cal, cfg);
  TurnCheck tc;
  double c = 0.0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const AngleOutput o = p.process(r.samples[i]);
    ++tc.samples;
    if (!o.valid) {
      ++tc.invalid;
      continue;
    }
    const double e = o.position_deg - r.truth[i].shaft_deg;
    if (i == 0) c = e;
    const double d = std::fabs(e - c);
    tc.worst_deg = std::fmax(tc.worst_deg, d);
    if (d > 90.0) ++tc.flips;
    const double ideal = r.truth[i].shaft_deg + c;
    const double frac = ideal / 360.0 - std::floor(ideal / 360.0);
    if (frac > 1.0 / 360.0 && frac < 359.0 / 360.0 &&
        o.turns != static_cast<std::int32_t>(std::floor(ideal / 360.0))) {
      ++tc.turn_errors;
    }
    if (std::floor(o.position_deg / 360.0) != o.turns) ++tc.turn_errors;  // contract
  }
  return tc;
}

// ---- acceptance 3 ---------------------------------------------------------------------------

class FastTurns : public ::testing::TestWithParam<double> {};

TEST_P(FastTurns, NoFlipsExactTurnsWithAndWithoutCounter) {
  // ±20 turns at 6000 rpm (36 000 °/s), 20 kHz, instant reversals, 3° Hall hysteresis, Hall
  // misalignment swept over ±40°. The calibrated angle error is ≈ 0.01° RMS; 0.1° allows the
  // noise peaks. Every sample must be valid.
  const double mis = GetParam();
  for (const char* name : {"fast-6000rpm", "fast-6000rpm-tmag6181"}) {
    sim::Scenario sc = test::named(name);
    sc.sensor.hall.misalignment_deg = mis;
    const test::Run r = test::run(sc);
    for (bool use_counter : {true, false}) {
      AngleProcessorConfig cfg;
      cfg.use_quadrant_counter = use_counter;
      const TurnCheck tc = check_turns(r, app_note_calibration(), cfg);
      SCOPED_TRACE(::testing::Message()
                   << name << " misalignment " << mis << " counter " << use_counter);
      EXPECT_EQ(tc.invalid, 0u);
      EXPECT_EQ(tc.flips, 0u);
      EXPECT_EQ(tc.turn_errors, 0u);
      EXPECT_LT(tc.worst_deg, 0.1);
      EXPECT_EQ(tc.samples, r.samples.size());
    }
  }
}

INSTANTIATE_TEST_SUITE_P(HallMisalignment, FastTurns,
                         ::testing::Values(-40.0, -35.0, -30.0, -25.0, -20.0, -15.0, -10.0, -5.0,
                                           0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0));

TEST(AngleProcessor, TurnsAreRightFromTheFirstSampleWhateverTheStart) {
  // Lock at power-up from the Hall bits: start at every 7.5° around the circle, 40° misaligned.
  for (double start = 0.0; start < 360.0; start += 7.5) {
    sim::Scenario sc = test::named("app-note");
    sc.sensor.hall.misalignment_deg = 40.0;
    sc.motion.start_deg = start;
    sc.motion.segments = {sim::ConstantSpeed{0.05, -360.0}};
    const test::Run r = test::run(sc);
    AngleProcessor p(app_note_calibration());
    const AngleOutput o = p.process(r.samples[0]);
    // The calibration's zero is arbitrary (constant speed), so compare with the same
    // processor's reading of a 40°-aligned twin: the two must agree, not be 180° apart.
    sc.sensor.hall.misalignment_deg = 0.0;
    const test::Run r0 = test::run(sc);
    AngleProcessor p0(app_note_calibration());
    const AngleOutput o0 = p0.process(r0.samples[0]);
    EXPECT_NEAR(test::wrap180(o.angle_deg - o0.angle_deg), 0.0, 0.1) << "start " << start;
  }
}

TEST(AngleProcessor, CounterKeepsTurnsThroughSleepWhenSpeedChanges) {
  // TMAG6181 asleep (low-power mode) for 2 s while the shaft slows from 360 to 180 °/s: after
  // waking, the turn comes from the counter; a prediction from the old speed would be one turn
  // off (that is what the TMAG6180 mode does, and the test shows it).
  sim::Scenario sc = test::named("tmag6181-sleep");
  sc.motion.segments = {sim::ConstantSpeed{1.0, 360.0}, sim::ConstantSpeed{2.0, 180.0},
                        sim::ConstantSpeed{1.0, 180.0}};
  const test::Run r = test::run(sc);
  auto error_after_wake = [&](bool use_counter) {
    AngleProcessorConfig cfg;
    cfg.use_quadrant_counter = use_counter;
    AngleProcessor p(app_note_calibration(), cfg);
    double c = 0.0, worst = 0.0;
    for (std::size_t i = 0; i < r.samples.size(); ++i) {
      const AngleOutput o = p.process(r.samples[i]);
      const double e = o.position_deg - r.truth[i].shaft_deg;
      if (i == 0) c = e;
      if (r.samples[i].t_s >= 3.0) worst = std::fmax(worst, std::fabs(e - c));
    }
    return worst;
  };
  EXPECT_LT(error_after_wake(true), 0.1);
  EXPECT_NEAR(error_after_wake(false), 360.0, 1.0);
}

// ---- health flags: one scenario raises each, one must not --------------------------------

struct FlagStats {
  std::size_t in_window = 0, in_window_set = 0, outside_set = 0, outside = 0;
  std::size_t invalid_in_window = 0;
};

// Counts the flag inside [from, to) and outside [0, before) ∪ [after, end).
FlagStats flag_stats(std::string_view scenario, std::uint32_t flag, double from, double to,
                     double before, double after, const Calibration& cal) {
  const test::Run r = test::run(scenario);
  AngleProcessor p(cal);
  FlagStats f;
  for (const Sample& s : r.samples) {
    const AngleOutput o = p.process(s);
    const bool set = (o.flags & flag) != 0;
    if (s.t_s >= from && s.t_s < to) {
      ++f.in_window;
      f.in_window_set += set;
      f.invalid_in_window += !o.valid;
    } else if (s.t_s < before || s.t_s >= after) {
      ++f.outside;
      f.outside_set += set;
    }
  }
  return f;
}

TEST(HealthFlags, NoFlagsOnHealthySensors) {
  // The "must not" half of every flag: healthy runs (incl. 40° Hall misalignment, held steps
  // with noise, random motion, fast reversals) never raise any flag.
  for (const char* name :
       {"app-note", "app-note-eval", "hall-misaligned-40", "stairs", "random", "fast-6000rpm"}) {
    const test::Run r = test::run(name);
    AngleProcessor p(app_note_calibration());
    std::uint32_t seen = 0;
    std::size_t invalid = 0;
    for (const Sample& s : r.samples) {
      const AngleOutput o = p.process(s);
      seen |= o.flags;
      invalid += !o.valid;
    }
    EXPECT_EQ(seen, 0u) << name;
    EXPECT_EQ(invalid, 0u) << name;
  }
}

TEST(HealthFlags, RadiusOutOfRange) {
  // AGC fault in [2, 4): amplitudes at 30 % < 60 %. Immediate, and gone right after.
  const FlagStats f = flag_stats("fault-radius-collapse", health::kRadiusOutOfRange, 2.0, 4.0, 2.0,
                                 4.0, app_note_calibration());
  EXPECT_EQ(f.in_window_set, f.in_window);
  EXPECT_EQ(f.invalid_in_window, f.in_window);
  EXPECT_EQ(f.outside_set, 0u);
  EXPECT_GT(f.outside, 0u);
}

TEST(HealthFlags, RadiusLimitsAreConfigurable) {
  AngleProcessorConfig cfg;
  cfg.radius_min = 0.2;  // the 30 % collapse is now inside the band
  const test::Run r = test::run("fault-radius-collapse");
  AngleProcessor p(app_note_calibration(), cfg);
  std::uint32_t seen = 0;
  for (const Sample& s : r.samples)
    seen |= p.process(s).flags;
  EXPECT_EQ(seen & health::kRadiusOutOfRange, 0u);
}

TEST(HealthFlags, OffsetDriftFromAStep) {
  // +100 / −80 mV offset step in [2, 4), limit 50 mV, estimator time constant 0.5 s at 1 turn/s:
  // set within 1 s of the step, all through [3, 4); clear before it and again 1.5 s after it.
  const FlagStats f = flag_stats("fault-offset-step", health::kOffsetDrift, 3.0, 4.0, 2.0, 5.5,
                                 app_note_calibration());
  EXPECT_EQ(f.in_window_set, f.in_window);
  EXPECT_EQ(f.outside_set, 0u);
  // The estimate itself: ±10 mV of the step at the end of the window.
  const test::Run r = test::run("fault-offset-step");
  AngleProcessor p(app_note_calibration());
  AngleOutput at_end{};
  for (const Sample& s : r.samples) {
    const AngleOutput o = p.process(s);
    if (s.t_s < 3.99) at_end = o;
  }
  EXPECT_NEAR(at_end.offset_drift_sin_v, 0.100, 0.010);
  EXPECT_NEAR(at_end.offset_drift_cos_v, -0.080, 0.010);
}

TEST(HealthFlags, OffsetDriftFromARamp) {
  // sin offset ramps at 100 mV/s from t = 2: crosses 50 mV at 2.5 s; with the estimator's lag
  // (≈ τ = 0.5 s) set by 3.5 s at the latest, never before 2.5 s.
  const FlagStats f = flag_stats("fault-offset-drift", health::kOffsetDrift, 3.5, 4.0, 2.5, 1e9,
                                 app_note_calibration());
  EXPECT_EQ(f.in_window_set, f.in_window);
  EXPECT_EQ(f.outside_set, 0u);
}

TEST(HealthFlags, OffsetWithinTheLimitIsNoDrift) {
  // A 20 mV step (below the 50 mV limit) must not raise it.
  sim::Scenario sc = test::named("fault-offset-step");
  sc.faults[0].action = sim::OffsetFault{0.020, -0.020, 0.0, 0.0};
  const test::Run r = test::run(sc);
  AngleProcessor p(app_note_calibration());
  std::uint32_t seen = 0;
  for (const Sample& s : r.samples)
    seen |= p.process(s).flags;
  EXPECT_EQ(seen, 0u);
}

void expect_hall_fault_flagged_without_flip(std::string_view name) {
  // The flag comes in the fault window only, and the angle never flips: continuity wins.
  const test::Run r = test::run(name);
  AngleProcessor p(app_note_calibration());
  std::size_t set_in = 0, set_out = 0;
  double c = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const AngleOutput o = p.process(r.samples[i]);
    const bool set = (o.flags & health::kHallMismatch) != 0;
    const double t = r.samples[i].t_s;
    if (t >= 2.0 && t < 4.0) {
      set_in += set;
    } else {
      set_out += set;
    }
    const double e = o.position_deg - r.truth[i].shaft_deg;
    if (i == 0) c = e;
    worst = std::fmax(worst, std::fabs(e - c));
  }
  EXPECT_GT(set_in, 1000u) << name;  // a large part of the window (2 s = 20 000 samples)
  EXPECT_EQ(set_out, 0u) << name;
  EXPECT_LT(worst, 0.1) << name;
}

TEST(HealthFlags, HallMismatchStuckLatch) {
  expect_hall_fault_flagged_without_flip("fault-hall-stuck");
}
TEST(HealthFlags, HallMismatchShiftedLatches) {
  expect_hall_fault_flagged_without_flip("fault-hall-shifted");
}

TEST(HealthFlags, Saturated) {
  const FlagStats f = flag_stats("fault-saturation", health::kSaturated, 2.0, 4.0, 2.0, 4.0,
                                 app_note_calibration());
  EXPECT_EQ(f.in_window_set, f.in_window);
  EXPECT_EQ(f.invalid_in_window, f.in_window);
  EXPECT_EQ(f.outside_set, 0u);
  // A rail is not the diagnostic band.
  const FlagStats d = flag_stats("fault-saturation", health::kDiagnosticBand, 2.0, 4.0, 2.0, 4.0,
                                 app_note_calibration());
  EXPECT_EQ(d.in_window_set, 0u);
}

TEST(HealthFlags, DiagnosticBand) {
  const FlagStats f = flag_stats("fault-diagnostic-band", health::kDiagnosticBand, 2.0, 4.0, 2.0,
                                 4.0, app_note_calibration());
  EXPECT_EQ(f.in_window_set, f.in_window);
  EXPECT_EQ(f.invalid_in_window, f.in_window);
  EXPECT_EQ(f.outside_set, 0u);
  const FlagStats s = flag_stats("fault-diagnostic-band", health::kSaturated, 2.0, 4.0, 2.0, 4.0,
                                 app_note_calibration());
  EXPECT_EQ(s.in_window_set, 0u);
}

TEST(HealthFlags, SignalStuck) {
  // Outputs frozen in [2, 4): flagged once frozen for 50 ms (the time-out), until 4 s.
  const FlagStats f = flag_stats("fault-stuck-signal", health::kSignalStuck, 2.06, 4.0, 2.0, 4.0,
                                 app_note_calibration());
  EXPECT_EQ(f.in_window_set, f.in_window);
  EXPECT_EQ(f.invalid_in_window, f.in_window);
  EXPECT_EQ(f.outside_set, 0u);
  // Before the time-out it is not (yet) stuck.
  const FlagStats early = flag_stats("fault-stuck-signal", health::kSignalStuck, 2.0, 2.04, 2.0,
                                     4.0, app_note_calibration());
  EXPECT_EQ(early.in_window_set, 0u);
}

TEST(HealthFlags, NotCalibrated) {
  const test::Run r = test::run("app-note");
  AngleProcessor raw;  // defaults
  AngleProcessor cal(app_note_calibration());
  for (std::size_t i = 0; i < 100; ++i) {
    EXPECT_NE(raw.process(r.samples[i]).flags & health::kNotCalibrated, 0u);
    EXPECT_EQ(cal.process(r.samples[i]).flags & health::kNotCalibrated, 0u);
  }
  // An unusable calibration is replaced by defaults and flagged.
  Calibration bad = app_note_calibration();
  bad.electrical.amplitude_cos = -1.0;
  AngleProcessor b(bad);
  EXPECT_NE(b.process(r.samples[0]).flags & health::kNotCalibrated, 0u);
  EXPECT_FALSE(b.calibration().calibrated);
}

TEST(HealthFlags, ValuesAreHeldWhileInvalid) {
  const test::Run r = test::run("fault-diagnostic-band");
  AngleProcessor p(app_note_calibration());
  AngleOutput before{};
  for (const Sample& s : r.samples) {
    const AngleOutput o = p.process(s);
    if (s.t_s < 2.0) before = o;
    if (s.t_s >= 2.0 && s.t_s < 4.0) {
      ASSERT_FALSE(o.valid);
      ASSERT_EQ(o.angle_deg, before.angle_deg);
      ASSERT_EQ(o.position_deg, before.position_deg);
      ASSERT_EQ(o.t_s, s.t_s);
    }
  }
}

// ---- velocity, swap, direction, reference ----------------------------------------------------

TEST(AngleProcessor, VelocityTracksConstantSpeedAndSweeps) {
  {
    const test::Run r = test::run("app-note");
    AngleProcessor p(app_note_calibration());
    double worst = 0.0;
    for (const Sample& s : r.samples) {
      const AngleOutput o = p.process(s);
      if (s.t_s > 0.5) worst = std::fmax(worst, std::fabs(o.velocity_dps - 360.0));
    }
    // 20 Hz PLL on ≈ 0.01° position noise at 10 kHz: σ ≈ 0.15 °/s; 1 °/s is > 6σ.
    EXPECT_LT(worst, 1.0);
  }
  {
    // Sine sweeps: peak acceleration a = (2π/6 s)²·1080° ≈ 1184 °/s²; a type-2 loop lags by
    // 2ζ·a/ωn ≈ 13 °/s at 20 Hz; allow that plus 2 °/s of noise.
    const test::Run r = test::run("app-note-eval");
    AngleProcessor p(app_note_calibration());
    double worst = 0.0;
    for (std::size_t i = 0; i < r.samples.size(); ++i) {
      const AngleOutput o = p.process(r.samples[i]);
      if (r.samples[i].t_s > 0.5) {
        worst = std::fmax(worst, std::fabs(o.velocity_dps - r.truth[i].shaft_velocity_dps));
      }
    }
    EXPECT_LT(worst, 15.0);
    EXPECT_GT(worst, 5.0);  // the lag is real: a raw difference would not show it
  }
}

TEST(AngleProcessor, SwapKeepsPositionContinuous) {
  const test::Run r = test::run("app-note-eval");
  Calibration electrical_only = app_note_calibration();
  electrical_only.mechanical = MechanicalCorrection::kNone;
  Calibration zeroed = app_note_calibration();
  zeroed.zero_offset_deg = 100.0;
  AngleProcessor p(electrical_only);
  AngleProcessor ref(app_note_calibration());
  AngleOutput last{}, last_ref{};
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    if (i == 30000) p.set_calibration(app_note_calibration());  // mechanical correction on
    if (i == 60000) p.set_calibration(zeroed);                  // zero moves by 100°
    const AngleOutput o = p.process(r.samples[i]);
    const AngleOutput o_ref = ref.process(r.samples[i]);
    if (i == 30000) {
      // The harmonic correction changes the angle by ≤ 3.3°; turns continue.
      EXPECT_LT(std::fabs(o.position_deg - last.position_deg), 4.0);
      EXPECT_LE(std::abs(o.turns - last.turns), 1);
      EXPECT_NEAR(o.velocity_dps, last.velocity_dps, 20.0);  // no velocity kick from the swap
    }
    if (i > 30000 && i < 60000) {
      EXPECT_NEAR(test::wrap180(o.angle_deg - o_ref.angle_deg), 0.0, 1e-9);
    }
    if (i == 60000) {
      EXPECT_LE(std::fabs(o.position_deg - last.position_deg), 180.0);
    }
    if (i > 60000) {
      EXPECT_NEAR(test::wrap180(o.angle_deg - (o_ref.angle_deg - 100.0)), 0.0, 1e-9);
      // Continuous afterwards: both positions move together.
      EXPECT_NEAR(o.position_deg - last.position_deg, o_ref.position_deg - last_ref.position_deg,
                  1e-9);
    }
    last = o;
    last_ref = o_ref;
  }
  EXPECT_EQ(p.counters().calibration_swaps, 2u);
}

TEST(AngleProcessor, DirectionAndZero) {
  const test::Run r = test::run("app-note-eval");
  Calibration cw = app_note_calibration();
  cw.direction = -1;
  cw.zero_offset_deg = 10.0;
  AngleProcessor pos(app_note_calibration()), neg(cw);
  double last_pos = 0.0, last_neg = 0.0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const AngleOutput a = pos.process(r.samples[i]);
    const AngleOutput b = neg.process(r.samples[i]);
    ASSERT_NEAR(test::wrap180(b.angle_deg - (-a.angle_deg - 10.0)), 0.0, 1e-9);
    ASSERT_GE(b.angle_deg, 0.0);
    ASSERT_LT(b.angle_deg, 360.0);
    if (i > 0) {
      ASSERT_NEAR(b.position_deg - last_neg, -(a.position_deg - last_pos), 1e-9);
    }
    ASSERT_NEAR(b.velocity_dps, -a.velocity_dps, 1e-9);
    last_pos = a.position_deg;
    last_neg = b.position_deg;
  }
}

TEST(AngleProcessor, FirstPositionIsInTheFirstTurn) {
  const test::Run r = test::run("app-note-eval");
  Calibration c = app_note_calibration();
  c.zero_offset_deg = 359.0;
  AngleProcessor p(c);
  const AngleOutput o = p.process(r.samples[0]);
  EXPECT_EQ(o.turns, 0);
  EXPECT_GE(o.position_deg, 0.0);
  EXPECT_LT(o.position_deg, 360.0);
  EXPECT_EQ(o.position_deg, o.angle_deg);
}

TEST(AngleProcessor, FastPathMatchesTheLibmReference) {
  // Fast atan2 (≤ 4e-8 rad → 1.1e-6° mechanical) and the half-angle recurrence vs std::atan2
  // and per-harmonic std::sin/cos: the angles agree within 1e-5° (coefficients up to 3° add
  // their rounding), for harmonics and tables.
  const test::Run r = test::run("app-note-eval");
  Calibration table = app_note_calibration();
  {
    const test::Run cal = test::run("app-note");
    CalibrationRequest req;
    req.mechanical = MechanicalCorrection::kTable;
    table = calibrate(cal.samples, req)->calibration;
  }
  const Calibration* cals[] = {&app_note_calibration(), &table};
  for (const Calibration* c : cals) {
    AngleProcessor fast(*c), slow(*c);
    double worst = 0.0;
    for (const Sample& s : r.samples) {
      const AngleOutput a = fast.process(s);
      const AngleOutput b = slow.process_reference(s);
      worst = std::fmax(worst, std::fabs(a.position_deg - b.position_deg));
      ASSERT_EQ(a.turns, b.turns);
      ASSERT_EQ(a.flags, b.flags);
    }
    EXPECT_LT(worst, 1e-5);
  }
}

TEST(AngleProcessor, MeasuredAngleIsBeforeMechanicalCorrection) {
  const test::Run r = test::run("app-note");
  Calibration electrical_only = app_note_calibration();
  electrical_only.mechanical = MechanicalCorrection::kNone;
  AngleProcessor a(app_note_calibration()), b(electrical_only);
  for (std::size_t i = 0; i < 1000; ++i) {
    a.process(r.samples[i]);
    const AngleOutput ob = b.process(r.samples[i]);
    ASSERT_NEAR(a.measured_deg(), ob.angle_deg, 1e-9);
  }
}

}  // namespace
}  // namespace agw::calib
