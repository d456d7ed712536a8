// Black-box tests of the run-time path (AngleProcessor): 360° extension and turns at speed with
// misaligned Hall latches (angle and turns must stay right at 6000 rpm), each health flag
// raised by a simulated fault and not raised without one, velocity, calibration swap,
// direction/zero, the libm reference.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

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
  double worst_deg = 0.0;         ///< max |position − shaft − c|
  double worst_abs_deg = 0.0;     ///< max |wrap180(position − shaft − c_cal)|
  std::uint32_t valid_flags = 0;  ///< OR of the flags of the valid samples
  std::uint64_t relocks = 0;
};

// The constant c_cal that the app-note calibration leaves between the angle and the shaft
// (mod 360): constant speed has no zero of its own, so θc − shaft is the mean of the
// mechanical error, the simulator's MechanicalErrorTruth::constant_deg (≈ 0.002° off).
double app_note_constant_deg() {
  constexpr std::uint8_t kOrders[] = {1};
  return sim::mechanical_error_truth(sim::app_note_sensor(), kOrders).constant_deg;
}

// Position must follow the shaft up to one constant c (set by the first valid sample)
// everywhere, and that constant must be the calibration's c_cal modulo 360 (so the first lock
// from the Hall bits was right too); a 180° flip or a lost turn shows as ≥ 90° of error.
// Turns must be floor((shaft + c)/360), except within 1° of a turn boundary (where the
// residual error may decide either way).
TurnCheck check_turns(const test::Run& r, const Calibration& cal,
                      const AngleProcessorConfig& cfg = {}) {
  AngleProcessor p(cal, cfg);
  TurnCheck tc;
  const double c_cal = app_note_constant_deg();
  double c = 0.0;
  bool have_c = false;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const AngleOutput o = p.process(r.samples[i]);
    ++tc.samples;
    if (!o.valid) {
      ++tc.invalid;
      continue;
    }
    tc.valid_flags |= o.flags;
    const double e = o.position_deg - r.truth[i].shaft_deg;
    if (!have_c) {
      c = e;
      have_c = true;
    }
    const double d = std::fabs(e - c);
    const double d_abs = std::fabs(test::wrap180(e - c_cal));
    tc.worst_deg = std::fmax(tc.worst_deg, d);
    tc.worst_abs_deg = std::fmax(tc.worst_abs_deg, d_abs);
    if (d > 90.0 || d_abs > 90.0) ++tc.flips;
    const double ideal = r.truth[i].shaft_deg + c;
    const double frac = ideal / 360.0 - std::floor(ideal / 360.0);
    if (frac > 1.0 / 360.0 && frac < 359.0 / 360.0 &&
        o.turns != static_cast<std::int32_t>(std::floor(ideal / 360.0))) {
      ++tc.turn_errors;
    }
    if (std::floor(o.position_deg / 360.0) != o.turns) ++tc.turn_errors;  // contract
  }
  tc.relocks = p.counters().relocks;
  return tc;
}

// Short device faults (1 ms of diagnostic band, 16 of them) while the shaft turns: every one
// invalidates the samples and forces a relock from the Hall bits — at speed, at whatever angle
// the fault ends, with the misaligned latches — and the turn from the counter or the speed.
void add_relocks(sim::Scenario& sc) {
  for (int k = 0; k < 16; ++k) {
    const double t = 0.05 + 0.1 * k;
    sc.faults.push_back(sim::Fault{t, t + 1e-3, sim::DiagnosticBandFault{}});
  }
}

// ---- 360° extension and turns at speed ------------------------------------------------------

class FastTurns : public ::testing::TestWithParam<double> {};

