// HwSource's GPIO logic on a fake chip replaying recorded line-event sequences: Q0/Q1 edges
// merged into the ADC samples by time, level mode, TURNS decoding in the sample stream (and its
// loss), the TURNS enable pulse on the shared open-drain line, and SLEEP.
#include <gtest/gtest.h>

#include "gateway/source/hw/hw_source.hpp"
#include "gateway/source/hw/tests/hw_rig.hpp"
#include "gateway/source/tests/source_test_support.hpp"

namespace agw::gateway::source::hw::test {
namespace {

constexpr std::int64_t kBase = 100'000'000'000;  // the recorded sequence starts at 100 s

std::string data_file(const char* name) {
  return std::string(AGW_SOURCE_DIR) + "/gateway/source/hw/tests/data/" + name;
}

std::vector<calib::Sample> read_all(HwSource& src, std::int64_t now, std::size_t max = 256) {
  std::vector<calib::Sample> out(max);
  auto n = src.read(out, now);
  EXPECT_TRUE(n.has_value()) << (n ? "" : n.error().message());
  out.resize(n.value_or(0));
  return out;
}

// ADC samples every ms at 0.5 + k ms after `kBase`.
void push_samples(Rig& rig, int from_ms, int to_ms) {
  for (int k = from_ms; k < to_ms; ++k)
    rig.push({k, 0, 0, 0}, kBase + k * kMs + kMs / 2);
}

double ms_of(const calib::Sample& s) {
  return (s.t_s - 100.0) * 1000.0;
}

TEST(HwSourceGpio, RecordedSequenceMergedByTime) {
  Rig rig;
  rig.cfg.turns.enabled = true;
  rig.cfg.turns.line.offset = kTurnsLine;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  EXPECT_EQ(rig.gpio.line(kQ0Line).requested, Requested::kEdges);
  EXPECT_EQ(rig.gpio.line(kTurnsLine).requested, Requested::kEdges);
  ASSERT_EQ(rig.gpio.load_gpiomon(data_file("q_turns_gpiomon.txt")), 204u);

  push_samples(rig, 0, 40);
  rig.now = kBase + 41 * kMs;  // everything (edges and records) is in the past
  auto s = read_all(src, rig.now);
  ASSERT_EQ(s.size(), 40u);
  for (const auto& x : s) {
    const double t = ms_of(x);
    SCOPED_TRACE(testing::Message() << "sample at " << t << " ms");
    // Latch states valid at t (recorded: Q1 ↑ 12.3, Q0 ↑ 25.7, Q1 ↓ 31.1 ms).
    EXPECT_EQ(x.q1, t >= 12.3 && t < 31.1);
    EXPECT_EQ(x.q0, t >= 25.7);
    // TURNS: the first count needs a full window + confirmation (9 periods, 3.6 ms); the
    // change at 20 ms shows within a window + confirmation (~3 ms).
    if (t < 3.5) {
      EXPECT_FALSE(x.has_quadrant_count);
    } else if (t >= 4.0 && t < 20.0) {
      ASSERT_TRUE(x.has_quadrant_count);
      EXPECT_EQ(x.quadrant_count, 3);
    } else if (t >= 20.0 && t < 24.0) {
      ASSERT_TRUE(x.has_quadrant_count);
      EXPECT_TRUE(x.quadrant_count == 3 || x.quadrant_count == 4) << x.quadrant_count;
    } else if (t >= 24.0) {
      ASSERT_TRUE(x.has_quadrant_count);
      EXPECT_EQ(x.quadrant_count, 4);
    }
  }
  EXPECT_EQ(src.hw_counters().edges, 204u);
  EXPECT_EQ(src.hw_counters().late_edges, 0u);
  EXPECT_EQ(src.turns_state(), TurnsState::kValid);

  // The carrier stops (last edge 40.0 ms): valid up to 5 periods (2 ms) later, then not.
  push_samples(rig, 40, 46);
  auto later = read_all(src, kBase + 47 * kMs);
  ASSERT_EQ(later.size(), 6u);
  for (const auto& x : later) {
    const double t = ms_of(x);
    EXPECT_EQ(x.has_quadrant_count, t < 42.0) << t;
  }
  EXPECT_EQ(src.turns_state(), TurnsState::kCarrierLost);
  EXPECT_EQ(src.hw_counters().turns_carrier_losses, 1u);
  EXPECT_TRUE(src.take_flags() & hw_flag::kTurnsInvalid);
}

TEST(HwSourceGpio, MirroredOrientationInvertsQ0AndTheCount) {
  Rig rig;
  rig.cfg.orientation = Orientation::kMirrored;
  rig.cfg.turns.enabled = true;
  rig.cfg.turns.line.offset = kTurnsLine;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  rig.gpio.load_gpiomon(data_file("q_turns_gpiomon.txt"));
  push_samples(rig, 0, 20);
  auto s = read_all(src, kBase + 21 * kMs);
  ASSERT_EQ(s.size(), 20u);
  const auto& x = s[15];  // 15.5 ms: Q1 = 1, Q0 = 0, TI count 3
  EXPECT_EQ(x.q1, true);
  EXPECT_EQ(x.q0, true);  // !Q0
  ASSERT_TRUE(x.has_quadrant_count);
  EXPECT_EQ(x.quadrant_count, -3);
  EXPECT_EQ(src.mapping(), PinMapping::make(Orientation::kMirrored, +1));
}

TEST(HwSourceGpio, EdgeAfterItsSampleIsLateButApplied) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  push_samples(rig, 0, 5);
  ASSERT_EQ(read_all(src, kBase + 6 * kMs).size(), 5u);
  // An edge at 2.0 ms shows up only now (its sample at 2.5 ms already went out with Q0 = 0).
  rig.gpio.edge(kQ0Line, kBase + 2 * kMs, true);
  push_samples(rig, 5, 7);
  auto s = read_all(src, kBase + 8 * kMs);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_TRUE(s[0].q0);
  EXPECT_EQ(src.hw_counters().late_edges, 1u);
  EXPECT_TRUE(src.take_flags() & hw_flag::kLateEdge);
}

TEST(HwSourceGpio, MissedEdgeIsCounted) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  rig.gpio.edge(kQ1Line, kBase + 1 * kMs, true);
  rig.gpio.edge(kQ1Line, kBase + 2 * kMs, true);  // the falling edge between was lost
  push_samples(rig, 0, 4);
  auto s = read_all(src, kBase + 5 * kMs);
  ASSERT_EQ(s.size(), 4u);
  EXPECT_TRUE(s[3].q1);  // the state is the last edge's direction, whatever was lost
  EXPECT_EQ(src.hw_counters().edges_lost, 1u);
}

