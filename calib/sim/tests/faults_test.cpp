// Each fault appears in its time window, does what scenario.hpp says, and nothing outside.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

#include "sim_test_support.hpp"

namespace agw::calib::sim {
namespace {

using test::named;
using test::run;

bool inside(const calib::Sample& s) {
  return s.t_s >= 2.0 && s.t_s < 4.0;
}

double radius(const calib::Sample& s) {
  return std::hypot(s.sin_diff(), s.cos_diff());
}

bool normal_range(const calib::Sample& s, double vcc) {
  for (double v : {s.sin_p, s.sin_n, s.cos_p, s.cos_n})
    if (v < kNormalRangeLow * vcc || v > kNormalRangeHigh * vcc) return false;
  return true;
}

TEST(Faults, EveryFaultScenarioMarksExactlyItsWindowInTheTruth) {
  const std::pair<const char*, FaultKind> cases[] = {
      {"fault-radius-collapse", FaultKind::kRadiusCollapse},
      {"fault-offset-step", FaultKind::kOffset},
      {"fault-offset-drift", FaultKind::kOffset},
      {"fault-hall-stuck", FaultKind::kHall},
      {"fault-hall-shifted", FaultKind::kHall},
      {"fault-stuck-signal", FaultKind::kStuckSignal},
      {"fault-diagnostic-band", FaultKind::kDiagnosticBand},
      {"fault-saturation", FaultKind::kSaturation},
  };
  for (const auto& [name, kind] : cases) {
    const auto r = run(named(name));
    ASSERT_EQ(r.samples.size(), 60000u) << name;
    for (std::size_t i = 0; i < r.samples.size(); ++i) {
      const std::uint32_t expected = inside(r.samples[i]) ? 1u << static_cast<int>(kind) : 0u;
      ASSERT_EQ(r.truth[i].faults, expected) << name << " at " << r.samples[i].t_s;
    }
  }
}

TEST(Faults, RadiusCollapseScalesTheAmplitude) {
  const auto r = run(named("fault-radius-collapse"));
  for (const auto& s : r.samples) {
    // Offsets (≤ 36 mV), the 3 % mismatch (A_sin = 2.010, A_cos = 1.950 V) and noise move
    // the radius by up to ±0.05·scale + 0.036 V around the nominal 1.98 V: allow 0.08 V.
    ASSERT_NEAR(radius(s), inside(s) ? 0.3 * 1.98 : 1.98, 0.08) << s.t_s;
  }
}

TEST(Faults, OffsetStepAndDriftShiftTheCentre) {
  // Mean over whole electrical periods (1 turn = 2 periods; the ellipse makes the field
  // angle non-uniform, so use max/min per window instead of a plain mean).
  auto centre = [](const test::Run& r, double t0, double t1) {
    double smax = -9, smin = 9, cmax = -9, cmin = 9;
    for (const auto& s : r.samples) {
      if (s.t_s < t0 || s.t_s >= t1) continue;
      smax = std::max(smax, s.sin_diff());
      smin = std::min(smin, s.sin_diff());
      cmax = std::max(cmax, s.cos_diff());
      cmin = std::min(cmin, s.cos_diff());
    }
    return std::pair{(smax + smin) / 2, (cmax + cmin) / 2};
  };
  const auto step = run(named("fault-offset-step"));
  auto [s0, c0] = centre(step, 0.5, 1.5);
  auto [s1, c1] = centre(step, 2.5, 3.5);
  // 5 mV: max/min of noisy data (0.7 mV differential RMS) is biased by ~3σ per extreme.
  EXPECT_NEAR(s0, 0.030, 0.005);
  EXPECT_NEAR(c0, -0.020, 0.005);
  EXPECT_NEAR(s1 - s0, 0.100, 0.005);
  EXPECT_NEAR(c1 - c0, -0.080, 0.005);

  const auto drift = run(named("fault-offset-drift"));
  // +100 mV/s from t = 2 s: over [3.0, 3.5) the centre is ≈ (100 + 150)/2 mV higher … the
  // extremes sit at different times, so allow ±25 mV (the ramp over the half-second window).
  auto [d0, e0] = centre(drift, 0.5, 1.5);
  auto [d1, e1] = centre(drift, 3.0, 3.5);
  EXPECT_NEAR(d1 - d0, 0.125, 0.025);
  EXPECT_NEAR(e1 - e0, 0.0, 0.005);
  auto [d2, e2] = centre(drift, 4.5, 5.5);  // gone after the window
  EXPECT_NEAR(d2 - d0, 0.0, 0.005);
}

TEST(Faults, HallStuckAndShiftedDisagreeWithTheField) {
  const auto stuck = run(named("fault-hall-stuck"));
  std::size_t wrong = 0, in = 0;
  for (std::size_t i = 0; i < stuck.samples.size(); ++i) {
    const auto& s = stuck.samples[i];
    if (!inside(s)) continue;
    ++in;
    ASSERT_FALSE(s.q0);
    wrong += std::sin((stuck.truth[i].field_deg + 20.0) * std::numbers::pi / 180) < 0;
  }
  EXPECT_NEAR(static_cast<double>(wrong) / in, 0.5, 0.02);  // wrong half of each turn

  const auto shifted = run(named("fault-hall-shifted"));
  for (std::size_t i = 0; i < shifted.samples.size(); ++i) {
    const auto& s = shifted.samples[i];
    const double h = shifted.truth[i].field_deg + 20.0 + (inside(s) ? 90.0 : 0.0);
    if (std::abs(std::remainder(h, 90.0)) < 2.0) continue;
    const int expected = static_cast<int>(std::floor(test::wrap360(h) / 90.0));
    const int seen = s.q1 ? (s.q0 ? 2 : 1) : (s.q0 ? 3 : 0);
    ASSERT_EQ(seen, expected) << s.t_s;
  }
}

TEST(Faults, StuckSignalRepeatsTheLastOutputs) {
  const auto r = run(named("fault-stuck-signal"));
  std::size_t first = 0;
  while (!inside(r.samples[first]))
    ++first;
  const auto& frozen = r.samples[first - 1];
  bool hall_moved = false;
  for (std::size_t i = first; i < r.samples.size() && inside(r.samples[i]); ++i) {
    ASSERT_EQ(r.samples[i].sin_p, frozen.sin_p);
    ASSERT_EQ(r.samples[i].sin_n, frozen.sin_n);
    ASSERT_EQ(r.samples[i].cos_p, frozen.cos_p);
    ASSERT_EQ(r.samples[i].cos_n, frozen.cos_n);
    hall_moved |= r.samples[i].q0 != frozen.q0;
  }
  EXPECT_TRUE(hall_moved);  // freeze_hall = false: the latches keep working
  // Outside the window consecutive samples differ (noise).
  EXPECT_NE(r.samples[10].sin_p, r.samples[11].sin_p);
  EXPECT_NE(r.samples.back().sin_p, frozen.sin_p);
}

TEST(Faults, DiagnosticBandAndSaturationDriveTheOutputsOutOfTheNormalRange) {
  const double vcc = 3.3;
  const auto band = run(named("fault-diagnostic-band"));
  for (const auto& s : band.samples) {
    if (inside(s)) {
      for (double v : {s.sin_p, s.sin_n, s.cos_p, s.cos_n}) {
        ASSERT_NEAR(v, kDiagnosticLevelLow * vcc, 0.005);  // 10 σ of the noise
        ASSERT_GT(v, kRailMargin * vcc);
        ASSERT_LT(v, kNormalRangeLow * vcc);
      }
    } else {
      ASSERT_TRUE(normal_range(s, vcc)) << s.t_s;
    }
  }
  const auto sat = run(named("fault-saturation"));
  for (const auto& s : sat.samples) {
    if (inside(s)) {
      ASSERT_EQ(s.sin_p, vcc);
      ASSERT_TRUE(s.sin_n > kNormalRangeLow * vcc && s.cos_p < kNormalRangeHigh * vcc);
    } else {
      ASSERT_TRUE(normal_range(s, vcc)) << s.t_s;
    }
  }
}

TEST(Faults, NoFaultWithoutASchedule) {
  const auto r = run(named("app-note"));
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    ASSERT_EQ(r.truth[i].faults, 0u);
    ASSERT_TRUE(normal_range(r.samples[i], 3.3));
    ASSERT_NEAR(radius(r.samples[i]), 1.98, 0.08);  // see RadiusCollapseScalesTheAmplitude
  }
}

}  // namespace
}  // namespace agw::calib::sim
