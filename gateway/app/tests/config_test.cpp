// The configuration: defaults, the example file of gateway/deploy (every key), each kind of
// error with file:line:col, relative paths, --source specs and the cross-section checks.
#include "gateway/app/config.hpp"

#include <gtest/gtest.h>

namespace agw::gateway::app {
namespace {

std::string error_of(const std::string& text) {
  auto c = parse_config(text, "/etc/agw/gw.toml");
  return c ? std::string("(accepted)") : c.error();
}

/// The error must contain `expected` literally; a leading '^' means: start with the rest.
void expect_error(const std::string& text, std::string expected) {
  const std::string e = error_of(text);
  const bool prefix = !expected.empty() && expected.front() == '^';
  if (prefix) expected.erase(0, 1);
  const bool ok = prefix ? e.starts_with(expected) : e.find(expected) != std::string::npos;
  EXPECT_TRUE(ok) << "error: " << e << "\nexpected " << (prefix ? "prefix: " : "part: ")
                  << expected;
}

TEST(Config, Defaults) {
  auto c = parse_config("", "/etc/agw/gw.toml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->interface, "can0");
  EXPECT_EQ(c->source, SourceKind::kSim);
  EXPECT_EQ(c->sim_scenario, "demo");
  EXPECT_EQ(c->tick_period, std::chrono::microseconds(1000));
  EXPECT_EQ(c->stale_timeout, std::chrono::milliseconds(50));
  EXPECT_EQ(c->angle_data_cycle, std::chrono::milliseconds(0));
  EXPECT_TRUE(c->security_enabled);
  EXPECT_EQ(c->store_path, "/var/lib/angle-gateway/calibration.json");
  EXPECT_EQ(c->processor.radius_min, calib::AngleProcessorConfig{}.radius_min);
  EXPECT_EQ(c->log_format, LogFormat::kAuto);
}

TEST(Config, TheDeployedExampleHasEveryKeyAndParses) {
  const std::string path = std::string(AGW_SOURCE_DIR) + "/gateway/deploy/angle-gateway.toml";
  auto c = load_config(path);
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->source, SourceKind::kHw);
  EXPECT_EQ(c->hw.device, "ads1015");
  EXPECT_EQ(c->hw.q0.offset, 17);
  EXPECT_EQ(c->hw.turns.pwm.duty_per_count, 0.4 / 1024.0);
  EXPECT_EQ(c->hw.data_timeout, std::chrono::milliseconds(500));
  EXPECT_EQ(c->key_file, "/etc/angle-gateway/key");
  // The deployment runs real-time (the end-to-end tests read these two from the same file).
  EXPECT_EQ(c->sched_priority, 40);
  EXPECT_TRUE(c->lock_memory);
  EXPECT_EQ(c->debug_tick_delay, std::chrono::microseconds(0));
  EXPECT_EQ(validate(*c), "");
}

TEST(Config, DebugTickDelayIsOffByDefaultAndBounded) {
  const auto d = parse_config("", "x.toml");
  ASSERT_TRUE(d) << d.error();
  EXPECT_EQ(d->debug_tick_delay, std::chrono::microseconds(0));
  const auto c = parse_config("[debug]\ntick_delay_us = 3000\n", "x.toml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->debug_tick_delay, std::chrono::microseconds(3000));
  const auto bad = parse_config("[debug]\ntick_delay_us = 2000000\n", "x.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("x.toml:2:"), std::string::npos) << bad.error();
}

TEST(Config, ValuesOfEveryType) {
  auto c = parse_config(R"(
[can]
interface = "vcan0"
fd = true
[frames]
angle_data_cycle_ms = 1
[source]
kind = "replay"
tick_us = 500
[replay]
path = "rec/run1.csv"
loop = true
on_end = "hold"
speed = 2.5
[process]
cpu_affinity = [1, 3]
sched_priority = 50
[log]
level = "debug"
format = "journal"
)",
                        "/etc/agw/gw.toml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->interface, "vcan0");
  EXPECT_TRUE(c->can_fd);
  EXPECT_EQ(c->angle_data_cycle, std::chrono::milliseconds(1));
  EXPECT_EQ(c->source, SourceKind::kReplay);
  EXPECT_EQ(c->tick_period, std::chrono::microseconds(500));
  EXPECT_EQ(c->replay.path, "/etc/agw/rec/run1.csv");  // relative to the file
  EXPECT_TRUE(c->replay.loop);
  EXPECT_EQ(c->replay.on_end, source::replay::ReplayEnd::kHold);
  EXPECT_EQ(c->replay.speed, 2.5);
  EXPECT_EQ(c->cpu_affinity, (std::vector<int>{1, 3}));
  EXPECT_EQ(c->sched_priority, 50);
  EXPECT_EQ(c->log_level, LogLevel::kDebug);
  EXPECT_EQ(c->log_format, LogFormat::kJournal);
}

TEST(Config, ScenarioNameStaysANameAFileIsResolved) {
  auto c = parse_config("[sim]\nscenario = \"fault-stuck-signal\"\n", "/etc/agw/gw.toml");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->sim_scenario, "fault-stuck-signal");
  c = parse_config("[sim]\nscenario = \"my.toml\"\n", "/etc/agw/gw.toml");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->sim_scenario, "/etc/agw/my.toml");
}

TEST(Config, SyntaxErrorHasFileLineColumn) {
  expect_error("[can]\ninterface = \"vcan0\n", "^/etc/agw/gw.toml:2:");
  expect_error("[can]\n\nfd = tru\n", "^/etc/agw/gw.toml:3:");
}

TEST(Config, UnknownKeysAreRefusedWithTheKnownOnes) {
  expect_error("[can]\ninterfce = \"vcan0\"\n",
               "^/etc/agw/gw.toml:2:1: unknown key 'can.interfce' (known keys of [can]: "
               "interface, fd, fd_brs, send_buffer)");
  expect_error("[cann]\n", "^/etc/agw/gw.toml:1:2: unknown key 'cann' (known sections: can, ");
  expect_error("[hw.turns.pwm]\ncarrier = 1\n",
               "^/etc/agw/gw.toml:2:1: unknown key 'hw.turns.pwm.carrier'");
}

TEST(Config, WrongTypesAndRanges) {
  expect_error("[can]\nfd = 1\n", "^/etc/agw/gw.toml:2:6: can.fd: expected a boolean");
  expect_error("[source]\ntick_us = 50\n", "gw.toml:2:11: source.tick_us: 50 is outside [100, ");
  expect_error("[frames]\nangle_data_cycle_ms = 70000\n",
               "angle_data_cycle_ms: 70000 ms is outside");
  expect_error("[replay]\non_end = \"pause\"\n",
               "gw.toml:2:10: replay.on_end: \"pause\" is not one of \"stop\", \"hold\"");
  expect_error("[replay]\nspeed = 0\n", "replay.speed: 0 is outside (0, 1000]");
  expect_error("[process]\ncpu_affinity = [1, \"2\"]\n",
               "process.cpu_affinity[1]: expected an integer");
  expect_error("can = 3\n", "^/etc/agw/gw.toml:1:7: can: expected a table");
  expect_error("[processing]\nradius_min = 1.5\nradius_max = 1.2\n",
               "radius_min (1.5) must be below processing.radius_max");
}

TEST(Config, MissingFileIsNamed) {
  auto c = load_config("/nonexistent/agw.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("/nonexistent/agw.toml: cannot open"), std::string::npos) << c.error();
}

TEST(Config, SourceSpecs) {
  GatewayConfig c;
  ASSERT_TRUE(apply_source_spec(c, "replay:/tmp/x.csv"));
  EXPECT_EQ(c.source, SourceKind::kReplay);
  EXPECT_EQ(c.replay.path, "/tmp/x.csv");
  ASSERT_TRUE(apply_source_spec(c, "sim:app-note-eval"));
  EXPECT_EQ(c.source, SourceKind::kSim);
  EXPECT_EQ(c.sim_scenario, "app-note-eval");
  ASSERT_TRUE(apply_source_spec(c, "hw"));
  EXPECT_EQ(c.source, SourceKind::kHw);
  EXPECT_FALSE(apply_source_spec(c, "replay:"));
  EXPECT_FALSE(apply_source_spec(c, "camera"));
  EXPECT_FALSE(apply_source_spec(c, "hw:extra"));
}

TEST(Config, CrossSectionChecks) {
  GatewayConfig c;
  c.source = SourceKind::kReplay;
  EXPECT_NE(validate(c).find("replay.path"), std::string::npos);
  c = GatewayConfig{};
  c.source = SourceKind::kHw;  // no device configured
  EXPECT_NE(validate(c).find("[hw] "), std::string::npos) << validate(c);
  c = GatewayConfig{};
  c.can_fd_brs = true;
  EXPECT_NE(validate(c).find("can.fd_brs"), std::string::npos);
  c = GatewayConfig{};
  EXPECT_EQ(validate(c), "");
}

}  // namespace
}  // namespace agw::gateway::app
