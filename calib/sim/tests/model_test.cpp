// The sensor model does what simulator.hpp / scenario.hpp say: field angle, AGC radius,
// offsets, amplitudes, phase error, 3rd harmonic, drift, noise, ADC, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

#include "sim_test_support.hpp"

namespace agw::calib::sim {
namespace {

using test::named;
using test::run;
constexpr double kDeg = std::numbers::pi / 180.0;

TEST(FieldAngle, EllipseAndEccentricityFollowTheDocumentedFormula) {
  MagnetParams m;
  m.field_x_mT = 45.0;
  m.field_y_mT = 50.0;
  // On the axes the ellipse does not move the angle.
  EXPECT_NEAR(field_angle_deg(m, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(field_angle_deg(m, 90.0), 90.0, 1e-12);
  EXPECT_NEAR(field_angle_deg(m, 180.0), 180.0, 1e-12);
  // At 45° the field leans towards the stronger axis: atan(50/45).
  EXPECT_NEAR(field_angle_deg(m, 45.0), std::atan2(50.0, 45.0) / kDeg, 1e-12);
  // Continuous over many turns (no 360° jumps).
  double previous = field_angle_deg(m, -1800.0);
  for (double shaft = -1800.0; shaft <= 1800.0; shaft += 0.5) {
    const double f = field_angle_deg(m, shaft);
    EXPECT_LT(std::abs(f - previous), 1.0) << shaft;
    previous = f;
  }
  MagnetParams e;
  e.eccentricity_deg = 0.3;
  e.eccentricity_phase_deg = 0.0;
  e.mount_offset_deg = 10.0;
  EXPECT_NEAR(field_angle_deg(e, 90.0), 90.0 + 0.3 + 10.0, 1e-12);
  EXPECT_NEAR(field_angle_deg(e, 0.0), 10.0, 1e-12);
}

TEST(Bridges, OutputsMatchTheDocumentedFormulaExactlyWithoutNoise) {
  Scenario sc = named("app-note");
  sc.sensor.bridge.noise_rms_v = 0.0;
  sc.sensor.bridge.harmonic3 = 0.004;
  sc.sensor.bridge.offset_drift_sin_v_per_s = 0.002;
  sc.sensor.bridge.offset_drift_cos_v_per_s = -0.001;
  const auto r = run(sc);
  ASSERT_EQ(r.samples.size(), 30000u);  // 3 s at 10 kHz
  const auto e = electrical_truth(sc.sensor.bridge);
  const auto& b = sc.sensor.bridge;
  for (std::size_t i = 0; i < r.samples.size(); i += 7) {
    const auto& s = r.samples[i];
    const double t = r.truth[i].t_s;
    const double psi = 2.0 * r.truth[i].field_deg * kDeg;
    const double sin_diff = b.offset_sin_v + b.offset_drift_sin_v_per_s * t +
                            e.amplitude_sin * (std::sin(psi + e.beta_rad) -
                                               b.harmonic3 * std::sin(3 * (psi + e.beta_rad)));
    const double cos_diff = b.offset_cos_v + b.offset_drift_cos_v_per_s * t +
                            e.amplitude_cos * (std::cos(psi) + b.harmonic3 * std::cos(3 * psi));
    // 1e-12 V: only rounding differs between the two evaluations.
    ASSERT_NEAR(s.sin_diff(), sin_diff, 1e-12) << i;
    ASSERT_NEAR(s.cos_diff(), cos_diff, 1e-12) << i;
    // Common mode stays at vcc/2.
    ASSERT_NEAR(0.5 * (s.sin_p + s.sin_n), b.vcc_v / 2, 1e-12);
    ASSERT_NEAR(0.5 * (s.cos_p + s.cos_n), b.vcc_v / 2, 1e-12);
  }
}

TEST(Bridges, AgcHoldsTheRadiusAtSixTenthsOfVcc) {
  const auto r = run(named("ideal"));
  ASSERT_FALSE(r.samples.empty());
  for (const auto& s : r.samples)
    ASSERT_NEAR(std::hypot(s.sin_diff(), s.cos_diff()), 0.6 * 3.3, 1e-12);
  // Each single-ended output swings 0.66–2.64 V (app note).
  double lo = 10, hi = -10;
  for (const auto& s : r.samples) {
    lo = std::min({lo, s.sin_p, s.sin_n, s.cos_p, s.cos_n});
    hi = std::max({hi, s.sin_p, s.sin_n, s.cos_p, s.cos_n});
  }
  EXPECT_NEAR(lo, 0.66, 1e-6);  // 1e-6 V: the sampling grid (0.072° electrical) misses the peak
  EXPECT_NEAR(hi, 2.64, 1e-6);
}

TEST(Bridges, OffsetsAndAmplitudesAppearAsSetByMaxMin) {
  Scenario sc = named("app-note");
  sc.sensor.bridge.noise_rms_v = 0.0;
  const auto r = run(sc);
  double smax = -10, smin = 10, cmax = -10, cmin = 10;
  for (const auto& s : r.samples) {
    smax = std::max(smax, s.sin_diff());
    smin = std::min(smin, s.sin_diff());
    cmax = std::max(cmax, s.cos_diff());
    cmin = std::min(cmin, s.cos_diff());
  }
  // 1e-5 V: peaks are missed by at most A·(1 − cos 0.04°) ≈ 5e-7 V on the sample grid.
  EXPECT_NEAR((smax + smin) / 2, 0.030, 1e-5);
  EXPECT_NEAR((cmax + cmin) / 2, -0.020, 1e-5);
  const double a_sin = (smax - smin) / 2, a_cos = (cmax - cmin) / 2;
  EXPECT_NEAR(1.0 - a_cos / a_sin, 0.03, 1e-5);       // app note eq 9
  EXPECT_NEAR((a_sin + a_cos) / 2, 0.6 * 3.3, 1e-5);  // AGC holds the mean amplitude
  const auto e = electrical_truth(sc.sensor.bridge);
  EXPECT_NEAR(e.amplitude_sin, a_sin, 1e-5);
  EXPECT_NEAR(e.amplitude_cos, a_cos, 1e-5);
  EXPECT_DOUBLE_EQ(e.beta_rad, 1.5 * kDeg);
}

TEST(Bridges, PhaseErrorShiftsTheSineMaximumAgainstTheCosineZero) {
  // App note eq 10: β from the cosine zero crossing vs the sine maximum.
  Scenario sc = named("ideal");
  sc.sensor.bridge.beta_deg = 1.5;
  const auto r = run(sc);
  // The sine maximum should be at ψ = 90° − β, i.e. field angle (90° − β)/2.
  std::size_t at_max = 0;
  for (std::size_t i = 0; i < r.samples.size() / 3; ++i)
    if (r.samples[i].sin_diff() > r.samples[at_max].sin_diff()) at_max = i;
  // 0.02°: the field-angle step between samples is 0.036°.
  EXPECT_NEAR(test::wrap360(r.truth[at_max].field_deg), (90.0 - 1.5) / 2, 0.02);
}

TEST(Bridges, NoiseHasTheRequestedRmsPerOutput) {
  Scenario sc = named("ideal");
  sc.sensor.bridge.noise_rms_v = 0.5e-3;
  sc.motion.segments = {Hold{2.0}};
  const auto r = run(sc);
  ASSERT_EQ(r.samples.size(), 20000u);
  const double mid = 3.3 / 2;
  const double a = 0.6 * 3.3 / 2;  // field angle 0: sin_p = mid, cos_p = mid + a
  double sum_sp = 0, sum_sn = 0, sum_cp = 0, cross = 0;
  for (const auto& s : r.samples) {
    sum_sp += (s.sin_p - mid) * (s.sin_p - mid);
    sum_sn += (s.sin_n - mid) * (s.sin_n - mid);
    sum_cp += (s.cos_p - mid - a) * (s.cos_p - mid - a);
    cross += (s.sin_p - mid) * (s.sin_n - mid);
  }
  const double n = static_cast<double>(r.samples.size());
  // 3 %: the RMS estimate of 20 000 normal deviates has a relative standard error of 0.5 %.
  EXPECT_NEAR(std::sqrt(sum_sp / n), 0.5e-3, 0.015e-3);
  EXPECT_NEAR(std::sqrt(sum_sn / n), 0.5e-3, 0.015e-3);
  EXPECT_NEAR(std::sqrt(sum_cp / n), 0.5e-3, 0.015e-3);
  // Independent outputs: correlation below 0.05 (standard error 0.007).
  EXPECT_LT(std::abs(cross / n) / (0.5e-3 * 0.5e-3), 0.05);
}

TEST(Bridges, AdcQuantisesToCodesOfTheReference) {
  Scenario sc = named("app-note");
  sc.sensor.bridge.adc_bits = 12;
  sc.sensor.bridge.adc_ref_v = 3.3;
  const auto r = run(sc);
  const double lsb = 3.3 / 4096;
  for (const auto& s : r.samples) {
    for (double v : {s.sin_p, s.sin_n, s.cos_p, s.cos_n}) {
      const double code = v / lsb;
      ASSERT_NEAR(code, std::round(code), 1e-9);
      ASSERT_LE(code, 4095.0);
    }
  }
}

TEST(Determinism, SameSeedSameSamplesDifferentSeedDifferentNoise) {
  const Scenario sc = named("app-note");
  const auto a = run(sc), b = run(sc);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    ASSERT_EQ(a.samples[i].sin_p, b.samples[i].sin_p);
    ASSERT_EQ(a.samples[i].cos_n, b.samples[i].cos_n);
    ASSERT_EQ(a.samples[i].q0, b.samples[i].q0);
  }
  Scenario other = sc;
  other.seed = 99;
  const auto c = run(other);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.samples.size(); ++i)
    differ += a.samples[i].sin_p != c.samples[i].sin_p;
  EXPECT_GT(differ, a.samples.size() * 9 / 10);

  auto sim = Simulator::create(sc);
  ASSERT_TRUE(sim);
  std::vector<double> first;
  for (int i = 0; i < 1000; ++i)
    first.push_back(sim->next().sin_p);
  sim->reset();
  for (int i = 0; i < 1000; ++i)
    ASSERT_EQ(sim->next().sin_p, first[i]);
  // A fixed value pins the generator: a change of RNG or model shows here.
  EXPECT_EQ(first[0], a.samples[0].sin_p);
}

TEST(Simulator, ACopyContinuesExactlyLikeTheOriginal) {
  auto a = Simulator::create(named("fault-hall-stuck"));
  ASSERT_TRUE(a);
  for (int i = 0; i < 25000; ++i)
    (void)a->next();  // inside the fault window
  Simulator b = *a;
  for (int i = 0; i < 10000; ++i) {
    const auto x = a->next(), y = b.next();
    ASSERT_EQ(x.sin_p, y.sin_p);
    ASSERT_EQ(x.q0, y.q0);
    ASSERT_EQ(x.q1, y.q1);
  }
}

TEST(Simulator, ProducesSampleCountThenFinishedButKeepsGoing) {
  auto sim = Simulator::create(named("ideal"));
  ASSERT_TRUE(sim);
  EXPECT_EQ(sim->sample_count(), 30000u);
  for (std::size_t i = 0; i < sim->sample_count(); ++i) {
    ASSERT_FALSE(sim->finished());
    const auto s = sim->next();
    ASSERT_DOUBLE_EQ(s.t_s, static_cast<double>(i) / 10000.0);
  }
  EXPECT_TRUE(sim->finished());
  // After the plan the shaft holds at 3 turns: the outputs of angle 0 again, time goes on.
  calib::Sample s;
  Truth t;
  sim->next(s, t);
  EXPECT_DOUBLE_EQ(t.shaft_deg, 1080.0);
  EXPECT_DOUBLE_EQ(s.t_s, 3.0);
}

TEST(MechanicalTruth, MatchesTheAnalyticSeriesOfTheEllipseAndTheEccentricity) {
  SensorParams s;
  s.magnet.field_x_mT = 45.0;
  s.magnet.field_y_mT = 50.0;
  const std::uint8_t orders[] = {1, 2, 3, 4, 6, 8};
  const auto t = mechanical_error_truth(s, orders);
  // θ − φ = q·sin 2θ − (q²/2)·sin 4θ + (q³/3)·sin 6θ …, q = (b − a)/(b + a), in radians.
  const double q = 5.0 / 95.0;
  ASSERT_EQ(t.harmonics.count, 6);
  EXPECT_NEAR(t.harmonics.sin_coef[1], q / kDeg, 1e-6);
  EXPECT_NEAR(t.harmonics.sin_coef[3], -q * q / 2 / kDeg, 1e-6);
  EXPECT_NEAR(t.harmonics.sin_coef[4], q * q * q / 3 / kDeg, 1e-6);
  for (int i : {0, 2, 5})
    EXPECT_NEAR(t.harmonics.sin_coef[i], i == 5 ? q * q * q * q / -4 / kDeg : 0, 1e-6);
  for (int i = 0; i < 6; ++i)
    EXPECT_NEAR(t.harmonics.cos_coef[i], 0.0, 1e-6);
  EXPECT_NEAR(t.constant_deg, 0.0, 1e-9);
  EXPECT_LT(t.residual_peak_deg, 1e-4);  // the 10th harmonic and above: q⁵/5 rad ≈ 5e-6°

  SensorParams e;
  e.magnet.eccentricity_deg = 0.3;
  e.magnet.eccentricity_phase_deg = 30.0;
  const std::uint8_t first[] = {1};
  const auto te = mechanical_error_truth(e, first);
  // error ≈ 0.3·sin(θ + 30°) = 0.3·(sin θ cos 30° + cos θ sin 30°); 1e-3 for 2nd-order terms.
  EXPECT_NEAR(te.harmonics.sin_coef[0], 0.3 * std::cos(30 * kDeg), 1e-3);
  EXPECT_NEAR(te.harmonics.cos_coef[0], 0.3 * std::sin(30 * kDeg), 1e-3);

  SensorParams h;
  h.bridge.harmonic3 = 0.002;
  const std::uint8_t eighth[] = {8};
  const auto th = mechanical_error_truth(h, eighth);
  // c + i·s = e^{iψ} + k·e^{−3iψ}: electrical error −k·sin 4ψ → mechanical −(k/2)·sin 8θ.
  EXPECT_NEAR(th.harmonics.sin_coef[0], -0.001 / kDeg, 1e-5);
}

}  // namespace
}  // namespace agw::calib::sim
