// Hall latches (Gray code, hysteresis, misalignment) and the TMAG6181 quadrant counter
// (both directions, wrap, sleep-mode sampling).
#include <gtest/gtest.h>

#include <cmath>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

#include "sim_test_support.hpp"

namespace agw::calib::sim {
namespace {

using test::named;
using test::run;
using test::wrap360;

Scenario slow_sweep(double misalignment, double hysteresis) {
  Scenario sc = named("ideal");
  sc.sensor.hall.misalignment_deg = misalignment;
  sc.sensor.hall.hysteresis_deg = hysteresis;
  sc.sensor.counter.enabled = true;
  // ±1 turn and back: every edge is crossed in both directions, 0.0072° per sample.
  sc.motion.segments = {Sweep{360.0, 20.0, 1.0, SweepShape::kTriangle}};
  sc.sample_rate_hz = 10000.0;
  return sc;
}

TEST(Hall, GrayCodeOfTheFieldQuadrant) {
  const auto r = run(slow_sweep(0.0, 0.0));
  ASSERT_FALSE(r.samples.empty());
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const double a = wrap360(r.truth[i].field_deg);
    if (std::abs(std::remainder(a, 90.0)) < 0.01) continue;  // exactly on an edge
    const auto& s = r.samples[i];
    const int q1q0 = (s.q1 ? 2 : 0) | (s.q0 ? 1 : 0);
    const int expected = a < 90 ? 0b00 : a < 180 ? 0b10 : a < 270 ? 0b11 : 0b01;
    ASSERT_EQ(q1q0, expected) << "field " << a;
    ASSERT_EQ(s.q0, std::sin(a * std::numbers::pi / 180) < 0);
    ASSERT_EQ(s.q1, std::cos(a * std::numbers::pi / 180) < 0);
  }
}

/// Field angles (wrapped) at which q0 switched, split by direction of motion.
struct Edges {
  std::vector<double> rising_motion, falling_motion;
};
Edges q0_edges(const test::Run& r) {
  Edges e;
  for (std::size_t i = 1; i < r.samples.size(); ++i) {
    if (r.samples[i].q0 == r.samples[i - 1].q0) continue;
    (r.truth[i].shaft_velocity_dps > 0 ? e.rising_motion : e.falling_motion)
        .push_back(wrap360(r.truth[i].field_deg));
  }
  return e;
}

TEST(Hall, HysteresisWidthAndMisalignmentMoveTheEdges) {
  const auto r = run(slow_sweep(20.0, 3.0));
  const auto e = q0_edges(r);
  ASSERT_FALSE(e.rising_motion.empty());
  ASSERT_FALSE(e.falling_motion.empty());
  // Q0 edges are where θ + 20° = 0° or 180°, i.e. θ = 160° and 340°, moved by ±1.5°
  // (half the hysteresis) in the direction of motion. 0.015°: sample spacing 0.0072°.
  for (double a : e.rising_motion) {
    const double edge = a < 250 ? 160.0 : 340.0;
    EXPECT_NEAR(a, edge + 1.5, 0.015);
  }
  for (double a : e.falling_motion) {
    const double edge = a < 250 ? 160.0 : 340.0;
    EXPECT_NEAR(a, edge - 1.5, 0.015);
  }
}

TEST(Counter, CountsQuadrantsBothWaysAndReturnsToItsStart) {
  Scenario sc = slow_sweep(0.0, 0.0);
  sc.sensor.counter.initial = 5;
  const auto r = run(sc);
  int peak = -10000, trough = 10000;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const auto& s = r.samples[i];
    ASSERT_TRUE(s.has_quadrant_count);
    const double a = r.truth[i].field_deg;
    if (std::abs(std::remainder(a, 90.0)) < 0.01) continue;
    // +1 per quadrant boundary towards increasing θ.
    ASSERT_EQ(s.quadrant_count, 5 + static_cast<int>(std::floor(a / 90.0))) << a;
    peak = std::max(peak, s.quadrant_count);
    trough = std::min(trough, s.quadrant_count);
  }
  EXPECT_EQ(peak, 5 + 3);    // up to +360° (just below the 4th boundary, then exactly at it)
  EXPECT_EQ(trough, 5 - 4);  // down to −360°
  EXPECT_EQ(r.samples.back().quadrant_count, 5 + (r.truth.back().field_deg >= 0 ? 0 : -1));
}

TEST(Counter, ElevenBitTwosComplementWraps) {
  Scenario sc = named("ideal");
  sc.sensor.counter.enabled = true;
  sc.sensor.counter.initial = 1020;
  sc.motion.segments = {ConstantSpeed{1.0, 360.0 * 2 + 45}};  // 8 boundaries up
  const auto r = run(sc);
  EXPECT_EQ(r.samples.back().quadrant_count, 1020 + 8 - 2048);
  sc.sensor.counter.initial = -1022;
  sc.motion.segments = {ConstantSpeed{1.0, -(360.0 + 45)}};  // 5 boundaries down
  const auto d = run(sc);
  EXPECT_EQ(d.samples.back().quadrant_count, -1022 - 5 + 2048);
}