TEST(HwSourceGpio, LevelModeReadsTheLinesWithTheBlock) {
  Rig rig;
  rig.cfg.latch_mode = LatchMode::kLevel;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  EXPECT_EQ(rig.gpio.line(kQ0Line).requested, Requested::kInput);
  rig.gpio.line(kQ0Line).value = true;
  push_samples(rig, 0, 3);
  auto s = read_all(src, kBase + 4 * kMs);
  ASSERT_EQ(s.size(), 3u);
  for (const auto& x : s) {
    EXPECT_TRUE(x.q0);
    EXPECT_FALSE(x.q1);
  }
  rig.gpio.line(kQ0Line).value = false;
  rig.gpio.line(kQ1Line).value = true;
  push_samples(rig, 3, 4);
  s = read_all(src, kBase + 5 * kMs);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_FALSE(s[0].q0);
  EXPECT_TRUE(s[0].q1);
}

TEST(HwSourceGpio, InvertedLatchLinesAreRequestedActiveLow) {
  Rig rig;
  rig.cfg.q0.active_low = true;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  EXPECT_TRUE(rig.gpio.line(kQ0Line).last_request.active_low);
  EXPECT_FALSE(rig.gpio.line(kQ1Line).last_request.active_low);
}

TurnsTiming test_timing() {
  // Placeholders in the range of a few ms, not datasheet values (those are configuration).
  return {.enable_low_ns = 2 * kMs, .reset_low_ns = 20 * kMs, .gap_ns = 1 * kMs};
}

