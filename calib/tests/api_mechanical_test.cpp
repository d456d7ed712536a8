// Black-box tests of the mechanical corrections (HarmonicFit, MultipointTableBuilder) and of
// calibrate(): recovered harmonic coefficients vs the simulator's truth (the fit must recover
// the simulated errors), the references (constant speed, encoder column), table building, and
// every refusal.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calib/angle_processor.hpp"
#include "calib/calibrate.hpp"
#include "calib/ellipse_fit.hpp"
#include "calib/field_angle_tracker.hpp"
#include "calib/harmonic_fit.hpp"
#include "calib/multipoint_table.hpp"
#include "calib/tests/support.hpp"

namespace agw::calib {
namespace {

constexpr std::uint8_t kOrders18[] = {1, 2, 3, 4, 5, 6, 7, 8};

double coef(const HarmonicCorrection& h, unsigned order, bool cosine) {
  for (std::size_t i = 0; i < h.count; ++i) {
    if (h.order[i] == order) return cosine ? h.cos_coef[i] : h.sin_coef[i];
  }
  ADD_FAILURE() << "order " << order << " missing";
  return NAN;
}

ElectricalParams fitted(const std::vector<Sample>& s) {
  const auto e = EllipseFit().fit(s);
  EXPECT_TRUE(e.has_value());
  return e ? e->params : ElectricalParams{};
}

// ---- HarmonicOrders ------------------------------------------------------------------------

TEST(HarmonicOrders, ParseAndMask) {
  EXPECT_EQ(HarmonicOrders::parse("1-8")->mask(), 0xFFu);
  EXPECT_EQ(HarmonicOrders::parse("1,2,4,8")->mask(), 0x8Bu);
  EXPECT_EQ(HarmonicOrders::parse(" 1-3, 8 ")->mask(), 0x87u);
  EXPECT_EQ(HarmonicOrders::parse("64")->mask(), std::uint64_t{1} << 63);
  EXPECT_EQ(kDefaultHarmonicOrders, HarmonicOrders::range(1, 8));
  EXPECT_EQ(HarmonicOrders::from_mask(0x8B).count(), 4u);
  for (const char* bad : {"", "0", "65", "1-", "-3", "3-1", "1,,2", "a", "1-17", "2.5"}) {
    EXPECT_EQ(HarmonicOrders::parse(bad).error(), FitError::kInvalidOrders) << bad;
  }
}

// ---- HarmonicFit -----------------------------------------------------------------------------

TEST(HarmonicFit, ConstantSpeedRecoversSimulatedCoefficients) {
  // The fit must recover the simulated errors. Truth: the simulator's Fourier projection of
  // θm − shaft. Tolerance 0.002°: per-sample angle noise ≈ 0.01° → coefficient standard error
  // ≈ 0.01°·√(2/30 000) ≈ 1e-4°; the ellipse fit's remaining offset error (≈ 6 µV) adds
  // ≈ 1e-4°; 0.002° is ≥ 10σ and 0.07 % of the dominant 3° term.
  const sim::Scenario sc = test::named("app-note");
  const test::Run r = test::run(sc);
  const auto truth = sim::mechanical_error_truth(sc.sensor, kOrders18);
  const auto fit =
      HarmonicFit().fit(r.samples, fitted(r.samples), AngleReference::constant_speed());
  ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
  ASSERT_EQ(fit->correction.count, 8);
  for (std::size_t i = 0; i < truth.harmonics.count; ++i) {
    const unsigned k = truth.harmonics.order[i];
    EXPECT_NEAR(coef(fit->correction, k, true), truth.harmonics.cos_coef[i], 0.002) << "cos " << k;
    EXPECT_NEAR(coef(fit->correction, k, false), truth.harmonics.sin_coef[i], 0.002) << "sin " << k;
  }
  EXPECT_NEAR(fit->quality.speed_dps, 360.0, 0.01);
  EXPECT_NEAR(fit->quality.turns, 3.0, 0.02);
  EXPECT_EQ(fit->quality.coverage_deg, 360.0);
  EXPECT_EQ(fit->zero_offset_deg, 0.0);  // arbitrary for constant speed
  // After correction only noise remains: per-sample RMS ≈ 0.0102° (see the noise-only floor).
  EXPECT_NEAR(fit->quality.rms_residual_deg, 0.0102, 0.001);
  EXPECT_LT(fit->quality.peak_residual_deg, 0.06);  // ≈ 5σ over 30 000 samples
}

TEST(HarmonicFit, OrdersAbove8RecoverTheSimulatedCoefficients) {
  // Orders beyond 8 take the general recurrence of the basis. With a bridge 3rd harmonic the
  // 8th..12th mechanical orders are not zero. The electrical parameters are the true ones:
  // an ellipse fitted to distorted bridges shifts some of the distortion into the 2nd and 4th
  // orders, which the truth (a perfect electrical calibration) does not have. Tolerance as
  // above (0.002°).
  sim::Scenario sc = test::named("app-note");
  sc.sensor.bridge.harmonic3 = 0.01;
  const test::Run r = test::run(sc);
  constexpr std::uint8_t kOrders[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 16};
  const auto truth = sim::mechanical_error_truth(sc.sensor, kOrders);
  HarmonicFitOptions o;
  o.orders = *HarmonicOrders::parse("1-12,16");
  const auto fit = HarmonicFit(o).fit(r.samples, sim::electrical_truth(sc.sensor.bridge), {});
  ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
  ASSERT_EQ(fit->correction.count, 13);
  double largest_above_8 = 0.0;
  for (std::size_t i = 0; i < truth.harmonics.count; ++i) {
    const unsigned k = truth.harmonics.order[i];
    EXPECT_NEAR(coef(fit->correction, k, true), truth.harmonics.cos_coef[i], 0.002) << "cos " << k;
    EXPECT_NEAR(coef(fit->correction, k, false), truth.harmonics.sin_coef[i], 0.002) << "sin " << k;
    if (k > 8) {
      largest_above_8 = std::fmax(largest_above_8, std::fabs(truth.harmonics.sin_coef[i]));
      largest_above_8 = std::fmax(largest_above_8, std::fabs(truth.harmonics.cos_coef[i]));
    }
  }
  EXPECT_GT(largest_above_8, 0.01);  // the orders above 8 carry something to recover
  EXPECT_NEAR(fit->quality.rms_residual_deg, 0.0102, 0.001);  // noise only is left
}

TEST(HarmonicFit, ReferenceColumnOnSweepsRecoversCoefficientsAndZero) {
  // An encoder column does not need constant speed: fit on the reversing sweeps.
  const sim::Scenario sc = test::named("app-note-eval");
  const test::Run r = test::run(sc);
  const std::vector<double> ref = test::shaft_of(r);
  const auto truth = sim::mechanical_error_truth(sc.sensor, kOrders18);
  const auto fit = HarmonicFit().fit(r.samples, fitted(r.samples), AngleReference::column(ref));
  ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
  for (std::size_t i = 0; i < truth.harmonics.count; ++i) {
    const unsigned k = truth.harmonics.order[i];
    EXPECT_NEAR(coef(fit->correction, k, true), truth.harmonics.cos_coef[i], 0.002) << "cos " << k;
    EXPECT_NEAR(coef(fit->correction, k, false), truth.harmonics.sin_coef[i], 0.002) << "sin " << k;
  }
  // θm − ref = constant + harmonics: the constant is the zero offset (0.002°, as above).
  double want = std::fmod(truth.constant_deg, 360.0);
  if (want < 0) want += 360.0;
  EXPECT_NEAR(test::wrap180(fit->zero_offset_deg - want), 0.0, 0.002);
  EXPECT_EQ(fit->quality.speed_dps, 0.0);
}

TEST(HarmonicFit, ReferenceColumnMayWrapAndHaveAnyZero) {
  const test::Run r = test::run("app-note");
  std::vector<double> ref = test::shaft_of(r);
  for (double& d : ref) {
    d = std::fmod(d + 123.0, 360.0);  // encoder zero elsewhere, wrapping 0..360
  }
  const ElectricalParams e = fitted(r.samples);
  const auto a = HarmonicFit().fit(r.samples, e, AngleReference::column(ref));
  const auto b = HarmonicFit().fit(r.samples, e, AngleReference::column(test::shaft_of(r)));
  ASSERT_TRUE(a.has_value() && b.has_value());
  EXPECT_NEAR(test::wrap180(a->zero_offset_deg - b->zero_offset_deg + 123.0), 0.0, 1e-6);
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_NEAR(a->correction.cos_coef[i], b->correction.cos_coef[i], 1e-9);
  }
}

TEST(HarmonicFit, SelectedOrdersOnly) {
  const test::Run r = test::run("app-note");
  HarmonicFitOptions o;
  o.orders = *HarmonicOrders::parse("2,4");
  const auto fit = HarmonicFit(o).fit(r.samples, fitted(r.samples), {});
  ASSERT_TRUE(fit.has_value());
  ASSERT_EQ(fit->correction.count, 2);
  EXPECT_EQ(fit->correction.order[0], 2);
  EXPECT_EQ(fit->correction.order[1], 4);
  // Without the 0.3° eccentricity (order 1) the residual peak is at least that large.
  EXPECT_GT(fit->quality.peak_residual_deg, 0.25);
}

TEST(HarmonicFit, Refusals) {
  const test::Run r = test::run("app-note");
  const ElectricalParams e = fitted(r.samples);
  const std::span<const Sample> all(r.samples);
  HarmonicFitOptions none;
  none.orders = HarmonicOrders{};
  EXPECT_EQ(HarmonicFit(none).fit(all, e, {}).error(), FitError::kInvalidOrders);
  HarmonicFitOptions many;
  many.orders = HarmonicOrders::range(1, 17);
  EXPECT_EQ(HarmonicFit(many).fit(all, e, {}).error(), FitError::kInvalidOrders);
  EXPECT_EQ(HarmonicFit().fit(all.first(20), e, {}).error(), FitError::kTooFewSamples);
  ElectricalParams bad = e;
  bad.amplitude_sin = -1.0;
  EXPECT_EQ(HarmonicFit().fit(all, bad, {}).error(), FitError::kInvalidParameters);
  // Half a turn: not covered all round.
  EXPECT_EQ(HarmonicFit().fit(all.first(5000), e, {}).error(), FitError::kInsufficientCoverage);
  // Reference of the wrong length, or reversed.
  std::vector<double> ref = test::shaft_of(r);
  EXPECT_EQ(HarmonicFit().fit(all, e, AngleReference::column(std::span(ref).first(100))).error(),
            FitError::kReferenceMismatch);
  std::vector<double> reversed(ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i)
    reversed[i] = -ref[i];
  EXPECT_EQ(HarmonicFit().fit(all, e, AngleReference::column(reversed)).error(),
            FitError::kReferenceMismatch);
  ref[7] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(HarmonicFit().fit(all, e, AngleReference::column(ref)).error(),
            FitError::kNonFiniteInput);
  // Time going backwards (constant speed needs time).
  std::vector<Sample> s = r.samples;
  s[100].t_s = s[99].t_s;
  EXPECT_EQ(HarmonicFit().fit(s, e, {}).error(), FitError::kTimeNotIncreasing);
  s = r.samples;
  s[100].sin_p = std::numeric_limits<double>::infinity();
  EXPECT_EQ(HarmonicFit().fit(s, e, {}).error(), FitError::kNonFiniteInput);
}

TEST(HarmonicFit, RefusesAStillShaft) {
  sim::Scenario sc = test::named("app-note");
  sc.motion.segments = {sim::Hold{1.0}};
  const test::Run r = test::run(sc);
  EXPECT_EQ(HarmonicFit().fit(r.samples, ElectricalParams{}, {}).error(), FitError::kNoMotion);
}

TEST(HarmonicErrorDeg, EvaluatesTheDefinition) {
  HarmonicCorrection h;
  h.count = 2;
  h.order = {1, 3};
  h.cos_coef = {0.5, 0.0};
  h.sin_coef = {0.0, -0.25};
  EXPECT_NEAR(harmonic_error_deg(h, 0.0), 0.5, 1e-15);
  EXPECT_NEAR(harmonic_error_deg(h, 30.0), 0.5 * std::cos(M_PI / 6) - 0.25, 1e-15);
}

// ---- MultipointTable ------------------------------------------------------------------------

TEST(MultipointTable, BuildFromPointsInterpolatesAndWraps) {
  // 12 points 30° apart (the limit), reference = measured − (2 + sin θ), unsorted input.
  std::vector<ReferencePoint> pts;
  for (int i = 11; i >= 0; --i) {
    const double m = 15.0 + 30.0 * i;
    pts.push_back({m, m - (2.0 + std::sin(m * test::kDegToRad))});
  }
  const auto t = MultipointTableBuilder().build(pts);
  ASSERT_TRUE(t.has_value()) << to_string(t.error());
  EXPECT_EQ(t->table.count, 12);
  EXPECT_NEAR(t->zero_offset_deg, 2.0, 1e-12);  // mean of sin over the 12 points is 0
  EXPECT_NEAR(table_error_deg(t->table, 15.0), std::sin(15.0 * test::kDegToRad), 1e-12);
  // Midway: linear interpolation of the neighbours.
  const double mid = 0.5 * (std::sin(15.0 * test::kDegToRad) + std::sin(45.0 * test::kDegToRad));
  EXPECT_NEAR(table_error_deg(t->table, 30.0), mid, 1e-12);
  // Across 360°: between 345° and 15°.
  const double wrap = 0.5 * (std::sin(345.0 * test::kDegToRad) + std::sin(15.0 * test::kDegToRad));
  EXPECT_NEAR(table_error_deg(t->table, 0.0), wrap, 1e-12);
  EXPECT_NEAR(table_error_deg(t->table, 360.0), wrap, 1e-12);
  EXPECT_NEAR(table_error_deg(t->table, -720.0), wrap, 1e-12);
  EXPECT_EQ(t->quality.point_count, 12u);
}

TEST(MultipointTable, ReferenceWithAnyZeroGivesAContinuousTable) {
  // Reference zero 350° away: measured − reference jumps by 360 unless made continuous.
  std::vector<ReferencePoint> pts;
  for (int i = 0; i < 24; ++i)
    pts.push_back({15.0 * i, std::fmod(15.0 * i + 350.0, 360.0)});
  const auto t = MultipointTableBuilder().build(pts);
  ASSERT_TRUE(t.has_value());
  for (std::size_t i = 0; i < t->table.count; ++i)
    EXPECT_NEAR(t->table.error_deg[i], 0.0, 1e-9);
  EXPECT_NEAR(t->zero_offset_deg, 10.0, 1e-9);  // −350 ≡ +10
}

TEST(MultipointTable, Refusals) {
  const MultipointTableBuilder b;
  std::vector<ReferencePoint> pts;
  for (int i = 0; i < 12; ++i)
    pts.push_back({30.0 * i, 30.0 * i});
  ASSERT_TRUE(b.build(pts).has_value());  // exactly 30°: accepted
  pts[5].measured_deg += 1.0;             // 31° on one side
  EXPECT_EQ(b.build(pts).error(), FitError::kPointSpacing);
  pts.pop_back();  // 330° point gone: 60° across 360°
  pts[5].measured_deg -= 1.0;
  EXPECT_EQ(b.build(pts).error(), FitError::kPointSpacing);
  EXPECT_EQ(b.build(std::span(pts).first(1)).error(), FitError::kTooFewPoints);
  pts.push_back({0.0 + 360.0, 5.0});  // the same angle as the first point
  EXPECT_EQ(b.build(pts).error(), FitError::kDuplicatePoint);
  pts.back() = {330.0, std::numeric_limits<double>::quiet_NaN()};
  EXPECT_EQ(b.build(pts).error(), FitError::kNonFiniteInput);
  std::vector<ReferencePoint> lots(kMaxTablePoints + 1);
  for (std::size_t i = 0; i < lots.size(); ++i)
    lots[i] = {0.9 * i, 0.9 * i};
  EXPECT_EQ(b.build(lots).error(), FitError::kTooManyPoints);
  // A looser option cannot go beyond SLYA036's 30°.
  MultipointTableOptions loose;
  loose.max_spacing_deg = 45.0;
  std::vector<ReferencePoint> eight;
  for (int i = 0; i < 8; ++i)
    eight.push_back({45.0 * i, 45.0 * i});
  EXPECT_EQ(MultipointTableBuilder(loose).build(eight).error(), FitError::kPointSpacing);
}

TEST(MultipointTable, FitFromConstantSpeedMatchesTheTruth) {
  // 72 points (5°) from the constant-speed run. Linear interpolation of the 3° 2nd harmonic
  // leaves ≤ A·(k·w)²/8 = 3°·(2·5°·π/180)²/8 ≈ 0.011° between nodes (the LS nodes halve the
  // peak); so the table must reproduce the truth within 0.012° everywhere.
  const sim::Scenario sc = test::named("app-note");
  const test::Run r = test::run(sc);
  const auto truth = sim::mechanical_error_truth(sc.sensor, kOrders18);
  const auto t = MultipointTableBuilder().fit(r.samples, fitted(r.samples), {}, 72);
  ASSERT_TRUE(t.has_value()) << to_string(t.error());
  EXPECT_EQ(t->table.count, 72);
  EXPECT_NEAR(t->table.measured_deg[0], 2.5, 1e-12);
  double worst = 0.0, mean = 0.0;
  for (int d = 0; d < 360; ++d)
    mean += harmonic_error_deg(truth.harmonics, d) / 360.0;
  for (int d = 0; d < 360; ++d) {
    const double want = harmonic_error_deg(truth.harmonics, d) - mean;
    worst = std::fmax(worst, std::fabs(table_error_deg(t->table, d) - want));
  }
  EXPECT_LT(worst, 0.012);
  EXPECT_LT(t->quality.rms_residual_deg, 0.013);
  EXPECT_EQ(t->quality.point_count, 72u);
  // Node counts the limit refuses.
  EXPECT_EQ(MultipointTableBuilder().fit(r.samples, fitted(r.samples), {}, 11).error(),
            FitError::kPointSpacing);
  EXPECT_EQ(MultipointTableBuilder().fit(r.samples, fitted(r.samples), {}, 361).error(),
            FitError::kTooManyPoints);
}

// ---- measured_angles() ---------------------------------------------------------------------

TEST(MeasuredAngles, SameChainAsTheProcessor) {
  const test::Run r = test::run("app-note-eval");
  const ElectricalParams e = fitted(test::run("app-note").samples);
  std::vector<double> m(r.samples.size());
  ASSERT_TRUE(measured_angles(r.samples, e, m).has_value());
  Calibration c;
  c.calibrated = true;
  c.electrical = e;
  AngleProcessor q(c);
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    q.process(r.samples[i]);
    ASSERT_NEAR(test::wrap180(q.measured_deg() - m[i]), 0.0, 1e-9) << i;
  }
  // Continuous: ±3 turns of sweeps span ≈ 6 turns.
  const auto [lo, hi] = std::minmax_element(m.begin(), m.end());
  EXPECT_NEAR((*hi - *lo) / 360.0, 6.0, 0.05);
}

