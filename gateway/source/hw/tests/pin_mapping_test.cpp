// The pin mapping: a model of the device's pins that the datasheet pseudo-code reads back
// correctly, mapped onto calib::Sample, must satisfy the project convention in both
// orientations and both counter directions.
#include "gateway/source/hw/pin_mapping.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace agw::gateway::source::hw {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double wrap360(double a) {
  a = std::fmod(a, 360.0);
  return a < 0 ? a + 360.0 : a;
}
double wrap180(double a) {
  a = std::fmod(a, 180.0);
  return a < 0 ? a + 180.0 : a;
}

// The pins at TI angle θ (deg): derived in pin_mapping.hpp from the datasheet pseudo-code.
TiPins ti_pins(double theta_ti_deg) {
  const double mid = 1.65, half = 0.99;  // Vcc/2, A/2 with A = 0.6·Vcc at 3.3 V
  const double s = std::sin(2 * theta_ti_deg * kDeg), c = std::cos(2 * theta_ti_deg * kDeg);
  TiPins p;
  p.sin_p = mid + half * s;
  p.sin_n = mid - half * s;
  p.cos_p = mid - half * c;  // COS = −A·cos 2θ_TI
  p.cos_n = mid + half * c;
  p.q0 = std::sin(theta_ti_deg * kDeg) < 0;
  p.q1 = std::cos(theta_ti_deg * kDeg) < 0;
  return p;
}

// The datasheet pseudo-code, verbatim in logic: measured = 90 − atan2(SIN, COS)/2, then the
// Hall bits pick the half-turn.
double ti_reference_angle(const TiPins& p) {
  const double sin = p.sin_p - p.sin_n, cos = p.cos_p - p.cos_n;
  const double measured = wrap180(90.0 - std::atan2(sin, cos) / kDeg / 2.0);
  const int q = (p.q1 ? 2 : 0) | (p.q0 ? 1 : 0);  // Q1Q0
  if (measured >= 45.0 && measured < 135.0) {
    return (q == 0b00 || q == 0b10) ? measured : measured + 180.0;  // ~90° / ~270°
  }
  const bool near_zero = q == 0b00 || q == 0b01;
  if (near_zero) return measured < 45.0 ? measured : measured + 180.0;
  return measured < 45.0 ? measured + 180.0 : measured;  // ~180°
}

// The project's rule (calib/types.hpp): 2θ from sin_diff/cos_diff, half-turn from the Gray code.
double project_angle(const calib::Sample& s) {
  const double base = wrap180(std::atan2(s.sin_diff(), s.cos_diff()) / kDeg / 2.0);
  const int gray = (s.q1 ? 2 : 0) | (s.q0 ? 1 : 0);
  const int quadrant = gray == 0b00 ? 0 : gray == 0b10 ? 1 : gray == 0b11 ? 2 : 3;
  for (double cand : {base, base + 180.0}) {
    if (static_cast<int>(cand / 90.0) % 4 == quadrant) return cand;
  }
  return -1.0;  // bits inconsistent with the AMR angle
}

TEST(PinModel, DatasheetPseudoCodeReadsTheModelBack) {
  // Off the quadrant boundaries by 0.37°: exactly at a boundary the Hall bits are undefined.
  for (double th = 0.37; th < 360.0; th += 1.0) {
    EXPECT_NEAR(ti_reference_angle(ti_pins(th)), th, 1e-9) << th;
  }
}

struct Case {
  Orientation o;
  int counter_direction;
  double sense;  ///< θ = sense·θ_TI
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << (c.o == Orientation::kTiMeasured ? "ti-measured" : "mirrored") << ", counter "
      << c.counter_direction;
}

class Mapping : public ::testing::TestWithParam<Case> {};

