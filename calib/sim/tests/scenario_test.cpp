// Scenario validation and the registry of named scenarios.
#include <gtest/gtest.h>

#include <limits>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

namespace agw::calib::sim {
namespace {

TEST(Registry, EveryNameBuildsAValidScenarioOfThatName) {
  ASSERT_GE(scenario_names().size(), 20u);
  for (const auto name : scenario_names()) {
    const auto sc = named_scenario(name);
    ASSERT_TRUE(sc.has_value()) << name;
    EXPECT_EQ(sc->name, name);
    EXPECT_FALSE(sc->description.empty()) << name;
    const auto ok = validate(*sc);
    EXPECT_TRUE(ok.has_value()) << name << ": "
                                << (ok ? "" : ok.error().field + " " + ok.error().message);
  }
  EXPECT_FALSE(named_scenario("no-such-scenario").has_value());
  EXPECT_FALSE(named_scenario("").has_value());
}

TEST(Registry, AppNoteScenariosCarryTheAppNoteSensorParameters) {
  const auto sc = named_scenario("app-note");
  ASSERT_TRUE(sc);
  const auto& s = sc->sensor;
  EXPECT_DOUBLE_EQ(s.bridge.offset_sin_v, 0.030);
  EXPECT_DOUBLE_EQ(s.bridge.offset_cos_v, -0.020);
  EXPECT_DOUBLE_EQ(s.bridge.amplitude_mismatch, 0.03);
  EXPECT_DOUBLE_EQ(s.bridge.beta_deg, 1.5);
  EXPECT_DOUBLE_EQ(s.bridge.noise_rms_v, 0.5e-3);
  EXPECT_DOUBLE_EQ(s.magnet.field_x_mT, 45.0);
  EXPECT_DOUBLE_EQ(s.magnet.field_y_mT, 50.0);
  EXPECT_DOUBLE_EQ(s.magnet.eccentricity_deg, 0.3);
  EXPECT_DOUBLE_EQ(s.hall.misalignment_deg, 20.0);
  EXPECT_DOUBLE_EQ(s.hall.hysteresis_deg, 3.0);
  // 3 turns at constant speed.
  ASSERT_EQ(sc->motion.segments.size(), 1u);
  const auto* c = std::get_if<ConstantSpeed>(&sc->motion.segments[0]);
  ASSERT_NE(c, nullptr);
  EXPECT_DOUBLE_EQ(c->speed_dps * c->duration_s, 3 * 360.0);

  const auto eval = named_scenario("app-note-eval");
  ASSERT_TRUE(eval);
  EXPECT_NE(eval->seed, sc->seed);
  EXPECT_DOUBLE_EQ(eval->sensor.bridge.offset_sin_v, 0.030);
  const auto* w = std::get_if<Sweep>(&eval->motion.segments[0]);
  ASSERT_NE(w, nullptr);
  EXPECT_DOUBLE_EQ(w->amplitude_deg, 3 * 360.0);

  const auto fast = named_scenario("fast-6000rpm");
  ASSERT_TRUE(fast);
  EXPECT_DOUBLE_EQ(fast->sample_rate_hz, 20000.0);
  const auto* f = std::get_if<Sweep>(&fast->motion.segments[0]);
  ASSERT_NE(f, nullptr);
  EXPECT_DOUBLE_EQ(4 * f->amplitude_deg / f->period_s, 36000.0);  // 6000 rpm
  EXPECT_DOUBLE_EQ(f->amplitude_deg, 20 * 360.0);
}

struct BadCase {
  const char* what;
  void (*edit)(Scenario&);
  const char* field;
};

TEST(Validate, NamesTheOffendingField) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  static const BadCase cases[] = {
      {"rate 0", [](Scenario& s) { s.sample_rate_hz = 0; }, "sample_rate_hz"},
      {"rate NaN", [](Scenario& s) { s.sample_rate_hz = nan; }, "sample_rate_hz"},
      {"field", [](Scenario& s) { s.sensor.magnet.field_x_mT = -1; }, "magnet.field_x_mT"},
      {"vcc", [](Scenario& s) { s.sensor.bridge.vcc_v = 12; }, "bridge.vcc_v"},
      {"beta", [](Scenario& s) { s.sensor.bridge.beta_deg = 50; }, "bridge.beta_deg"},
      {"noise", [](Scenario& s) { s.sensor.bridge.noise_rms_v = -1e-3; }, "bridge.noise_rms_v"},
      {"adc", [](Scenario& s) { s.sensor.bridge.adc_bits = 25; }, "bridge.adc_bits"},
      {"hysteresis", [](Scenario& s) { s.sensor.hall.hysteresis_deg = 50; }, "hall.hysteresis_deg"},
      {"counter", [](Scenario& s) { s.sensor.counter.initial = 1024; }, "counter.initial"},
      {"no motion", [](Scenario& s) { s.motion.segments.clear(); }, "motion.segments"},
      {"duration",
       [](Scenario& s) {
         s.motion.segments = {ConstantSpeed{-1, 10}};
       },
       "motion.segments[0].duration_s"},
      {"period",
       [](Scenario& s) {
         s.motion.segments = {Hold{1}, Sweep{10, 0, 1}};
       },
       "motion.segments[1].period_s"},
      {"steps",
       [](Scenario& s) {
         s.motion.segments = {Stairs{0, 1, 1, 1}};
       },
       "motion.segments[0].steps"},
      {"fault end",
       [](Scenario& s) {
         s.faults = {Fault{2, 1, StuckSignal{}}};
       },
       "faults[0].end_s"},
      {"fault scale",
       [](Scenario& s) {
         s.faults = {Fault{1, 2, RadiusCollapse{-1}}};
       },
       "faults[0].scale"},
      {"drive speed",
       [](Scenario& s) {
         s.motion.segments = {Drive{1.0, nan, 1.0, {}}};
       },
       "motion.segments[0].start_speed_dps"},
      {"ripple fraction",
       [](Scenario& s) {
         s.motion.segments = {Drive{1.0, 1.0, 1.0, {SpeedRipple{0.95, 1.0, 0.0, 0.0}}}};
       },
       "motion.segments[0].ripple[0].fraction"},
      {"ripple frequency and order",
       [](Scenario& s) {
         s.motion.segments = {Drive{1.0, 1.0, 1.0, {SpeedRipple{0.05, 1.0, 2.0, 0.0}}}};
       },
       "motion.segments[0].ripple[0]"},
      {"ripple neither",
       [](Scenario& s) {
         s.motion.segments = {Drive{1.0, 1.0, 1.0, {SpeedRipple{0.05, 0.0, 0.0, 0.0}}}};
       },
       "motion.segments[0].ripple[0]"},
      {"ripples too large together",
       [](Scenario& s) {
         s.motion.segments = {Drive{
             1.0, 1.0, 1.0, {SpeedRipple{0.5, 1.0, 0.0, 0.0}, SpeedRipple{0.5, 2.0, 0.0, 0.0}}}};
       },
       "motion.segments[0].ripple"},
      {"hand variation",
       [](Scenario& s) {
         s.motion.segments = {HandTurned{1.0, 360.0, 1.0, 4.0}};
       },
       "motion.segments[0].variation"},
      {"sleep w/o counter",
       [](Scenario& s) {
         s.sensor.counter.enabled = false;
         s.sleep = {SleepWindow{1, 2}};
       },
       "sleep[0]"},
      {"sleep order",
       [](Scenario& s) {
         s.sensor.counter.enabled = true;
         s.sleep = {SleepWindow{1, 2}, SleepWindow{1.5, 3}};
       },
       "sleep[1].start_s"},
  };
  for (const auto& c : cases) {
    Scenario sc = *named_scenario("app-note");
    c.edit(sc);
    const auto r = validate(sc);
    ASSERT_FALSE(r.has_value()) << c.what;
    EXPECT_EQ(r.error().field, c.field) << c.what << ": " << r.error().message;
    EXPECT_FALSE(r.error().message.empty());
    EXPECT_FALSE(Simulator::create(sc).has_value()) << c.what;
  }
}

TEST(Validate, AFaultWithoutEndLastsForever) {
  Scenario sc = *named_scenario("app-note");
  sc.faults = {Fault{1.0, std::numeric_limits<double>::infinity(), StuckSignal{}}};
  EXPECT_TRUE(validate(sc).has_value());
}

}  // namespace
}  // namespace agw::calib::sim
