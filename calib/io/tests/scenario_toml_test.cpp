// Scenario files: every built-in scenario survives TOML and back; base + overrides; every
// refusal with its line:col.
#include "calib/io/scenario_toml.hpp"

#include <gtest/gtest.h>

#include "calib/sim/scenarios.hpp"

#include "common/tests/temp_dir.hpp"

namespace agw::calib::io {
namespace {

using common::test::TempDir;

TEST(ScenarioToml, EveryBuiltInScenarioRoundTripsThroughAFile) {
  TempDir dir;
  for (const auto name : sim::scenario_names()) {
    const auto sc = sim::named_scenario(name);
    ASSERT_TRUE(sc);
    const auto p = dir.write(std::string(name) + ".toml", scenario_to_toml(*sc));
    const auto back = read_scenario_toml(p);
    ASSERT_TRUE(back) << name << ": " << back.error().to_string();
    EXPECT_EQ(*back, *sc) << name;
  }
}

TEST(ScenarioToml, BaseAndOverrides) {
  TempDir dir;
  const auto p = dir.write("my-run.toml", R"(
base = "app-note"
seed = 42

[bridge]
offset_sin_v = 0.05
adc_bits = 12

[counter]
enabled = true

[[motion.segments]]
type = "constant"
duration_s = 2
speed_rpm = 120

[[faults]]
type = "hall"
mode = "stuck"
latch = "q1"
stuck_value = true
start_s = 0.5
)");
  const auto sc = read_scenario_toml(p);
  ASSERT_TRUE(sc) << sc.error().to_string();
  const auto base = *sim::named_scenario("app-note");
  EXPECT_EQ(sc->name, "my-run");  // from the file name
  EXPECT_EQ(sc->seed, 42u);
  EXPECT_EQ(sc->sensor.bridge.offset_sin_v, 0.05);
  EXPECT_EQ(sc->sensor.bridge.offset_cos_v, base.sensor.bridge.offset_cos_v);  // kept
  EXPECT_EQ(sc->sensor.bridge.adc_bits, 12u);
  EXPECT_EQ(sc->sensor.magnet, base.sensor.magnet);
  EXPECT_TRUE(sc->sensor.counter.enabled);
  ASSERT_EQ(sc->motion.segments.size(), 1u);
  EXPECT_EQ(std::get<sim::ConstantSpeed>(sc->motion.segments[0]).speed_dps, 720.0);
  ASSERT_EQ(sc->faults.size(), 1u);
  EXPECT_EQ(sc->faults[0].start_s, 0.5);
  EXPECT_EQ(sc->faults[0].end_s, std::numeric_limits<double>::infinity());  // no end: forever
  const auto& h = std::get<sim::HallFault>(sc->faults[0].action);
  EXPECT_EQ(h.latch, sim::HallLatch::kQ1);
  EXPECT_TRUE(h.stuck_value);
}

TEST(ScenarioToml, DriveAndHandTurnedSegments) {
  TempDir dir;
  const auto p = dir.write("drive.toml", R"(
base = "app-note"

[[motion.segments]]
type = "drive"
duration_s = 2.5
start_speed_dps = 648
end_speed_dps = 792
ripple = [{fraction = 0.05, frequency_hz = 7.3}, {fraction = 0.01, order = 1, phase_deg = 30}]

[[motion.segments]]
type = "hand-turned"
duration_s = 5
mean_speed_dps = 360
variation = 0.1
period_s = 6

[[motion.segments]]
type = "drive"
duration_s = 1

[[motion.segments.ripple]]
fraction = 0.02
order = 2.5
)");
  const auto sc = read_scenario_toml(p);
  ASSERT_TRUE(sc) << sc.error().to_string();
  ASSERT_EQ(sc->motion.segments.size(), 3u);
  const auto& d = std::get<sim::Drive>(sc->motion.segments[0]);
  EXPECT_EQ(d.start_speed_dps, 648.0);
  EXPECT_EQ(d.end_speed_dps, 792.0);
  ASSERT_EQ(d.ripple.size(), 2u);
  EXPECT_EQ(d.ripple[0], (sim::SpeedRipple{0.05, 7.3, 0.0, 0.0}));
  EXPECT_EQ(d.ripple[1], (sim::SpeedRipple{0.01, 0.0, 1.0, 30.0}));
  EXPECT_EQ(std::get<sim::HandTurned>(sc->motion.segments[1]),
            (sim::HandTurned{5.0, 360.0, 0.1, 6.0}));
  const auto& e = std::get<sim::Drive>(sc->motion.segments[2]);
  EXPECT_EQ(e.start_speed_dps, 720.0);  // defaults
  ASSERT_EQ(e.ripple.size(), 1u);
  EXPECT_EQ(e.ripple[0].order, 2.5);
  // …and back through scenario_to_toml.
  const auto back = parse_scenario_toml(scenario_to_toml(*sc), "back.toml");
  ASSERT_TRUE(back) << back.error().to_string();
  EXPECT_EQ(back->motion, sc->motion);
}

struct BadCase {
  const char* what;
  const char* text;
  IoErrc code;
  const char* where;    ///< ":line:col"
  const char* message;  ///< part of the message
};

TEST(ScenarioToml, RefusesBadFilesWithLineColumnAndMessage) {
  const BadCase cases[] = {
      {"syntax", "seed = = 3\n", IoErrc::kSyntax, ":1:", ""},
      {"unknown top-level key", "base = \"ideal\"\nspeed = 3\n", IoErrc::kUnknownKey, ":2:1",
       "unknown key 'speed' at the top level"},
      {"unknown key in a table", "base = \"ideal\"\n[bridge]\nvcc_v = 3.3\nofset_sin_v = 0.1\n",
       IoErrc::kUnknownKey, ":4:1", "unknown key 'ofset_sin_v' in bridge (known: vcc_v,"},
      {"unknown key in a segment",
       "base = \"ideal\"\n[[motion.segments]]\ntype = \"hold\"\nspeed_dps = 3\n",
       IoErrc::kUnknownKey, ":4:1", "in motion.segments[0] (known: type, duration_s)"},
      {"wrong type", "base = \"ideal\"\n[magnet]\nfield_x_mT = \"45\"\n", IoErrc::kWrongType,
       ":3:14", "magnet.field_x_mT: expected a number, found a string"},
      {"table expected", "base = \"ideal\"\nbridge = 3\n", IoErrc::kWrongType, ":2:10",
       "bridge: expected a table"},
      {"integer expected", "base = \"ideal\"\n[bridge]\nadc_bits = 12.5\n", IoErrc::kWrongType,
       ":3:12", "bridge.adc_bits: expected an integer"},
      {"integer range", "base = \"ideal\"\n[counter]\ninitial = 5000\n", IoErrc::kOutOfRange,
       ":3:11", "counter.initial: 5000 is out of range [-1024, 1023]"},
      {"bad enum", "base = \"ideal\"\n[[faults]]\ntype = \"saturation\"\nrail = \"top\"\n",
       IoErrc::kInvalidValue, ":4:8", "faults[0].rail: \"top\" is not one of \"low\", \"high\""},
      {"bad segment type", "base = \"ideal\"\n[[motion.segments]]\ntype = \"spin\"\n",
       IoErrc::kInvalidValue, ":3:8", "\"spin\" is not one of \"constant\""},
      {"missing type", "base = \"ideal\"\n[[motion.segments]]\nduration_s = 1\n",
       IoErrc::kMissingKey, ":2:", "motion.segments[0]: missing key 'type'"},
      {"sleep needs times", "base = \"tmag6181-sleep\"\n[[sleep]]\nstart_s = 1\n",
       IoErrc::kMissingKey, ":2:", "sleep[0]: missing key 'end_s'"},
      {"value refused by the model", "base = \"ideal\"\n[bridge]\nbeta_deg = 60\n",
       IoErrc::kOutOfRange, ":3:12", "bridge.beta_deg: 60 is out of range [-45, 45]"},
      {"model refusal in a segment",
       "base = \"ideal\"\n[[motion.segments]]\ntype = \"constant\"\nduration_s = -1\n",
       IoErrc::kOutOfRange, ":4:14", "motion.segments[0].duration_s"},
      {"fault window",
       "base = \"ideal\"\n[[faults]]\ntype = \"stuck-signal\"\nstart_s = 2\nend_s = 1\n",
       IoErrc::kOutOfRange, ":5:9", "faults[0].end_s: must be greater than start_s"},
      {"nan", "base = \"ideal\"\nsample_rate_hz = nan\n", IoErrc::kOutOfRange, ":2:18",
       "sample_rate_hz: must be finite"},
      {"unknown base", "base = \"app-notes\"\n", IoErrc::kUnknownScenario, ":1:8",
       "base: no built-in scenario \"app-notes\" (built-in: ideal,"},
      {"unknown ripple key",
       "base = \"ideal\"\n[[motion.segments]]\ntype = \"drive\"\nripple = [{fraction = 0.1, "
       "hz = 3}]\n",
       IoErrc::kUnknownKey, ":4:", "unknown key 'hz' in motion.segments[0].ripple[0]"},
      {"ripple with frequency and order",
       "base = \"ideal\"\n[[motion.segments]]\ntype = \"drive\"\n[[motion.segments.ripple]]\n"
       "fraction = 0.1\nfrequency_hz = 3\norder = 2\n",
       IoErrc::kOutOfRange, ":4:", "motion.segments[0].ripple[0]: give exactly one of"},
      {"no motion without base", "seed = 1\n", IoErrc::kOutOfRange, "", "motion.segments: needs"},
      {"both speeds",
       "base = \"ideal\"\n[[motion.segments]]\ntype = \"constant\"\nspeed_dps = 1\nspeed_rpm = 2\n",
       IoErrc::kInvalidValue, ":5:13", "give speed_dps or speed_rpm, not both"},
  };
  TempDir dir;
  for (const auto& c : cases) {
    const auto p = dir.write("bad.toml", c.text);
    const auto r = read_scenario_toml(p);
    ASSERT_FALSE(r) << c.what;
    EXPECT_EQ(r.error().code, make_error_code(c.code)) << c.what << ": " << r.error().to_string();
    const std::string text = r.error().to_string();
    EXPECT_TRUE(text.starts_with(p.string() + c.where)) << c.what << ": " << text;
    EXPECT_NE(text.find(c.message), std::string::npos) << c.what << ": " << text;
  }
}

TEST(ScenarioToml, LoadScenarioTakesANameOrAFile) {
  TempDir dir;
  const auto by_name = load_scenario("fault-saturation");
  ASSERT_TRUE(by_name);
  EXPECT_EQ(by_name->name, "fault-saturation");
  const auto p = dir.write("x.toml", "base = \"ideal\"\nname = \"mine\"\n");
  const auto by_file = load_scenario(p.string());
  ASSERT_TRUE(by_file) << by_file.error().to_string();
  EXPECT_EQ(by_file->name, "mine");
  const auto neither = load_scenario("no-such-thing");
  ASSERT_FALSE(neither);
  EXPECT_EQ(neither.error().code, make_error_code(IoErrc::kUnknownScenario));
  EXPECT_NE(neither.error().to_string().find("built-in: ideal, noise-only, app-note"),
            std::string::npos);
}

}  // namespace
}  // namespace agw::calib::io
