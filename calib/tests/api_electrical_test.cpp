// Black-box tests of the electrical estimators (EllipseFit, MinMaxEstimator) and the
// electrical model: exact recovery on exact data, recovery of the simulated sensor's offsets,
// amplitudes and β from noisy samples, partial arcs, and every refusal.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "calib/electrical.hpp"
#include "calib/ellipse_fit.hpp"
#include "calib/minmax_estimator.hpp"
#include "calib/tests/support.hpp"

namespace agw::calib {
namespace {

using test::kDegToRad;

ElectricalParams skewed() {
  ElectricalParams p;
  p.offset_sin = 0.030;
  p.offset_cos = -0.020;
  p.amplitude_sin = 2.01;
  p.amplitude_cos = 1.95;
  p.beta_rad = 1.5 * kDegToRad;
  return p;
}

TEST(ElectricalCorrection, InvertsTheModelExactly) {
  const ElectricalParams p = skewed();
  const ElectricalCorrection c(p);
  for (double th = 0.0; th < 180.0; th += 7.3) {
    const Sample s = test::exact_sample(th, p);
    const CorrectedPoint q = c.apply(s);
    EXPECT_NEAR(q.c, std::cos(2 * th * kDegToRad), 1e-12);
    EXPECT_NEAR(q.s, std::sin(2 * th * kDegToRad), 1e-12);
  }
}

TEST(ElectricalParams, Validity) {
  EXPECT_TRUE(is_valid(ElectricalParams{}));
  ElectricalParams p;
  p.amplitude_cos = 0.0;
  EXPECT_FALSE(is_valid(p));
  p = {};
  p.beta_rad = 46.0 * kDegToRad;
  EXPECT_FALSE(is_valid(p));
  p = {};
  p.offset_sin = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(is_valid(p));
}

TEST(EllipseFit, ExactDataFullCircle) {
  const ElectricalParams p = skewed();
  const auto fit = EllipseFit().fit(test::exact_arc(0.0, 180.0, 2000, p));
  ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
  // Exact data: only rounding error remains (1e-9 V is 6 orders below the noise).
  EXPECT_NEAR(fit->params.offset_sin, p.offset_sin, 1e-9);
  EXPECT_NEAR(fit->params.offset_cos, p.offset_cos, 1e-9);
  EXPECT_NEAR(fit->params.amplitude_sin, p.amplitude_sin, 1e-9);
  EXPECT_NEAR(fit->params.amplitude_cos, p.amplitude_cos, 1e-9);
  EXPECT_NEAR(fit->params.beta_rad, p.beta_rad, 1e-9);
  EXPECT_EQ(fit->quality.sample_count, 2000u);
  EXPECT_EQ(fit->quality.arc_coverage_deg, 360.0);
  EXPECT_LT(fit->quality.rms_radial_residual_v, 1e-9);
}

TEST(EllipseFit, ExactDataPartialArc) {
  // 45° of shaft = 90° electrical: the direct fit still finds the ellipse from exact data.
  const ElectricalParams p = skewed();
  const auto fit = EllipseFit().fit(test::exact_arc(20.0, 65.0, 500, p));
  ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
  EXPECT_NEAR(fit->params.offset_sin, p.offset_sin, 1e-7);
  EXPECT_NEAR(fit->params.offset_cos, p.offset_cos, 1e-7);
  EXPECT_NEAR(fit->params.beta_rad, p.beta_rad, 1e-7);
  EXPECT_NEAR(fit->quality.arc_coverage_deg, 91.0, 1.0);  // 1° bins
}

TEST(EllipseFit, RecoversSimulatedParameters) {
  // The fit must recover the simulated parameters: app-note sensor, 3 turns. The noise is 0.5 mV
  // per output (0.71 mV per differential channel); over 30 000 samples the standard error of an
  // offset or amplitude is ≈ 0.71 mV·√(2/N) ≈ 6 µV and of β ≈ 3e-6 rad. Tolerances: 50 µV and
  // 0.003° (≥ 8σ), far below what matters for the angle (1 mV of offset ≈ 0.015°).
  const sim::Scenario sc = test::named("app-note");
  const test::Run r = test::run(sc);
  const ElectricalParams truth = sim::electrical_truth(sc.sensor.bridge);
  const auto fit = EllipseFit().fit(r.samples);
  ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
  EXPECT_NEAR(fit->params.offset_sin, truth.offset_sin, 50e-6);
  EXPECT_NEAR(fit->params.offset_cos, truth.offset_cos, 50e-6);
  EXPECT_NEAR(fit->params.amplitude_sin, truth.amplitude_sin, 50e-6);
  EXPECT_NEAR(fit->params.amplitude_cos, truth.amplitude_cos, 50e-6);
  EXPECT_NEAR(fit->params.beta_rad / kDegToRad, truth.beta_rad / kDegToRad, 0.003);
  // The residual is the noise: √2·0.5 mV per channel, radially ≈ 0.71 mV (±10 %).
  EXPECT_NEAR(fit->quality.rms_radial_residual_v, std::sqrt(2.0) * 0.5e-3, 0.07e-3);
  EXPECT_EQ(fit->quality.sample_count, r.samples.size());
  EXPECT_EQ(fit->quality.arc_coverage_deg, 360.0);
}

TEST(EllipseFit, NoisyPartialArcsStillUsable) {
  // Partial arcs of the noisy app-note run. Over 20 seeds the offset error was 0.2 mV RMS for a
  // quarter turn (180° electrical) and 1.3 mV RMS for a sixth (120°), unbiased — versus 0.01 mV
  // for a full turn. Tolerances ≈ 4–5σ of those.
  struct Case {
    double turns, arc_deg, offset_tol_v, beta_tol_deg;
  };
  for (const Case c : {Case{0.25, 180.0, 1e-3, 0.1}, Case{1.0 / 6.0, 120.0, 5e-3, 0.3}}) {
    sim::Scenario sc = test::named("app-note");
    sc.motion.segments = {sim::ConstantSpeed{c.turns, 360.0}};
    const test::Run r = test::run(sc);
    const ElectricalParams truth = sim::electrical_truth(sc.sensor.bridge);
    const auto fit = EllipseFit().fit(r.samples);
    ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
    // The field angle runs up to ±3° ahead of the shaft (the magnet's ellipse): ±6° electrical.
    EXPECT_NEAR(fit->quality.arc_coverage_deg, c.arc_deg, 7.0);
    EXPECT_NEAR(fit->params.offset_sin, truth.offset_sin, c.offset_tol_v) << c.turns;
    EXPECT_NEAR(fit->params.offset_cos, truth.offset_cos, c.offset_tol_v) << c.turns;
    EXPECT_NEAR(fit->params.beta_rad / kDegToRad, 1.5, c.beta_tol_deg) << c.turns;
  }
}

TEST(MinMaxEstimator, ExactDataFullCircle) {
  // Exact data, but only the samples' extremes: 2001 samples over 180° are 0.18° electrical
  // apart, so a peak is missed by ≤ 0.09° = 1.6e-3 rad → relative amplitude error ≤
  // (1.6e-3)²/2 ≈ 1.2e-6 (2.5 µV), and β (read where the sampled sine peaks) is off by ≤ 0.09°.
  const ElectricalParams p = skewed();
  const auto fit = MinMaxEstimator().fit(test::exact_arc(0.0, 180.0, 2001, p));
  ASSERT_TRUE(fit.has_value()) << to_string(fit.error());
  EXPECT_NEAR(fit->params.offset_sin, p.offset_sin, 5e-6);
  EXPECT_NEAR(fit->params.offset_cos, p.offset_cos, 5e-6);
  EXPECT_NEAR(fit->params.amplitude_sin, p.amplitude_sin, 5e-6);
  EXPECT_NEAR(fit->params.amplitude_cos, p.amplitude_cos, 5e-6);
  EXPECT_NEAR(fit->params.beta_rad / kDegToRad, 1.5, 0.1);
}

TEST(MinMaxEstimator, NoiseBiasesTheAmplitudesOutwards) {
  // The documented weakness: with noise the extremes are biased outwards. 30 000 samples of
  // 0.71 mV noise per channel → the max is ≈ +3.5σ ≈ +2.5 mV, well above the ellipse fit's
  // 50 µV. Offsets stay fair (both extremes shift alike) but are noisier.
  const sim::Scenario sc = test::named("app-note");
  const test::Run r = test::run(sc);
  const ElectricalParams truth = sim::electrical_truth(sc.sensor.bridge);
  const auto mm = MinMaxEstimator().fit(r.samples);
  ASSERT_TRUE(mm.has_value()) << to_string(mm.error());
  const double bias_sin = mm->params.amplitude_sin - truth.amplitude_sin;
  const double bias_cos = mm->params.amplitude_cos - truth.amplitude_cos;
  EXPECT_GT(bias_sin, 1.0e-3);
  EXPECT_LT(bias_sin, 4.0e-3);
  EXPECT_GT(bias_cos, 1.0e-3);
  EXPECT_LT(bias_cos, 4.0e-3);
  EXPECT_NEAR(mm->params.offset_sin, truth.offset_sin, 1.5e-3);
  EXPECT_NEAR(mm->params.offset_cos, truth.offset_cos, 1.5e-3);
  // β from a noisy peak position: within a few tenths of a degree only.
  EXPECT_NEAR(mm->params.beta_rad / kDegToRad, 1.5, 0.5);
}

// ---- refusals ---------------------------------------------------------------------------

TEST(EllipseFit, RefusesTooFewSamples) {
  const auto fit = EllipseFit().fit(test::exact_arc(0.0, 180.0, 10, skewed()));
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error(), FitError::kTooFewSamples);
}

TEST(EllipseFit, RefusesNonFinite) {
  auto v = test::exact_arc(0.0, 180.0, 100, skewed());
  v[50].cos_p = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(EllipseFit().fit(v).error(), FitError::kNonFiniteInput);
  v[50].cos_p = std::numeric_limits<double>::infinity();
  EXPECT_EQ(MinMaxEstimator().fit(v).error(), FitError::kNonFiniteInput);
}

TEST(EllipseFit, RefusesTooLittleArc) {
  // 10° of shaft = 20° electrical < 60° minimum.
  EXPECT_EQ(EllipseFit().fit(test::exact_arc(10.0, 20.0, 200, skewed())).error(),
            FitError::kInsufficientArc);
  // Not moving at all.
  std::vector<Sample> still(100, test::exact_sample(33.0, skewed()));
  EXPECT_EQ(EllipseFit().fit(still).error(), FitError::kInsufficientArc);
}

TEST(EllipseFit, RefusesALine) {
  // Only the sine channel moves: the points lie on a line.
  std::vector<Sample> v;
  for (int i = 0; i < 200; ++i) {
    Sample s;
    s.sin_p = 1.65 + 0.9 * std::sin(i * 0.1);
    s.sin_n = 3.3 - s.sin_p;
    s.cos_p = s.cos_n = 1.65;
    v.push_back(s);
  }
  EXPECT_EQ(EllipseFit().fit(v).error(), FitError::kNotAnEllipse);
}

TEST(EllipseFit, RefusesAHyperbola) {
  std::vector<Sample> v;
  for (int i = -100; i <= 100; ++i) {
    const double u = i * 0.02;
    for (double sgn : {-1.0, 1.0}) {
      Sample s;
      const double x = sgn * std::cosh(u), y = std::sinh(u);  // x² − y² = 1
      s.sin_p = 1.65 + 0.5 * x;
      s.sin_n = 1.65 - 0.5 * x;
      s.cos_p = 1.65 + 0.5 * y;
      s.cos_n = 1.65 - 0.5 * y;
      v.push_back(s);
    }
  }
  EXPECT_EQ(EllipseFit().fit(v).error(), FitError::kNotAnEllipse);
}

TEST(EllipseFit, RefusesAPhaseErrorBeyondTheLimit) {
  ElectricalParams p = skewed();
  p.beta_rad = 35.0 * kDegToRad;  // limit 30° by default
  EXPECT_EQ(EllipseFit().fit(test::exact_arc(0.0, 180.0, 500, p)).error(), FitError::kNotAnEllipse);
  EllipseFitOptions o;
  o.max_beta_deg = 40.0;
  const auto fit = EllipseFit(o).fit(test::exact_arc(0.0, 180.0, 500, p));
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->params.beta_rad, p.beta_rad, 1e-9);
}

TEST(MinMaxEstimator, RefusesPartialTurns) {
  // Half an electrical period: the extremes are not all seen.
  EXPECT_EQ(MinMaxEstimator().fit(test::exact_arc(0.0, 90.0, 1000, skewed())).error(),
            FitError::kInsufficientArc);
  EXPECT_EQ(MinMaxEstimator().fit(test::exact_arc(0.0, 180.0, 10, skewed())).error(),
            FitError::kTooFewSamples);
}

TEST(FitError, MessagesAndErrorCode) {
  EXPECT_EQ(to_string(FitError::kPointSpacing), "calibration points more than 30 degrees apart");
  const std::error_code ec = FitError::kInsufficientArc;
  EXPECT_EQ(ec.category().name(), std::string("agw.calib.fit"));
  EXPECT_EQ(ec.message(), "electrical arc too short for the fit");
  EXPECT_TRUE(is_insufficient_data(FitError::kInsufficientCoverage));
  EXPECT_FALSE(is_insufficient_data(FitError::kNotAnEllipse));
}

}  // namespace
}  // namespace agw::calib
