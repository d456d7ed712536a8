// SimSource on an injected clock: samples become due at epoch + t_s, bit-identical to the
// simulator, at most out.size() per read, faults on the scenario's schedule, and a stall
// pauses simulated time (counted) instead of replaying a burst.
#include "gateway/source/sim/sim_source.hpp"

#include <gtest/gtest.h>

#include <array>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"
#include "gateway/source/tests/source_test_support.hpp"

namespace agw::gateway::source::sim {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kT0 = 777 * 1000 * kMs;

calib::sim::Scenario scenario() {
  return *calib::sim::named_scenario("app-note");
}

TEST(SimSource, StartValidatesTheScenario) {
  auto bad = scenario();
  bad.sample_rate_hz = -1;
  SimSource s(bad);
  const auto failed = s.start();
  ASSERT_FALSE(failed);
  const std::string& what = failed.error().message;
  EXPECT_NE(what.find("sample_rate_hz"), std::string::npos) << what;
  std::array<calib::Sample, 4> out{};
  EXPECT_EQ(s.read(out, kT0).error(), make_error_code(source::SourceErrc::kNotStarted));
}

TEST(SimSource, PacedFromTheFirstReadAndIdenticalToTheSimulator) {
  SimSource s(scenario());
  ASSERT_TRUE(started(s.start()));
  EXPECT_EQ(s.name(), "sim:app-note");
  auto sim = calib::sim::Simulator::create(scenario());
  ASSERT_TRUE(sim);

  std::array<calib::Sample, 64> out{};
  auto n = s.read(out, kT0);  // epoch: only t = 0 is due
  ASSERT_EQ(*n, 1u);
  EXPECT_EQ(out[0].t_s, 0.0);
  EXPECT_EQ(s.sample_time_ns(out[0]), kT0);
  n = s.read(out, kT0 + kMs);  // 10 kHz: t = 0.1 … 1.0 ms
  ASSERT_EQ(*n, 10u);
  EXPECT_EQ(s.sample_time_ns(out[9]), kT0 + kMs);
  n = s.read(out, kT0 + kMs);  // nothing new
  EXPECT_EQ(*n, 0u);

  // Bit-identical to the simulator's own stream.
  SimSource s2(scenario());
  ASSERT_TRUE(started(s2.start()));
  std::array<calib::Sample, 256> all{};
  ASSERT_EQ(*s2.read(all, kT0), 1u);
  ASSERT_EQ(*s2.read(std::span(all).subspan(1), kT0 + 25 * kMs), 250u);
  for (std::size_t i = 0; i < 251; ++i) {
    const calib::Sample ref = sim->next();
    EXPECT_EQ(all[i].t_s, ref.t_s);
    EXPECT_EQ(all[i].sin_p, ref.sin_p);
    EXPECT_EQ(all[i].cos_n, ref.cos_n);
    EXPECT_EQ(all[i].q0, ref.q0);
  }
  EXPECT_EQ(s2.counters().samples, 251u);
}

TEST(SimSource, AtMostOutSizePerReadTheRestLater) {
  SimSource s(scenario());
  ASSERT_TRUE(started(s.start()));
  std::array<calib::Sample, 8> out{};
  ASSERT_EQ(*s.read(out, kT0), 1u);
  std::size_t total = 0;
  for (int i = 0; i < 10; ++i)
    total += *s.read(out, kT0 + 5 * kMs);  // 50 due
  EXPECT_EQ(total, 50u);
  EXPECT_EQ(s.counters().overruns, 0u);
}

TEST(SimSource, FaultsFollowTheSchedule) {
  auto sc = *calib::sim::named_scenario("fault-radius-collapse");  // [2, 4) s
  SimSource s(sc);
  ASSERT_TRUE(started(s.start()));
  std::array<calib::Sample, 256> out{};
  std::int64_t now = kT0;
  bool seen_before = false, seen_during = false;
  for (int ms = 0; ms <= 2500; ++ms, now += kMs) {
    const auto n = s.read(out, now);
    ASSERT_TRUE(n);
    if (*n == 0) continue;
    const bool active = s.last_truth().faults != 0;
    if (out[*n - 1].t_s < 2.0) seen_before = seen_before || active;
    if (out[*n - 1].t_s >= 2.01) seen_during = seen_during || active;
  }
  EXPECT_FALSE(seen_before);
  EXPECT_TRUE(seen_during);
}

TEST(SimSource, AStallPausesSimulatedTime) {
  SimSourceOptions o;
  o.max_lag = std::chrono::milliseconds(200);
  SimSource s(scenario(), o);
  ASSERT_TRUE(started(s.start()));
  std::array<calib::Sample, 4096> out{};
  ASSERT_EQ(*s.read(out, kT0), 1u);
  // One second without reads: 10 000 samples would be due. The first one, 999.9 ms late,
  // shifts the epoch: it is delivered as due now, and the stream continues from it.
  auto n = s.read(out, kT0 + 1000 * kMs);
  ASSERT_EQ(*n, 1u);
  EXPECT_EQ(out[0].t_s, 1e-4);
  EXPECT_EQ(s.sample_time_ns(out[0]), kT0 + 1000 * kMs);
  EXPECT_NEAR(static_cast<double>(s.counters().overruns), 9999.0, 1.0);  // 999.9 ms at 10 kHz
  EXPECT_EQ(s.skipped_ns(), 999'900'000);
  n = s.read(out, kT0 + 1001 * kMs);
  ASSERT_EQ(*n, 10u);
  EXPECT_NEAR(out[0].t_s, 2e-4, 1e-12);  // no gap in simulated time
  EXPECT_NEAR(out[9].t_s, 11e-4, 1e-12);
}

}  // namespace
}  // namespace agw::gateway::source::sim
