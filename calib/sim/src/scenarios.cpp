// calib/sim/src/scenarios.cpp — the registry of built-in scenarios.
#include "calib/sim/scenarios.hpp"

#include <algorithm>
#include <array>
#include <limits>

namespace agw::calib::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

SensorParams ideal_sensor() noexcept {
  SensorParams s;
  s.bridge.noise_rms_v = 0.0;
  return s;
}

Scenario make(std::string_view name, std::string_view description, std::uint64_t seed,
              double rate_hz, SensorParams sensor, std::vector<MotionSegment> motion) {
  Scenario sc;
  sc.name = name;
  sc.description = description;
  sc.seed = seed;
  sc.sample_rate_hz = rate_hz;
  sc.sensor = sensor;
  sc.motion.segments = std::move(motion);
  return sc;
}

/// 3 turns at one turn per second: the calibration run of the app note.
std::vector<MotionSegment> three_turns() {
  return {ConstantSpeed{3.0, 360.0}};
}

/// Reversing sweeps over ±3 turns: the evaluation run.
std::vector<MotionSegment> sweeps_3_turns() {
  return {Sweep{1080.0, 6.0, 2.0, SweepShape::kSine}};
}

/// ±20 turns at 6000 rpm (36 000 deg/s), reversing instantly: the hardest case for turns.
std::vector<MotionSegment> fast_sweeps() {
  return {Sweep{7200.0, 0.8, 2.0, SweepShape::kTriangle}};
}

SensorParams with_counter(SensorParams s) noexcept {
  s.counter.enabled = true;
  return s;
}

/// A fault scenario: the app-note sensor turning at 1 turn/s for 6 s, the fault in [2, 4) s.
Scenario fault_scenario(std::string_view name, std::string_view description, FaultAction action,
                        std::uint64_t seed) {
  Scenario sc =
      make(name, description, seed, 10000.0, app_note_sensor(), {ConstantSpeed{6.0, 360.0}});
  sc.faults.push_back(Fault{2.0, 4.0, action});
  return sc;
}

