// TMAG6181 TURNS PWM decoding from edge timestamps: every count of the 11-bit range, both
// directions (including the 11-bit wrap), glitches, lost edges, jitter, wrong carriers and a
// lost carrier with recovery.
#include "gateway/source/hw/turns_decoder.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace agw::gateway::source::hw {
namespace {

struct Edge {
  std::int64_t t;
  bool rising;
};

// An ideal PWM for `count`: `periods` periods starting with a rising edge at t0. Returns the
// time after the last period (the next rising edge would be there).
std::int64_t pwm(std::vector<Edge>& out, std::int32_t count, std::int64_t t0, int periods,
                 const TurnsPwmConfig& c = {}, double carrier_hz = 0.0) {
  const double period = 1e9 / (carrier_hz > 0 ? carrier_hz : c.carrier_hz);
  const double duty = c.duty_at_zero + c.duty_per_count * count;
  for (int k = 0; k < periods; ++k) {
    const double start = static_cast<double>(t0) + k * period;
    out.push_back({static_cast<std::int64_t>(std::llround(start)), true});
    out.push_back({static_cast<std::int64_t>(std::llround(start + duty * period)), false});
  }
  return t0 + static_cast<std::int64_t>(std::llround(periods * period));
}

void feed(TurnsPwmDecoder& d, const std::vector<Edge>& edges) {
  for (const auto& e : edges) {
    d.advance_to(e.t);
    d.on_edge(e.t, e.rising);
  }
}

// Periods needed from a cold start: one to find the first rising edge, `average` to fill the
// window, `confirm` to agree, plus one spare.
int settle_periods(const TurnsPwmConfig& c) {
  return 1 + static_cast<int>(c.average_periods + c.confirm_periods) + 1;
}

TEST(TurnsPwmDecoder, DefaultConfigIsValid) {
  EXPECT_EQ(TurnsPwmDecoder::validate(TurnsPwmConfig{}), "");
}

TEST(TurnsPwmDecoder, EveryCountOfTheElevenBitRange) {
  const TurnsPwmConfig c;
  int failures = 0;
  for (std::int32_t count = -1024; count <= 1023; ++count) {
    TurnsPwmDecoder d(c);
    std::vector<Edge> e;
    const std::int64_t end = pwm(e, count, 1'000'000, settle_periods(c), c);
    feed(d, e);
    d.advance_to(end);
    if (d.count() != std::optional<std::int32_t>(count)) {
      ADD_FAILURE() << "count " << count << " decoded as "
                    << (d.count() ? std::to_string(*d.count()) : "nothing");
      if (++failures > 10) break;
    }
  }
}

TEST(TurnsPwmDecoder, AnotherDutySlopeIsData) {
  // A negative slope (count up → duty down), wider range: the mapping is configuration.
  TurnsPwmConfig c;
  c.duty_per_count = -0.45 / 1024.0;
  ASSERT_EQ(TurnsPwmDecoder::validate(c), "");
  for (std::int32_t count : {-1024, -513, -1, 0, 1, 700, 1023}) {
    TurnsPwmDecoder d(c);
    std::vector<Edge> e;
    const auto end = pwm(e, count, 0, settle_periods(c), c);
    feed(d, e);
    d.advance_to(end);
    EXPECT_EQ(d.count(), std::optional<std::int32_t>(count));
  }
}

// Counts held for `hold` periods each, one after the other, on one decoder.
void run_sequence(const std::vector<std::int32_t>& counts, int hold, const TurnsPwmConfig& c) {
  TurnsPwmDecoder d(c);
  std::int64_t t = 5'000'000;
  for (std::int32_t count : counts) {
    std::vector<Edge> e;
    const auto end = pwm(e, count, t, hold, c);
    feed(d, e);
    d.advance_to(end);
    t = end;
    EXPECT_EQ(d.count(), std::optional<std::int32_t>(count)) << "while holding " << count;
  }
}

TEST(TurnsPwmDecoder, UpAndDownThroughTheWrap) {
  const TurnsPwmConfig c;
  // A change moves the mean duty through the averaging window; a full window plus confirmation
  // later the new count is out. Held for settle_periods each (3.6 ms at 2.5 kHz).
  std::vector<std::int32_t> up, down;
  for (std::int32_t k = 1018; k != -1019; k = k == 1023 ? -1024 : k + 1)
    up.push_back(k);
  for (std::int32_t k = -1019; k != 1018; k = k == -1024 ? 1023 : k - 1)
    down.push_back(k);
  run_sequence(up, settle_periods(c), c);    // clockwise: … 1022, 1023, −1024, −1023 …
  run_sequence(down, settle_periods(c), c);  // counter-clockwise, back through the wrap
  run_sequence({0, 1, 2, 1, 0, -1, -2, -1, 0}, settle_periods(c), c);
}

TEST(TurnsPwmDecoder, SpikesAreRemoved) {
  const TurnsPwmConfig c;  // min_pulse 2 µs
  TurnsPwmDecoder d(c);
  std::vector<Edge> clean;
  const auto end = pwm(clean, 321, 0, 40, c);
  // A 500 ns spike in every high phase (low glitch) and in every low phase (high glitch).
  std::vector<Edge> e;
  for (std::size_t i = 0; i + 1 < clean.size(); i += 2) {
    const auto rise = clean[i].t, fall = clean[i + 1].t;
    e.push_back(clean[i]);
    e.push_back({rise + 10'000, false});
    e.push_back({rise + 10'500, true});
    e.push_back(clean[i + 1]);
    e.push_back({fall + 20'000, true});
    e.push_back({fall + 20'500, false});
  }
  feed(d, e);
  d.advance_to(end);
  EXPECT_EQ(d.count(), std::optional<std::int32_t>(321));
  EXPECT_EQ(d.stats().glitches, 80u);  // two per period, each removed as a pair of edges
  EXPECT_EQ(d.stats().edges_lost, 0u);
}

TEST(TurnsPwmDecoder, LostEdgeRestartsThePeriodOnly) {
  const TurnsPwmConfig c;
  TurnsPwmDecoder d(c);
  std::vector<Edge> e;
  const auto end = pwm(e, -77, 0, 30, c);
  e.erase(e.begin() + 21);  // a falling edge the kernel queue dropped
  feed(d, e);
  d.advance_to(end);
  EXPECT_EQ(d.count(), std::optional<std::int32_t>(-77));
  EXPECT_EQ(d.stats().edges_lost, 1u);
}

TEST(TurnsPwmDecoder, TimestampJitterIsAveragedOut) {
  // One count is 0.4/1024 · 400 µs = 156 ns of high time. Each edge jitters uniformly by
  // ±40 ns, so one period's duty is off by up to ±80 ns = ±0.51 count; the mean of 8 periods
  // has σ ≈ 0.07 count (11.5 ns), far inside max_fraction (0.35).
  const TurnsPwmConfig c;
  std::mt19937 rng(6180);
  std::uniform_int_distribution<int> jitter(-40, 40);
  for (std::int32_t count : {-1024, -300, 0, 5, 512, 1023}) {
    TurnsPwmDecoder d(c);
    std::vector<Edge> e;
    const auto end = pwm(e, count, 0, 3 * settle_periods(c), c);
    for (auto& x : e)
      x.t += jitter(rng);
    feed(d, e);
    d.advance_to(end + 100);
    EXPECT_EQ(d.count(), std::optional<std::int32_t>(count));
  }
}

TEST(TurnsPwmDecoder, WrongCarrierIsNotACount) {
  const TurnsPwmConfig c;  // 2.5 kHz ± 25 %
  TurnsPwmDecoder d(c);
  std::vector<Edge> e;
  const auto end = pwm(e, 10, 0, 30, c, 1000.0);  // 1 kHz
  feed(d, e);
  d.advance_to(end);
  EXPECT_FALSE(d.count().has_value());
  EXPECT_EQ(d.state(), TurnsState::kWaitingCarrier);
  EXPECT_GE(d.stats().bad_periods, 28u);
}

TEST(TurnsPwmDecoder, LostCarrierInvalidatesAndRecovers) {
  const TurnsPwmConfig c;  // lost after 5 periods = 2 ms
  TurnsPwmDecoder d(c);
  std::vector<Edge> e;
  std::int64_t t = pwm(e, 42, 0, settle_periods(c), c);
  feed(d, e);
  d.advance_to(t);
  ASSERT_EQ(d.count(), std::optional<std::int32_t>(42));
  ASSERT_EQ(d.state(), TurnsState::kValid);
  // The line stops (stuck high after a last rising edge at t): still valid for < 5 periods…
  d.on_edge(t, true);
  d.advance_to(t + 4 * d.period_ns());
  EXPECT_EQ(d.count(), std::optional<std::int32_t>(42));
  // …and invalid after.
  d.advance_to(t + 6 * d.period_ns());
  EXPECT_FALSE(d.count().has_value());
  EXPECT_EQ(d.state(), TurnsState::kCarrierLost);
  EXPECT_EQ(d.stats().carrier_losses, 1u);
  // Edges return with another count (rotated while the carrier was away).
  t += 20 * d.period_ns();
  e.clear();
  const std::int64_t end = pwm(e, -3, t, settle_periods(c), c);
  feed(d, e);
  d.advance_to(end);
  EXPECT_EQ(d.count(), std::optional<std::int32_t>(-3));
  EXPECT_EQ(d.state(), TurnsState::kValid);
  EXPECT_EQ(d.stats().carrier_losses, 1u);
}

TEST(TurnsPwmDecoder, ResetForgetsTheCount) {
  const TurnsPwmConfig c;
  TurnsPwmDecoder d(c);
  std::vector<Edge> e;
  const auto end = pwm(e, 9, 0, settle_periods(c), c);
  feed(d, e);
  d.advance_to(end);
  ASSERT_TRUE(d.count().has_value());
  d.reset();
  EXPECT_FALSE(d.count().has_value());
  EXPECT_EQ(d.state(), TurnsState::kWaitingCarrier);
  EXPECT_GE(d.stats().periods, 1u);  // statistics survive a reset
}

TEST(TurnsPwmDecoder, ValidateNamesTheProblem) {
  TurnsPwmConfig c;
  c.duty_per_count = 0.5 / 1024.0;  // count −1024 → 0 % duty: no edges at all
  EXPECT_NE(TurnsPwmDecoder::validate(c).find("inside (0, 1)"), std::string::npos);
  c = {};
  c.min_pulse_ns = 50'000;  // longer than the 40 µs pulse of count −1024
  EXPECT_NE(TurnsPwmDecoder::validate(c).find("min_pulse_ns"), std::string::npos);
  c = {};
  c.average_periods = 0;
  EXPECT_NE(TurnsPwmDecoder::validate(c).find("average_periods"), std::string::npos);
}

}  // namespace
}  // namespace agw::gateway::source::hw