TEST(Counter, SixThousandRpmAwakeIsCountedExactly) {
  const auto r = run(named("fast-6000rpm-tmag6181"));
  ASSERT_FALSE(r.samples.empty());
  // Hysteresis 3° and misalignment 20°: compare away from the edges (±2°).
  const double mis = 20.0;
  std::size_t checked = 0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const double h = r.truth[i].field_deg + mis;
    if (std::abs(std::remainder(h, 90.0)) < 2.0) continue;
    const int expected = static_cast<int>(std::floor(h / 90.0));  // counter starts at 0 at θ+20
    ASSERT_EQ(r.samples[i].quadrant_count, expected) << i;
    ++checked;
  }
  EXPECT_GT(checked, r.samples.size() / 2);
  EXPECT_EQ(r.truth.back().counter_ambiguous_steps, 0u);
}

TEST(Counter, SleepLeavesAGapAndSlowMotionIsStillCounted) {
  const Scenario sc = named("tmag6181-sleep");
  const auto r = run(sc);
  // 4 s at 10 kHz minus the 2 s window.
  EXPECT_EQ(r.samples.size(), 20000u);
  for (const auto& s : r.samples)
    ASSERT_FALSE(s.t_s >= 1.0 && s.t_s < 3.0) << s.t_s;
  // The first sample after the window is at 3.0 s and the counter has followed 2 turns.
  std::size_t wake = 0;
  while (r.samples[wake].t_s < 1.0)
    ++wake;
  EXPECT_DOUBLE_EQ(r.samples[wake].t_s, 3.0);
  EXPECT_EQ(r.samples[wake].quadrant_count - r.samples[wake - 1].quadrant_count, 8);
  EXPECT_EQ(r.truth.back().counter_ambiguous_steps, 0u);
}

TEST(Counter, FastMotionDuringSleepIsMiscounted) {
  const auto r = run(named("tmag6181-sleep-fast"));
  std::size_t wake = 0;
  while (r.samples[wake].t_s < 0.5)
    ++wake;
  const int counted = r.samples[wake].quadrant_count - r.samples[wake - 1].quadrant_count;
  const double true_quadrants = (r.truth[wake].field_deg - r.truth[wake - 1].field_deg) / 90.0;
  // 36 000 deg/s sampled every 25.6 ms: 921.6° (10.24 quadrants) between two looks, so the
  // counter sees about +0.24 quadrant per look: far fewer counts than the 400 real ones.
  EXPECT_NEAR(true_quadrants, 400.0, 1.0);
  EXPECT_LT(std::abs(counted), 100);
  // Awake again, it counts exactly (check a quarter turn later).
  const std::size_t later = wake + 50;  // 50 samples at 20 kHz = 90°
  EXPECT_EQ(r.samples[later].quadrant_count - r.samples[wake].quadrant_count, 1);
}

TEST(Counter, AdaptiveSleepModesKeepUpWithinTheirSpeed) {
  // Low-power ladder: at most 25.6 ms between looks; at 900 deg/s that is 23°, below a
  // quadrant, so every boundary is counted. Active-turns: at most 1.6 ms, i.e. 57.6° even at
  // 6000 rpm.
  Scenario sc = named("tmag6181-sleep");
  sc.motion.segments = {Hold{1.0}, ConstantSpeed{2.0, 900.0}, Hold{0.5}};
  sc.sleep = {SleepWindow{0.5, 3.25, SleepMode::kLowPower, 1.0}};
  auto r = run(sc);
  std::size_t wake = 0;
  while (r.samples[wake].t_s < 0.5)
    ++wake;
  EXPECT_EQ(r.samples[wake].quadrant_count - r.samples[wake - 1].quadrant_count, 20);

  sc.sample_rate_hz = 20000.0;
  sc.motion.segments = {Hold{1.0}, ConstantSpeed{1.0, 36000.0}, Hold{0.5}};
  sc.sleep = {SleepWindow{0.5, 2.25, SleepMode::kActiveTurns, 1.0}};
  r = run(sc);
  wake = 0;
  while (r.samples[wake].t_s < 0.5)
    ++wake;
  EXPECT_EQ(r.samples[wake].quadrant_count - r.samples[wake - 1].quadrant_count, 400);
  EXPECT_EQ(r.truth.back().counter_ambiguous_steps, 0u);

  // The same motion seen every 25.6 ms (fixed interval) is lost.
  sc.sleep = {SleepWindow{0.5, 2.25, SleepMode::kFixedInterval, 25.6e-3}};
  r = run(sc);
  wake = 0;
  while (r.samples[wake].t_s < 0.5)
    ++wake;
  EXPECT_NE(r.samples[wake].quadrant_count - r.samples[wake - 1].quadrant_count, 400);
}

}  // namespace
}  // namespace agw::calib::sim