TEST_P(FastTurns, NoFlipsExactTurnsWithAndWithoutCounter) {
  // ±20 turns at 6000 rpm (36 000 °/s), 20 kHz, instant reversals, 3° Hall hysteresis, Hall
  // misalignment swept over ±40°; the lock at the first sample, and 16 relocks at speed after
  // short device faults. The calibrated angle error is ≈ 0.01° RMS; 0.1° allows the noise
  // peaks. No flag on any valid sample (the 40° misalignment is no Hall mismatch).
  const double mis = GetParam();
  for (const char* name : {"fast-6000rpm", "fast-6000rpm-tmag6181"}) {
    for (const bool relocks : {false, true}) {
      sim::Scenario sc = test::named(name);
      sc.sensor.hall.misalignment_deg = mis;
      sc.motion.start_deg = 11.0 * mis;  // the first lock at a different angle each time
      if (relocks) add_relocks(sc);
      const test::Run r = test::run(sc);
      std::size_t faulted = 0;
      for (const sim::Truth& t : r.truth)
        faulted += t.faults != 0;
      for (bool use_counter : {true, false}) {
        AngleProcessorConfig cfg;
        cfg.use_quadrant_counter = use_counter;
        const TurnCheck tc = check_turns(r, app_note_calibration(), cfg);
        SCOPED_TRACE(::testing::Message() << name << " misalignment " << mis << " counter "
                                          << use_counter << " relocks " << relocks);
        EXPECT_EQ(tc.samples, r.samples.size());
        EXPECT_EQ(tc.invalid, faulted);  // exactly the samples of the faults
        EXPECT_EQ(tc.relocks, relocks ? 17u : 1u);
        EXPECT_EQ(tc.flips, 0u);
        EXPECT_EQ(tc.turn_errors, 0u);
        EXPECT_LT(tc.worst_deg, 0.1);
        EXPECT_LT(tc.worst_abs_deg, 0.1);
        EXPECT_EQ(tc.valid_flags, 0u);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(HallMisalignment, FastTurns,
                         ::testing::Values(-40.0, -35.0, -30.0, -25.0, -20.0, -15.0, -10.0, -5.0,
                                           0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0));

TEST(AngleProcessor, TurnsAreRightFromTheFirstSampleWhateverTheStart) {
  // Lock at power-up from the Hall bits: start at every 7.5° around the circle, ±40° misaligned.
  for (const double mis : {-40.0, 40.0})
    for (double start = 0.0; start < 360.0; start += 7.5) {
      sim::Scenario sc = test::named("app-note");
      sc.sensor.hall.misalignment_deg = mis;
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
      EXPECT_NEAR(test::wrap180(o.angle_deg - o0.angle_deg), 0.0, 0.1)
          << "start " << start << " misalignment " << mis;
    }
}

TEST(AngleProcessor, WithoutCounterTurnsAcrossAnInvalidStretchComeFromTheLastSpeed) {
  // TMAG6180, 2 s of collapsed radius (invalid) at a steady 360 °/s: 720° pass unseen. The
  // relock takes the half from the Hall bits and the turn from the last speed, so the position
  // carries on as if nothing had happened (a wrong guess would be ≥ 180° off).
  const test::Run r = test::run("fault-radius-collapse");
  AngleProcessor p(app_note_calibration());
  double c = 0.0, worst = 0.0;
  std::size_t invalid = 0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const AngleOutput o = p.process(r.samples[i]);
    if (!o.valid) {
      ++invalid;
      continue;
    }
    const double e = o.position_deg - r.truth[i].shaft_deg;
    if (i == 0) c = e;
    worst = std::fmax(worst, std::fabs(e - c));
  }
  EXPECT_EQ(invalid, 20000u);  // [2, 4) s at 10 kHz
  EXPECT_EQ(p.counters().relocks, 2u);
  EXPECT_LT(worst, 0.1);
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

TEST(HealthFlags, NoOffsetDriftFromHeldStepsWithDefaultElectricalParameters) {
  // A MULTIPOINT-only calibration keeps the default electrical parameters: the app-note sensor's
  // 3 % mismatch and β then make the normalised signal an ellipse, and a circle fit over the
  // few short arcs of held steps puts its centre tens of mV off (0.08·r² of λmin, about half a
  // circle, raised the flag in 99 % of such samples). The estimate needs ~3/4 of a circle.
  const test::Run r = test::run("stairs");
  Calibration defaults;
  defaults.calibrated = true;
  AngleProcessor p(defaults);
  std::size_t drift = 0;
  for (const Sample& s : r.samples)
    drift += (p.process(s).flags & health::kOffsetDrift) != 0;
  EXPECT_EQ(drift, 0u) << "of " << r.samples.size() << " samples";
}

TEST(HealthFlags, ANonFiniteOutputBreaksAStuckRun) {
  // 40 ms unchanged, one sample with a NaN in sin_n (any channel), 40 ms unchanged again: two
  // runs shorter than the 50 ms stuck_timeout, so no SignalStuck.
  for (int channel = 0; channel < 4; ++channel) {
    AngleProcessor p(app_note_calibration());
    const Sample s = test::exact_sample(30.0, app_note_calibration().electrical);
    std::uint32_t seen = 0;
    for (int i = 0; i < 81; ++i) {
      Sample x = s;
      x.t_s = i * 1e-3;
      if (i == 40) {
        double* out[] = {&x.sin_p, &x.sin_n, &x.cos_p, &x.cos_n};
        *out[channel] = std::numeric_limits<double>::quiet_NaN();
      }
      seen |= p.process(x).flags;
    }
    EXPECT_EQ(seen & health::kSignalStuck, 0u) << "NaN in channel " << channel;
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

TEST(HealthFlags, OffsetEstimateIsTheOffsetInVolts) {
  // An offset present from the start (+100 / −80 mV): after 6 time constants the estimate is
  // the offset itself, mapped back through amplitudes and β. Over 3 s of 1 turn/s the estimate
  // scatters by ≈ 50 µV; 0.3 mV is 6× that, and 8× below what a wrong mapping gives (β term
  // missing: 2.2 mV; amplitudes swapped: 2.4 mV).
  sim::Scenario sc = test::named("fault-offset-step");
  sc.faults[0].start_s = 0.0;
  sc.faults[0].end_s = 100.0;
  const test::Run r = test::run(sc);
  AngleProcessor p(app_note_calibration());
  double worst_sin = 0.0, worst_cos = 0.0;
  for (const Sample& s : r.samples) {
    const AngleOutput o = p.process(s);
    if (s.t_s < 3.0) continue;
    worst_sin = std::fmax(worst_sin, std::fabs(o.offset_drift_sin_v - 0.100));
    worst_cos = std::fmax(worst_cos, std::fabs(o.offset_drift_cos_v + 0.080));
    ASSERT_NE(o.flags & health::kOffsetDrift, 0u);
  }
  EXPECT_LT(worst_sin, 0.3e-3);
  EXPECT_LT(worst_cos, 0.3e-3);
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

TEST(HealthFlags, HallMismatchNeedsSamplesInARow) {
  // Both latches inverted (the Hall quadrant 180° off) for 3 samples is a glitch: no flag;
  // for 4 samples (hall_mismatch_samples) it is flagged from the 4th on, and clears after.
  const test::Run r = test::run("app-note-eval");
  for (const std::size_t run_length : {3u, 4u}) {
    std::vector<Sample> s = r.samples;
    const std::size_t at = 20000;
    for (std::size_t i = at; i < at + run_length; ++i) {
      s[i].q0 = !s[i].q0;
      s[i].q1 = !s[i].q1;
    }
    AngleProcessor p(app_note_calibration());
    std::size_t flagged = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const AngleOutput o = p.process(s[i]);
      const bool set = (o.flags & health::kHallMismatch) != 0;
      flagged += set;
      if (set) {
        EXPECT_EQ(i, at + 3) << run_length;
      }
    }
    EXPECT_EQ(flagged, run_length == 4 ? 1u : 0u) << run_length;
    EXPECT_EQ(p.counters().hall_mismatch_samples, run_length);
  }
}

TEST(HealthFlags, HallToleranceIsConfigurable) {
  // 40° misalignment (+1.5° hysteresis) puts the angle up to 86.5° from its Hall quadrant's
  // centre: inside the default 45° + 45°, outside 45° + 20°.
  const test::Run r = test::run("hall-misaligned-40");
  AngleProcessorConfig tight;
  tight.hall_tolerance_deg = 20.0;
  AngleProcessor p(app_note_calibration(), tight);
  std::size_t flagged = 0;
  double worst = 0.0, c = 0.0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const AngleOutput o = p.process(r.samples[i]);
    flagged += (o.flags & health::kHallMismatch) != 0;
    const double e = o.position_deg - r.truth[i].shaft_deg;
    if (i == 0) c = e;
    worst = std::fmax(worst, std::fabs(e - c));
  }
  EXPECT_GT(flagged, r.samples.size() / 20);
  EXPECT_LT(worst, 0.1);  // a flag, not a different angle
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

TEST(AngleProcessor, HarmonicOrdersAbove8MatchTheLibmReference) {
  // Orders beyond the straight-line 1..8 take the general recurrence (any order ≤ 64).
  Calibration c = app_note_calibration();
  HarmonicCorrection& h = c.harmonics;
  h = {};
  const std::uint8_t orders[] = {1, 2, 3, 9, 10, 15, 16, 33, 64};
  for (const std::uint8_t k : orders) {
    h.order[h.count] = k;
    h.cos_coef[h.count] = 0.05 + 0.01 * k;
    h.sin_coef[h.count] = -0.03 + 0.005 * k;
    ++h.count;
  }
  const test::Run r = test::run("app-note-eval");
  AngleProcessor fast(c), slow(c);
  double worst = 0.0, spread = 0.0;
  for (const Sample& s : r.samples) {
    const AngleOutput a = fast.process(s);
    const AngleOutput b = slow.process_reference(s);
    worst = std::fmax(worst, std::fabs(a.position_deg - b.position_deg));
    spread = std::fmax(spread, std::fabs(harmonic_error_deg(h, fast.measured_deg())));
  }
  EXPECT_LT(worst, 1e-5);  // as FastPathMatchesTheLibmReference
  EXPECT_GT(spread, 0.5);  // the correction is large enough to notice a wrong term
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