std::optional<Scenario> build(std::string_view name) {
  if (name == "ideal")
    return make(name, "perfect sensor, no noise: 3 turns at 360 deg/s", 1, 10000.0, ideal_sensor(),
                three_turns());
  if (name == "noise-only") {
    SensorParams s = ideal_sensor();
    s.bridge.noise_rms_v = 0.5e-3;
    Scenario sc = make(name, "perfect sensor with 0.5 mV RMS noise: reversing sweeps ±3 turns", 3,
                       10000.0, s, sweeps_3_turns());
    return sc;
  }
  if (name == "app-note")
    return make(name, "app-note sensor, calibration run: 3 turns at constant 360 deg/s", 1, 10000.0,
                app_note_sensor(), three_turns());
  if (name == "app-note-eval")
    return make(name, "app-note sensor, evaluation run: reversing sweeps over ±3 turns", 2, 10000.0,
                app_note_sensor(), sweeps_3_turns());
  if (name == "app-note-tmag6181")
    return make(name, "app-note sensor with the TMAG6181 counter: reversing sweeps ±3 turns", 4,
                10000.0, with_counter(app_note_sensor()), sweeps_3_turns());
  if (name == "fast-6000rpm")
    return make(name, "TMAG6180 at 6000 rpm, 20 kHz, triangle sweeps over ±20 turns", 5, 20000.0,
                app_note_sensor(), fast_sweeps());
  if (name == "fast-6000rpm-tmag6181")
    return make(name, "TMAG6181 at 6000 rpm, 20 kHz, triangle sweeps over ±20 turns", 6, 20000.0,
                with_counter(app_note_sensor()), fast_sweeps());
  if (name == "hall-misaligned-40") {
    SensorParams s = app_note_sensor();
    s.hall.misalignment_deg = 40.0;
    return make(name, "app-note sensor with the Hall latches 40 deg off: sweeps ±3 turns", 7,
                10000.0, s, sweeps_3_turns());
  }
  if (name == "random")
    return make(name, "app-note sensor, smooth random motion up to 1440 deg/s for 10 s", 8, 10000.0,
                with_counter(app_note_sensor()), {RandomMotion{10.0, 1440.0, 2.0}});
  if (name == "stairs")
    return make(name, "app-note sensor, 12 steps of 30 deg held 0.5 s each", 9, 10000.0,
                app_note_sensor(), {Stairs{12, 30.0, 0.5, 0.1}});
  if (name == "tmag6181-sleep") {
    Scenario sc = make(name,
                       "TMAG6181 asleep (low-power mode) in [1, 3) s while turning at 360 deg/s: "
                       "the counter keeps up",
                       10, 10000.0, with_counter(app_note_sensor()), {ConstantSpeed{4.0, 360.0}});
    sc.sleep.push_back(SleepWindow{1.0, 3.0, SleepMode::kLowPower, 25.6e-3});
    return sc;
  }
  if (name == "tmag6181-sleep-fast") {
    Scenario sc = make(name,
                       "TMAG6181 asleep in [0.5, 1.5) s sampling every 25.6 ms while turning at "
                       "6000 rpm: the counter mis-counts",
                       11, 20000.0, with_counter(app_note_sensor()), {ConstantSpeed{2.0, 36000.0}});
    sc.sleep.push_back(SleepWindow{0.5, 1.5, SleepMode::kFixedInterval, 25.6e-3});
    return sc;
  }
  if (name == "demo") {
    Scenario sc = make(name,
                       "gateway demo: TMAG6181, app-note sensor; turn, sweep, stairs, repeated "
                       "forever",
                       12, 10000.0, with_counter(app_note_sensor()),
                       {ConstantSpeed{2.0, 180.0}, Sweep{720.0, 8.0, 1.0, SweepShape::kSine},
                        Stairs{4, 90.0, 1.0, 0.25}});
    sc.motion.repeat = true;
    return sc;
  }
  // Self-calibration on a real drive: ~5 revolutions at 120 rpm (the target runs), app-note
  // sensor; evaluate on app-note-eval.
  if (name == "drive-ramp")
    return make(name,
                "app-note sensor, 5 revolutions, speed rising linearly 648 -> 792 deg/s "
                "(+-10 % around 120 rpm)",
                30, 10000.0, app_note_sensor(), {Drive{2.5, 648.0, 792.0, {}}});
  if (name == "drive-ripple")
    return make(name,
                "app-note sensor, 5 revolutions at 120 rpm with +-5 % speed ripple at "
                "7.3 Hz (not a multiple of the 2 Hz rotation)",
                31, 10000.0, app_note_sensor(),
                {Drive{2.5, 720.0, 720.0, {SpeedRipple{0.05, 7.3, 0.0, 20.0}}}});
  if (name == "drive-ramp-ripple")
    return make(name,
                "app-note sensor, 5 revolutions: speed +-10 % ramp and +-5 % ripple at "
                "7.3 Hz together",
                32, 10000.0, app_note_sensor(),
                {Drive{2.5, 648.0, 792.0, {SpeedRipple{0.05, 7.3, 0.0, 20.0}}}});
  if (name == "drive-ripple-sync")
    return make(name,
                "app-note sensor, 5 revolutions at 120 rpm with +-1 % speed ripple once "
                "per revolution (eccentric pulley): synchronous, no self-calibration "
                "can remove it",
                33, 10000.0, app_note_sensor(),
                {Drive{2.5, 720.0, 720.0, {SpeedRipple{0.01, 0.0, 1.0, 50.0}}}});
  if (name == "hand-turned")
    return make(name,
                "app-note sensor turned by hand: 5 revolutions at about 1 rev/s, the "
                "speed wandering smoothly by up to +-15 %",
                34, 10000.0, app_note_sensor(), {HandTurned{5.0, 360.0, 0.15, 8.0}});
  if (name == "drive-stop")
    return make(name,
                "app-note sensor at 120 rpm that stops for 0.3 s half way (bad "
                "self-calibration input)",
                35, 10000.0, app_note_sensor(),
                {ConstantSpeed{1.25, 720.0}, Hold{0.3}, ConstantSpeed{1.25, 720.0}});
  if (name == "drive-reversal")
    return make(
        name,
        "app-note sensor at 120 rpm that turns back for 0.2 s half way (bad "
        "self-calibration input)",
        36, 10000.0, app_note_sensor(),
        {ConstantSpeed{1.25, 720.0}, ConstantSpeed{0.2, -720.0}, ConstantSpeed{1.25, 720.0}});
  if (name == "fault-radius-collapse")
    return fault_scenario(name, "AGC fault in [2, 4) s: amplitudes drop to 30 %",
                          RadiusCollapse{0.3}, 20);
  if (name == "fault-offset-step")
    return fault_scenario(name, "offset step in [2, 4) s: +100 mV sin, -80 mV cos",
                          OffsetFault{0.100, -0.080, 0.0, 0.0}, 21);
  if (name == "fault-offset-drift")
    return fault_scenario(name, "offset drift in [2, 4) s: sin offset ramps at +100 mV/s",
                          OffsetFault{0.0, 0.0, 0.100, 0.0}, 22);
  if (name == "fault-hall-stuck")
    return fault_scenario(name, "Hall latch Q0 stuck at 0 in [2, 4) s",
                          HallFault{HallFaultMode::kStuck, HallLatch::kQ0, false, 0.0}, 23);
  if (name == "fault-hall-shifted")
    return fault_scenario(name, "both Hall latches see the field 90 deg off in [2, 4) s",
                          HallFault{HallFaultMode::kShifted, HallLatch::kBoth, false, 90.0}, 24);
  if (name == "fault-stuck-signal")
    return fault_scenario(name, "the four outputs frozen in [2, 4) s", StuckSignal{false}, 25);
  if (name == "fault-diagnostic-band")
    return fault_scenario(name, "device fault mode in [2, 4) s: outputs at 5 % of vcc",
                          DiagnosticBandFault{Band::kLow}, 26);
  if (name == "fault-saturation")
    return fault_scenario(name, "SIN_P at the upper rail in [2, 4) s",
                          Saturation{Output::kSinP, Rail::kHigh}, 27);
  return std::nullopt;
}

