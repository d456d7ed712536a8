// TURNS enable/reset pulse sequences on a recording output, and the merge of GPIO edges by time.
#include "gateway/source/hw/turns_control.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "gateway/source/hw/edge_timeline.hpp"
#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {
namespace {

class RecordingOutput final : public LineOutput {
 public:
  explicit RecordingOutput(const std::int64_t& now) : now_(now) {}
  std::error_code set(bool v) noexcept override {
    log.emplace_back(now_, v);
    return fail ? std::make_error_code(std::errc::io_error) : std::error_code{};
  }
  std::vector<std::pair<std::int64_t, bool>> log;
  bool fail = false;

 private:
  const std::int64_t& now_;
};

using Log = std::vector<std::pair<std::int64_t, bool>>;

// Times in µs to keep the expectations readable; the datasheet values are configuration.
constexpr TurnsTiming kTiming{
    .enable_low_ns = 2'000'000, .reset_low_ns = 20'000'000, .gap_ns = 1'000'000};

// Calls service() every `step` ns until idle, like a timer would.
void run(TurnsPinControl& c, std::int64_t& now, std::int64_t step) {
  while (c.busy()) {
    now += step;
    ASSERT_FALSE(c.service(now));
  }
}

TEST(TurnsPinControl, EnablePulse) {
  std::int64_t now = 1'000'000'000;
  RecordingOutput out(now);
  TurnsPinControl c(&out, kTiming);
  ASSERT_FALSE(c.begin(TurnsAction::kEnable, now));
  EXPECT_TRUE(c.driving_low());
  EXPECT_EQ(c.next_deadline(), now + kTiming.enable_low_ns);
  const std::int64_t t0 = now;
  run(c, now, 100'000);
  EXPECT_EQ(out.log, (Log{{t0, false}, {t0 + 2'000'000, true}}));
  EXPECT_EQ(c.last_release_ns(), t0 + 2'000'000);
  EXPECT_EQ(c.pulses(), 1u);
  EXPECT_EQ(c.next_deadline(), TurnsPinControl::kNever);
}

TEST(TurnsPinControl, ResetAndEnableKeepsEveryStepItsLength) {
  std::int64_t now = 0;
  RecordingOutput out(now);
  TurnsPinControl c(&out, kTiming);
  ASSERT_FALSE(c.begin(TurnsAction::kResetAndEnable, now));
  run(c, now, 500'000);
  EXPECT_EQ(out.log,
            (Log{{0, false}, {20'000'000, true}, {21'000'000, false}, {23'000'000, true}}));
  EXPECT_EQ(c.pulses(), 2u);
}

TEST(TurnsPinControl, LateServiceLengthensNeverShortens) {
  std::int64_t now = 0;
  RecordingOutput out(now);
  TurnsPinControl c(&out, kTiming);
  ASSERT_FALSE(c.begin(TurnsAction::kResetAndEnable, now));
  now = 25'000'000;  // 5 ms late for the end of the reset pulse
  ASSERT_FALSE(c.service(now));
  now = 25'400'000;  // too early: the gap lasts 1 ms from when it really began
  ASSERT_FALSE(c.service(now));
  EXPECT_EQ(out.log.size(), 2u);
  run(c, now, 100'000);
  ASSERT_EQ(out.log.size(), 4u);
  EXPECT_EQ(out.log[2].first - out.log[1].first, 1'000'000);  // gap kept
  EXPECT_EQ(out.log[3].first - out.log[2].first, 2'000'000);  // enable pulse kept
}

TEST(TurnsPinControl, OneSequenceAtATime) {
  std::int64_t now = 0;
  RecordingOutput out(now);
  TurnsPinControl c(&out, kTiming);
  ASSERT_FALSE(c.begin(TurnsAction::kReset, now));
  EXPECT_EQ(c.begin(TurnsAction::kEnable, now), make_error_code(HwErrc::kBusy));
  run(c, now, 1'000'000);
  EXPECT_FALSE(c.begin(TurnsAction::kEnable, now));
}

TEST(TurnsPinControl, FailedSetReleasesTheLine) {
  std::int64_t now = 0;
  RecordingOutput out(now);
  out.fail = true;
  TurnsPinControl c(&out, kTiming);
  EXPECT_TRUE(c.begin(TurnsAction::kEnable, now));
  EXPECT_FALSE(c.busy());
  ASSERT_FALSE(out.log.empty());
  EXPECT_TRUE(out.log.back().second);  // last command: release
}

TEST(TurnsPinControl, ValidateRefusesMissingAndOverlappingTimings) {
  EXPECT_EQ(TurnsPinControl::validate(kTiming, TurnsAction::kResetAndEnable), "");
  EXPECT_NE(TurnsPinControl::validate(TurnsTiming{}, TurnsAction::kEnable).find("enable_low_ns"),
            std::string::npos);
  EXPECT_NE(
      TurnsPinControl::validate({.enable_low_ns = 1}, TurnsAction::kReset).find("reset_low_ns"),
      std::string::npos);
  EXPECT_NE(TurnsPinControl::validate({.enable_low_ns = 5, .reset_low_ns = 5}, TurnsAction::kEnable)
                .find("shorter"),
            std::string::npos);
  std::int64_t now = 0;
  RecordingOutput out(now);
  TurnsPinControl c(&out, TurnsTiming{});
  EXPECT_EQ(c.begin(TurnsAction::kEnable, 0), make_error_code(HwErrc::kConfigInvalid));
  EXPECT_TRUE(out.log.empty());  // nothing driven with an unusable timing
}

TEST(EdgeTimeline, MergesLinesByTime) {
  EdgeTimeline tl(16);
  TimedEdge ev{};
  // Q0's edges arrive first, then Q1's older ones: the queue sorts them.
  for (auto t : {10, 30, 50})
    ASSERT_FALSE(tl.push({t, LineRole::kQ0, true}, ev));
  for (auto t : {5, 20, 40})
    ASSERT_FALSE(tl.push({t, LineRole::kQ1, true}, ev));
  std::vector<std::int64_t> seen;
  tl.pop_until(30, [&](const TimedEdge& e) { seen.push_back(e.t_ns); });
  EXPECT_EQ(seen, (std::vector<std::int64_t>{5, 10, 20, 30}));
  seen.clear();
  tl.pop_until(1000, [&](const TimedEdge& e) { seen.push_back(e.t_ns); });
  EXPECT_EQ(seen, (std::vector<std::int64_t>{40, 50}));
  EXPECT_EQ(tl.size(), 0u);
}

TEST(EdgeTimeline, FullQueueHandsBackTheOldest) {
  EdgeTimeline tl(4);
  TimedEdge ev{};
  for (int t = 1; t <= 4; ++t)
    ASSERT_FALSE(tl.push({t, LineRole::kTurns, t % 2 == 1}, ev));
  ASSERT_TRUE(tl.push({5, LineRole::kTurns, true}, ev));
  EXPECT_EQ(ev.t_ns, 1);
  EXPECT_EQ(tl.size(), 4u);
  std::vector<std::int64_t> seen;
  tl.pop_until(100, [&](const TimedEdge& e) { seen.push_back(e.t_ns); });
  EXPECT_EQ(seen, (std::vector<std::int64_t>{2, 3, 4, 5}));
}

}  // namespace
}  // namespace agw::gateway::source::hw