TEST(HwSourceGpio, EnableAtStartPulsesTheSharedTurnsLine) {
  Rig rig;
  rig.cfg.turns.enabled = true;
  rig.cfg.turns.line.offset = kTurnsLine;
  rig.cfg.turns.timing = test_timing();
  rig.cfg.turns.at_start = TurnsStartAction::kEnable;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  auto& turns = rig.gpio.line(kTurnsLine);
  EXPECT_TRUE(turns.driven.empty());  // the action runs from read(), on the caller's clock

  rig.now = kBase;
  (void)read_all(src, rig.now);
  // The edge request gave way to an open-drain output pulled low.
  EXPECT_EQ(turns.requested, Requested::kOutput);
  EXPECT_TRUE(turns.last_request.open_drain);
  ASSERT_EQ(turns.driven.size(), 1u);
  EXPECT_EQ(turns.driven[0], std::make_pair(kBase, false));
  EXPECT_EQ(src.turns_state(), TurnsState::kDriving);

  rig.now = kBase + 1 * kMs;
  (void)read_all(src, rig.now);
  EXPECT_EQ(turns.requested, Requested::kOutput);  // still held
  rig.now = kBase + 2 * kMs;
  (void)read_all(src, rig.now);
  EXPECT_EQ(turns.requested, Requested::kEdges);  // released: back to reading the PWM
  EXPECT_EQ(turns.driven,
            (std::vector<std::pair<std::int64_t, bool>>{{kBase, false}, {kBase + 2 * kMs, true}}));
  EXPECT_EQ(turns.history,
            (std::vector<Requested>{Requested::kEdges, Requested::kOutput, Requested::kEdges}));
  EXPECT_EQ(src.turns_state(), TurnsState::kWaitingCarrier);
  EXPECT_EQ(src.hw_counters().turns_pulses, 1u);
}

TEST(HwSourceGpio, EnableIfNoCarrierLeavesARunningCounterAlone) {
  for (bool carrier : {true, false}) {
    SCOPED_TRACE(carrier ? "carrier present" : "no carrier");
    Rig rig;
    rig.cfg.turns.enabled = true;
    rig.cfg.turns.line.offset = kTurnsLine;
    rig.cfg.turns.timing = test_timing();
    rig.cfg.turns.drive.offset = 9;  // a separate transistor driver this time
    rig.cfg.turns.drive.active_low = true;
    rig.cfg.turns.at_start = TurnsStartAction::kEnableIfNoCarrier;
    auto src = rig.make();
    ASSERT_TRUE(started(src.start()));
    if (carrier) rig.gpio.load_gpiomon(data_file("q_turns_gpiomon.txt"));
    auto& drive = rig.gpio.line(9);
    ASSERT_EQ(drive.driven.size(), 1u);  // initial: released
    EXPECT_TRUE(drive.driven[0].second);
    // Watch for (lost_after 5 + confirm 2 + 2) periods = 3.6 ms on the caller's clock; no ADC
    // data is needed for that.
    for (std::int64_t t = kBase; t <= kBase + 10 * kMs; t += kMs / 2) {
      rig.now = t;
      std::vector<calib::Sample> out(16);
      (void)src.read(out, t);
    }
    if (carrier) {
      EXPECT_EQ(drive.driven.size(), 1u);  // never pulsed
      EXPECT_EQ(src.hw_counters().turns_pulses, 0u);
    } else {
      ASSERT_EQ(drive.driven.size(), 3u);
      EXPECT_FALSE(drive.driven[1].second);
      EXPECT_TRUE(drive.driven[2].second);
      EXPECT_GE(drive.driven[1].first, kBase + 3 * kMs);
      EXPECT_EQ(drive.driven[2].first - drive.driven[1].first, 2 * kMs);
      EXPECT_EQ(src.hw_counters().turns_pulses, 1u);
    }
  }
}

TEST(HwSourceGpio, ResetActionOnRequestAndBusy) {
  Rig rig;
  rig.cfg.turns.enabled = true;
  rig.cfg.turns.line.offset = kTurnsLine;
  rig.cfg.turns.timing = test_timing();
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  rig.now = kBase;
  ASSERT_FALSE(src.turns_action(TurnsAction::kResetAndEnable, rig.now));
  EXPECT_EQ(src.turns_action(TurnsAction::kEnable, rig.now), make_error_code(HwErrc::kBusy));
  for (std::int64_t t = kBase; t <= kBase + 30 * kMs; t += kMs / 4) {
    rig.now = t;
    std::vector<calib::Sample> out(4);
    (void)src.read(out, t);
  }
  const auto& d = rig.gpio.line(kTurnsLine).driven;
  ASSERT_EQ(d.size(), 4u);  // low (reset), release, low (enable), release
  EXPECT_EQ(d[1].first - d[0].first, 20 * kMs);
  EXPECT_EQ(d[2].first - d[1].first, 1 * kMs);
  EXPECT_EQ(d[3].first - d[2].first, 2 * kMs);
  EXPECT_EQ(std::vector<bool>({d[0].second, d[1].second, d[2].second, d[3].second}),
            std::vector<bool>({false, true, false, true}));
  EXPECT_EQ(rig.gpio.line(kTurnsLine).requested, Requested::kEdges);
  EXPECT_EQ(src.hw_counters().turns_pulses, 2u);
}