TEST_P(Mapping, SamplesFollowTheProjectConvention) {
  const auto [o, dir, sense] = GetParam();
  const PinMapping m = PinMapping::make(o, dir);
  for (double th = 0.37; th < 360.0; th += 1.0) {
    calib::Sample s;
    m.apply(ti_pins(th), s);
    const double theta = wrap360(sense * th);
    // 2θ: sin_diff = A·sin 2θ, cos_diff = A·cos 2θ (tolerance: rounding of sin/cos only)
    EXPECT_NEAR(s.sin_diff(), 1.98 * std::sin(2 * theta * kDeg), 1e-12) << th;
    EXPECT_NEAR(s.cos_diff(), 1.98 * std::cos(2 * theta * kDeg), 1e-12) << th;
    EXPECT_EQ(s.q0, std::sin(theta * kDeg) < 0) << th;
    EXPECT_EQ(s.q1, std::cos(theta * kDeg) < 0) << th;
    EXPECT_NEAR(project_angle(s), theta, 1e-9) << th;
    // every field is one real pin voltage (P/N swapped, never negated)
    const TiPins p = ti_pins(th);
    for (double v : {s.sin_p, s.sin_n})
      EXPECT_TRUE(v == p.sin_p || v == p.sin_n);
    for (double v : {s.cos_p, s.cos_n})
      EXPECT_TRUE(v == p.cos_p || v == p.cos_n);
  }
}

TEST_P(Mapping, CountFollowsIncreasingTheta) {
  const auto [o, dir, sense] = GetParam();
  const PinMapping m = PinMapping::make(o, dir);
  // Turn θ_TI up through 3 turns. The device's counter moves by `dir` per quadrant crossed
  // (dir = +1: increments as θ_TI increases). The sample's count must move by +1 per quadrant
  // towards increasing θ, i.e. by `sense` here.
  std::int32_t ti_count = 1020;  // near the top, so that the 11-bit wrap is crossed too
  calib::Sample prev;
  {
    TiPins p = ti_pins(0.37);
    p.has_count = true;
    p.count = ti_count;
    m.apply(p, prev);
  }
  int crossings = 0;
  for (double th = 0.37 + 1.0; th < 3 * 360.0; th += 1.0) {
    if (std::floor((th - 1.0) / 90.0) != std::floor(th / 90.0)) {
      ti_count = wrap_count11(std::int64_t{ti_count} + dir);
      ++crossings;
    }
    TiPins p = ti_pins(std::fmod(th, 360.0));
    p.has_count = true;
    p.count = ti_count;
    calib::Sample s;
    m.apply(p, s);
    ASSERT_TRUE(s.has_quadrant_count);
    const std::int32_t step = wrap_count11(std::int64_t{s.quadrant_count} - prev.quadrant_count);
    EXPECT_EQ(step, std::floor((th - 1.0) / 90.0) != std::floor(th / 90.0)
                        ? static_cast<std::int32_t>(sense)
                        : 0)
        << th;
    prev = s;
  }
  EXPECT_EQ(crossings, 11);
}

INSTANTIATE_TEST_SUITE_P(Orientations, Mapping,
                         ::testing::Values(Case{Orientation::kTiMeasured, +1, +1.0},
                                           Case{Orientation::kTiMeasured, -1, +1.0},
                                           Case{Orientation::kMirrored, +1, -1.0},
                                           Case{Orientation::kMirrored, -1, -1.0}));

TEST(PinMapping, DefaultOrientationIsMirroredAsData) {
  const PinMapping m = PinMapping::make(Orientation::kMirrored, +1);
  EXPECT_EQ(m, (PinMapping{true, true, true, false, -1}));
  EXPECT_EQ(PinMapping::make(Orientation::kTiMeasured, +1),
            (PinMapping{false, true, false, false, +1}));
}

TEST(PinMapping, NoCountWithoutCounter) {
  calib::Sample s;
  s.quadrant_count = 55;
  TiPins p = ti_pins(10.0);
  p.count = 12;  // stale value, has_count false
  PinMapping::make(Orientation::kMirrored, +1).apply(p, s);
  EXPECT_FALSE(s.has_quadrant_count);
  EXPECT_EQ(s.quadrant_count, 0);
}

TEST(WrapCount11, TwoComplementEleven) {
  EXPECT_EQ(wrap_count11(1023), 1023);
  EXPECT_EQ(wrap_count11(1024), -1024);
  EXPECT_EQ(wrap_count11(-1025), 1023);
  EXPECT_EQ(wrap_count11(1024LL * 1024), 0);
  EXPECT_EQ(wrap_count11(-(-1024)), -1024);  // negating the minimum wraps onto itself
  EXPECT_EQ(wrap_count11(-5), -5);
}

}  // namespace
}  // namespace agw::gateway::source::hw