TEST(MeasuredAngles, Refusals) {
  const test::Run r = test::run("app-note");
  std::vector<double> m(r.samples.size() - 1);
  EXPECT_EQ(measured_angles(r.samples, ElectricalParams{}, m).error(),
            FitError::kReferenceMismatch);
  m.resize(r.samples.size());
  ElectricalParams bad;
  bad.beta_rad = 1.0;  // 57° > 45°
  EXPECT_EQ(measured_angles(r.samples, bad, m).error(), FitError::kInvalidParameters);
  std::vector<Sample> s = r.samples;
  s[3].sin_n = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(measured_angles(s, ElectricalParams{}, m).error(), FitError::kNonFiniteInput);
}

// ---- calibrate() -------------------------------------------------------------------------

TEST(Calibrate, ColumnReferenceMakesTheOutputReadTheReference) {
  const test::Run r = test::run("app-note");
  const std::vector<double> ref = test::shaft_of(r);
  CalibrationRequest req;
  req.mechanical = MechanicalCorrection::kHarmonic;
  req.reference = AngleReference::column(ref);
  const auto cal = calibrate(r.samples, req);
  ASSERT_TRUE(cal.has_value()) << to_string(cal.error());
  EXPECT_TRUE(cal->calibration.calibrated);
  EXPECT_EQ(cal->calibration.mechanical, MechanicalCorrection::kHarmonic);
  AngleProcessor p(cal->calibration);
  double worst = 0.0;
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const AngleOutput o = p.process(r.samples[i]);
    worst = std::fmax(worst, std::fabs(test::wrap180(o.angle_deg - ref[i])));
  }
  // Noise only: per-sample σ ≈ 0.01°, max over 30 000 samples ≈ 5σ.
  EXPECT_LT(worst, 0.06);
}