TEST(HwSourceGpio, SleepDropsSamplesUntilSettled) {
  Rig rig;
  rig.cfg.sleep.offset = kSleepLine;
  rig.cfg.wake_settle = std::chrono::milliseconds(2);
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  auto& sleep = rig.gpio.line(kSleepLine);
  ASSERT_EQ(sleep.driven.size(), 1u);
  EXPECT_TRUE(sleep.driven[0].second);  // awake (SLEEP is active low)
  ASSERT_FALSE(src.set_sleep(true, kBase));
  EXPECT_FALSE(sleep.driven.back().second);
  push_samples(rig, 0, 3);
  EXPECT_EQ(read_all(src, kBase + 4 * kMs).size(), 0u);
  ASSERT_FALSE(src.set_sleep(false, kBase + 4 * kMs));
  push_samples(rig, 3, 9);  // 3.5 … 8.5 ms; settled from 6 ms
  auto s = read_all(src, kBase + 10 * kMs);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_NEAR(ms_of(s[0]), 6.5, 1e-6);  // t_s ≈ 100 s as a double: ~1e-11 s resolution
  EXPECT_EQ(src.hw_counters().dropped_asleep, 6u);
}

TEST(HwSourceGpio, GpioReadErrorsAreCountedNotFatal) {
  Rig rig;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));
  rig.gpio.line(kQ0Line).fail_reads = true;
  push_samples(rig, 0, 2);
  EXPECT_EQ(read_all(src, kBase + 3 * kMs).size(), 2u);
  EXPECT_GE(src.hw_counters().gpio_errors, 1u);
  EXPECT_TRUE(src.take_flags() & hw_flag::kGpioError);
}

TEST(HwSourceGpio, LineTakenElsewhereFailsStartWithItsName) {
  Rig rig;
  rig.gpio.line(kQ1Line).requested = Requested::kInput;  // someone else holds it
  auto src = rig.make();
  const auto failed = src.start();
  ASSERT_FALSE(failed);
  const std::string& what = failed.error().message;
  EXPECT_EQ(failed.error().code, make_error_code(HwErrc::kGpioUnavailable)) << what;
  EXPECT_NE(what.find("hw: GPIO line 4 of fake chip busy"), std::string::npos) << what;
  EXPECT_EQ(rig.gpio.line(kQ0Line).requested, Requested::kNone);  // released again
  EXPECT_EQ(rig.tree.read("buffer/enable"), "0");
}

TEST(HwSourceGpio, ConfigErrorsNameTheField) {
  Rig rig;
  rig.cfg.turns.enabled = true;
  rig.cfg.turns.line.offset = kQ0Line;  // same line twice
  auto src = rig.make();
  const auto failed = src.start();
  ASSERT_FALSE(failed);
  const std::string& what = failed.error().message;
  EXPECT_EQ(failed.error().code, make_error_code(HwErrc::kConfigInvalid)) << what;
  EXPECT_NE(what.find("q0 and turns.line: both use GPIO line 3"), std::string::npos) << what;

  HwSourceConfig c = rig.cfg;
  c.turns.line.offset = kTurnsLine;
  c.turns.at_start = TurnsStartAction::kEnable;  // without timings
  EXPECT_NE(validate_config(c).find("turns.at_start: turns.enable_low_ns must be set"),
            std::string::npos);
  c.turns.at_start = TurnsStartAction::kNone;
  c.q1.offset = -1;
  EXPECT_NE(validate_config(c).find("q0/q1"), std::string::npos);
}

}  // namespace
}  // namespace agw::gateway::source::hw::test
