// Internal tests: pieces below the public estimators (fast atan2, coverage, the 360° extension
// rules). Black-box tests of the API are in api_*_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "calib/angle_wrap.hpp"
#include "calib/fast_math.hpp"
#include "calib/field_angle_tracker.hpp"
#include "calib/src/angle_coverage.hpp"
#include "calib/tests/support.hpp"

namespace agw::calib {
namespace {

TEST(FastAtan2, ErrorBoundOverTheWholeCircle) {
  // 2 million directions, three radii (the bound must not depend on the magnitude).
  double worst = 0.0;
  for (double r : {1e-6, 1.0, 1e6}) {
    for (int i = 0; i < 2'000'000; ++i) {
      const double a = -M_PI + 2.0 * M_PI * (i + 0.5) / 2'000'000.0;
      const double x = r * std::cos(a), y = r * std::sin(a);
      worst = std::fmax(worst, std::fabs(fast_atan2(y, x) - std::atan2(y, x)));
    }
  }
  EXPECT_LE(worst, kFastAtan2MaxErrorRad);
  // The bound is "far below 0.001°" (the brief): at least 100× below, in mechanical degrees
  // (θ = φ/2).
  EXPECT_LT(kFastAtan2MaxErrorRad * 57.29577951308232 / 2.0, 1e-5);
}

TEST(FastAtan2, OctantEdgesAndSpecialValues) {
  const double eps = std::numeric_limits<double>::epsilon();
  for (double x : {1.0, -1.0}) {
    for (double y : {1.0, -1.0, 1.0 + eps, 1.0 - eps, 0.0, -0.0, 1e-300, -1e-300}) {
      EXPECT_NEAR(fast_atan2(y, x), std::atan2(y, x), kFastAtan2MaxErrorRad) << x << " " << y;
      EXPECT_NEAR(fast_atan2(x, y), std::atan2(x, y), kFastAtan2MaxErrorRad) << x << " " << y;
    }
  }
  EXPECT_EQ(fast_atan2(0.0, 0.0), 0.0);
  EXPECT_NEAR(fast_atan2(0.0, -1.0), M_PI, 1e-15);  // the branch cut as std::atan2
  EXPECT_NEAR(fast_atan2(-0.0, -1.0), -M_PI, 1e-15);
}

TEST(AngleWrap, OneTurnWithoutThe360Edge) {
  const double tiny = 1e-300;
  EXPECT_EQ(wrap360(-tiny), 0.0);  // 360 − 1e-300 rounds to 360: that is 0
  EXPECT_FALSE(std::signbit(wrap360(-0.0)));
  EXPECT_EQ(wrap360(360.0), 0.0);
  EXPECT_EQ(wrap360(-360.0), 0.0);
  EXPECT_EQ(wrap360(725.5), 5.5);
  EXPECT_EQ(wrap360(-90.0), 270.0);
  EXPECT_LT(wrap360(std::nextafter(720.0, 0.0)), 360.0);
  EXPECT_EQ(wrap360(1e300), std::fmod(1e300, 360.0));  // exact for any finite value
  EXPECT_TRUE(std::isnan(wrap360(std::numeric_limits<double>::infinity())));
  for (double d = -1000.0; d < 1000.0; d += 0.37) {
    const double w = wrap360(d);
    ASSERT_GE(w, 0.0) << d;
    ASSERT_LT(w, 360.0) << d;
    ASSERT_NEAR(std::remainder(w - d, 360.0), 0.0, 1e-12) << d;
  }
  EXPECT_EQ(wrap180(180.0), 180.0);
  EXPECT_EQ(wrap180(-180.0), 180.0);
  EXPECT_EQ(wrap180(190.0), -170.0);
  EXPECT_EQ(wrap180(-540.0), 180.0);
  EXPECT_EQ(wrap180(-tiny), -tiny);
  for (double d = -1000.0; d < 1000.0; d += 0.37) {
    const double w = wrap180(d);
    ASSERT_GT(w, -180.0) << d;
    ASSERT_LE(w, 180.0) << d;
    ASSERT_NEAR(std::remainder(w - d, 360.0), 0.0, 1e-12) << d;
  }
}

TEST(AngleCoverage, LargestGapDefinesCoverage) {
  AngleCoverage c;
  EXPECT_EQ(c.coverage_deg(), 0.0);
  c.add(10.2);
  EXPECT_EQ(c.coverage_deg(), 1.0);
  for (int d = 0; d < 90; ++d)
    c.add(d + 0.5);
  EXPECT_EQ(c.coverage_deg(), 90.0);
  c.add(-0.5);  // 359.5: wraps, the arc 359..90 is contiguous
  EXPECT_EQ(c.coverage_deg(), 91.0);
  c.add(180.0);  // gaps 90..180 (90 bins) and 181..359 (178 bins): largest is 178
  EXPECT_EQ(c.coverage_deg(), 360.0 - 178.0);
  c.add(std::nan(""));  // ignored
  EXPECT_EQ(c.bins_set(), 92u);
}

// The Hall rule at lock: Q0 decides for θ180 in [45°, 135°), Q1 elsewhere; with misalignment up
// to ±43° (+ hysteresis 3°: |m| + 1.5° < 45°) every lock must land on the true half.
TEST(FieldAngleTracker, LockFromHallIsRightForMisalignmentBelow45) {
  for (double mis = -43.0; mis <= 43.0; mis += 1.0) {
    for (double theta = 0.25; theta < 360.0; theta += 0.5) {
      Sample s;
      s.q0 = std::sin((theta + mis) * test::kDegToRad) < 0.0;
      s.q1 = std::cos((theta + mis) * test::kDegToRad) < 0.0;
      FieldAngleTracker tr;  // fresh: locks on this sample
      const double half = std::fmod(theta, 180.0);
      const FieldAngleStep st = tr.update(half, s);
      ASSERT_TRUE(st.relocked);
      ASSERT_NEAR(st.position_deg, theta, 1e-9) << "misalignment " << mis << " theta " << theta;
    }
  }
}

TEST(FieldAngleTracker, MisalignmentBeyond45CanFlip) {
  // The rule's limit is real: at 50° misalignment some locks land 180° off. (So the ±40° of the
  // acceptance has 5° of margin, not more.)
  int flips = 0;
  for (double theta = 0.25; theta < 360.0; theta += 0.5) {
    Sample s;
    s.q0 = std::sin((theta + 50.0) * test::kDegToRad) < 0.0;
    s.q1 = std::cos((theta + 50.0) * test::kDegToRad) < 0.0;
    FieldAngleTracker tr;
    if (std::fabs(tr.update(std::fmod(theta, 180.0), s).position_deg - theta) > 90.0) ++flips;
  }
  EXPECT_GT(flips, 0);
}

TEST(FieldAngleTracker, ContinuityIgnoresAWrongHallBitAndReportsIt) {
  FieldAngleTracker tr;
  Sample s;
  double theta = 10.0;
  for (int i = 0; i < 1000; ++i, theta += 0.5) {
    s.t_s = i * 1e-4;
    s.q0 = false;  // Q0 stuck at 0: wrong for θ in (180°, 360°)
    s.q1 = std::cos(theta * test::kDegToRad) < 0.0;
    const FieldAngleStep st = tr.update(std::fmod(theta, 180.0), s);
    ASSERT_NEAR(st.position_deg, theta, 1e-9) << i;
    const double w = std::fmod(theta, 360.0);
    // Q1Q0 = 00 claims 0–90°, 10 claims 90–180°; inside 180–360° the claim is ≥ 90° off
    // beyond the 45° tolerance only where the true angle is more than 90° from the claimed
    // quadrant's centre.
    if (w > 225.0 + 1.0 && w < 315.0 - 1.0) {
      EXPECT_FALSE(st.hall_consistent) << w;
    }
    if (w < 135.0 - 1.0) {
      EXPECT_TRUE(st.hall_consistent) << w;
    }
  }
}

TEST(FieldAngleTracker, CounterKeepsTurnsAcrossAGap) {
  FieldAngleTracker tr;
  Sample s;
  s.has_quadrant_count = true;
  s.quadrant_count = 1020;  // near the 11-bit wrap on purpose
  s.q0 = false;
  s.q1 = false;
  EXPECT_NEAR(tr.update(30.0, s).position_deg, 30.0, 1e-12);
  // 1 s later (a gap: sleep), 3700° further (10 turns + 100°): 41 quadrant boundaries
  // crossed, the counter wrapped past 1023.
  s.t_s = 1.0;
  s.quadrant_count = (1020 + 41 + 1024) % 2048 - 1024;
  s.q0 = false;
  s.q1 = true;  // 130°: quadrant 1 (Q1Q0 = 10)
  const FieldAngleStep st = tr.update(130.0, s);
  EXPECT_TRUE(st.relocked);
  EXPECT_NEAR(st.position_deg, 3600.0 + 130.0, 1e-9);
}

TEST(FieldAngleTracker, CounterOverrulesContinuityByWholeTurns) {
  // Within max_gap (5 ms) but faster than continuity can follow: at rest at 30°, then 370°
  // further (four quadrant boundaries: count +4). Continuity alone picks 40°; the counter's
  // anchor says 30° + 4·90° = 390°, so the turn is corrected to 400°.
  FieldAngleTracker tr;
  Sample s;
  s.has_quadrant_count = true;
  s.quadrant_count = 7;
  for (int i = 0; i < 3; ++i) {  // locked, rate 0
    s.t_s = i * 1e-3;
    ASSERT_NEAR(tr.update(30.0, s).position_deg, 30.0, 1e-12);
  }
  s.t_s = 7e-3;
  s.quadrant_count = 11;
  const FieldAngleStep st = tr.update(40.0, s);  // 400° ≡ 40°: quadrant 0, Q1Q0 = 00
  EXPECT_FALSE(st.relocked);
  EXPECT_TRUE(st.counter_corrected);
  EXPECT_NEAR(st.position_deg, 400.0, 1e-9);
  // Without the counter the same samples give the continuity answer.
  FieldAngleTrackerConfig no_counter;
  no_counter.use_quadrant_counter = false;
  FieldAngleTracker plain(no_counter);
  for (int i = 0; i < 3; ++i) {
    s.t_s = i * 1e-3;
    s.quadrant_count = 7;
    plain.update(30.0, s);
  }
  s.t_s = 7e-3;
  EXPECT_NEAR(plain.update(40.0, s).position_deg, 40.0, 1e-9);
}

TEST(FieldAngleTracker, AnAbsurdTimeJumpIsNoTurnGuess) {
  // Across a gap the TMAG6180 guesses the turn from the last speed. A record may jump far
  // ahead in time (t_s only has to increase): 10^300 s at 360 °/s is no guess, and was a
  // position of 10^302° whose half_turns overflowed int64. The angle must stay next to the
  // last position. A long but real gap (10 s) is still guessed: 10 turns.
  auto turning = [](FieldAngleTracker& tr, Sample& s, double& theta) {
    for (int i = 0; i < 100; ++i) {  // 360 °/s at 10 kHz
      theta = 10.0 + 0.036 * i;
      s.t_s = i * 1e-4;
      s.q0 = std::sin(theta * test::kDegToRad) < 0.0;
      s.q1 = std::cos(theta * test::kDegToRad) < 0.0;
      tr.update(theta, s);
    }
  };
  {
    FieldAngleTracker tr;
    Sample s;
    double theta = 0.0;
    turning(tr, s, theta);
    s.t_s = 1e300;
    const FieldAngleStep st = tr.update(theta, s);
    EXPECT_TRUE(st.relocked);
    EXPECT_NEAR(st.position_deg, theta, 1e-9);
    EXPECT_EQ(st.half_turns, 0);
  }
  {
    FieldAngleTracker tr;
    Sample s;
    double theta = 0.0;
    turning(tr, s, theta);
    s.t_s += 10.0;
    const FieldAngleStep st = tr.update(theta, s);  // 3600° later: the same angle
    EXPECT_TRUE(st.relocked);
    EXPECT_NEAR(st.position_deg, theta + 3600.0, 1e-6);
  }
}

}  // namespace
}  // namespace agw::calib