TEST(Calibrate, ZeroOffsetIsInOneTurnWhenTheReferenceIsAlmostTheMeasuredAngle) {
  // Calibration::zero_offset_deg is in [0, 360). The fitted constant θ0 is a rounding error
  // away from 0 here (exact samples, reference = θ + a few ulp): a negative one must wrap to
  // 0, not to 360.0 (which PARAMS.json refuses and the gateway would show as 360°).
  ElectricalParams p;
  p.offset_sin = 0.030;
  p.amplitude_sin = 2.0;
  p.amplitude_cos = 1.95;
  p.beta_rad = 0.02;
  std::vector<Sample> s;
  std::vector<double> theta;
  for (int i = 0; i < 3600; ++i) {
    theta.push_back(0.1 * i + 0.05);
    s.push_back(test::exact_sample(theta.back(), p, i * 1e-4));
  }
  std::size_t at_zero = 0;
  for (int k = -60; k <= 60; ++k) {
    std::vector<double> ref = theta;
    for (double& d : ref)
      d += k * 3e-16;
    for (const auto kind : {MechanicalCorrection::kHarmonic, MechanicalCorrection::kTable}) {
      CalibrationRequest req;
      req.mechanical = kind;
      req.reference = AngleReference::column(ref);
      const auto c = calibrate(s, req);
      ASSERT_TRUE(c.has_value()) << to_string(c.error());
      const double z = c->calibration.zero_offset_deg;
      ASSERT_GE(z, 0.0) << k;
      ASSERT_LT(z, 360.0) << k;
      EXPECT_FALSE(std::signbit(z)) << k;  // no −0 either
      // It is the fitted constant, ≈ 0 mod 360: a few 1e-13° off.
      EXPECT_LT(std::fabs(test::wrap180(z)), 1e-9) << k;
      at_zero += z < 1e-9;
    }
  }
  EXPECT_GT(at_zero, 0u);  // the case that used to give 360.0 was reached
}

TEST(Calibrate, MethodsAndKinds) {
  const test::Run r = test::run("app-note");
  CalibrationRequest req;
  auto none = calibrate(r.samples, req);
  ASSERT_TRUE(none.has_value());
  EXPECT_EQ(none->calibration.mechanical, MechanicalCorrection::kNone);
  EXPECT_EQ(none->mechanical.sample_count, 0u);
  EXPECT_EQ(none->electrical.arc_coverage_deg, 360.0);
  req.electrical = ElectricalMethod::kMinMax;
  req.mechanical = MechanicalCorrection::kTable;
  req.table_points = 36;
  auto table = calibrate(r.samples, req);
  ASSERT_TRUE(table.has_value());
  EXPECT_EQ(table->calibration.table.count, 36);
  EXPECT_EQ(table->calibration.zero_offset_deg, 0.0);
  EXPECT_EQ(table->mechanical.point_count, 36u);
  req.table_points = 8;
  EXPECT_EQ(calibrate(r.samples, req).error(), FitError::kPointSpacing);
  // Too little data for the electrical part stops before the mechanical one.
  EXPECT_EQ(calibrate(std::span(r.samples).first(3), req).error(), FitError::kTooFewSamples);
}

}  // namespace
}  // namespace agw::calib