constexpr std::array<std::string_view, 28> kNames = {
    "ideal",
    "noise-only",
    "app-note",
    "app-note-eval",
    "app-note-tmag6181",
    "fast-6000rpm",
    "fast-6000rpm-tmag6181",
    "hall-misaligned-40",
    "random",
    "stairs",
    "tmag6181-sleep",
    "tmag6181-sleep-fast",
    "demo",
    "drive-ramp",
    "drive-ripple",
    "drive-ramp-ripple",
    "drive-ripple-sync",
    "hand-turned",
    "drive-stop",
    "drive-reversal",
    "fault-radius-collapse",
    "fault-offset-step",
    "fault-offset-drift",
    "fault-hall-stuck",
    "fault-hall-shifted",
    "fault-stuck-signal",
    "fault-diagnostic-band",
    "fault-saturation",
};

}  // namespace

SensorParams app_note_sensor() noexcept {
  SensorParams s;
  s.magnet.field_x_mT = 45.0;
  s.magnet.field_y_mT = 50.0;
  s.magnet.eccentricity_deg = 0.3;
  s.magnet.eccentricity_phase_deg = 30.0;
  s.bridge.offset_sin_v = 0.030;
  s.bridge.offset_cos_v = -0.020;
  s.bridge.amplitude_mismatch = 0.03;
  s.bridge.beta_deg = 1.5;
  s.bridge.noise_rms_v = 0.5e-3;
  s.hall.misalignment_deg = 20.0;
  s.hall.hysteresis_deg = 3.0;
  return s;
}

std::span<const std::string_view> scenario_names() noexcept {
  return kNames;
}

std::optional<Scenario> named_scenario(std::string_view name) {
  if (std::find(kNames.begin(), kNames.end(), name) == kNames.end()) return std::nullopt;
  return build(name);
}

}  // namespace agw::calib::sim
