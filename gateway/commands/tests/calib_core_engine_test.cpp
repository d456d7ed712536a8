// CalibCoreEngine with synthetic sensor samples (the electrical model of calib/types.hpp, no
// noise): revolutions and progress, bounded decimation, fits per method and their errors.
#include "gateway/commands/calib_core_engine.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iterator>
#include <numbers>
#include <string_view>
#include <utility>
#include <variant>

#include "calib/angle_processor.hpp"
#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

namespace agw::gateway::commands {
namespace {

constexpr double kVcc = 3.3;
const calib::ElectricalParams kTrue{0.030, -0.020, 1.98, 1.98 * 0.97,
                                    1.5 * std::numbers::pi / 180.0};

/// A sample at field angle theta_deg with the model's offsets, amplitudes and β.
calib::Sample sample_at(double t, double theta_deg) {
  const double th = theta_deg * std::numbers::pi / 180.0;
  const double phi = 2.0 * th;
  const double sd = kTrue.offset_sin + kTrue.amplitude_sin * std::sin(phi + kTrue.beta_rad);
  const double cd = kTrue.offset_cos + kTrue.amplitude_cos * std::cos(phi);
  calib::Sample s;
  s.t_s = t;
  s.sin_p = kVcc / 2 + sd / 2;
  s.sin_n = kVcc / 2 - sd / 2;
  s.cos_p = kVcc / 2 + cd / 2;
  s.cos_n = kVcc / 2 - cd / 2;
  s.q0 = std::sin(th) < 0;
  s.q1 = std::cos(th) < 0;
  return s;
}

/// Constant speed: `revs` turns in `n` samples at 10 kHz.
void rotate(CalibCoreEngine& e, double revs, int n, double start_deg = 10.0) {
  for (int i = 0; i < n; ++i)
    e.feed(sample_at(i * 1e-4, start_deg + 360.0 * revs * i / n));
}

TEST(CalibCoreEngine, IgnoresSamplesOutsideACollection) {
  CalibCoreEngine e;
  rotate(e, 2.0, 2000);
  EXPECT_EQ(e.kept(), 0u);
  EXPECT_EQ(e.progress(), CollectionProgress{});
}

TEST(CalibCoreEngine, ProgressAndCompletion) {
  CalibCoreEngine e;
  e.begin({Method::kEllipse, 2, kDefaultHarmonicMask}, {});
  rotate(e, 1.0, 5000);
  // 1 of 2 revolutions; one sample step (0.072°) of slack.
  EXPECT_NEAR(e.progress().revolutions, 1.0, 0.001);
  EXPECT_EQ(e.progress().percent, 49);  // floor(99.98 %/2)
  EXPECT_FALSE(e.progress().complete);
  rotate(e, 1.1, 5500, 370.0);
  EXPECT_TRUE(e.progress().complete);
  EXPECT_EQ(e.progress().percent, 100);
  e.stop();
  const std::size_t kept = e.kept();
  rotate(e, 1.0, 100);
  EXPECT_EQ(e.kept(), kept) << "no samples after stop()";
}

TEST(CalibCoreEngine, EllipseFitRecoversTheElectricalModel) {
  CalibCoreEngine e;
  calib::Calibration in_effect;
  in_effect.zero_offset_deg = 33.0;
  in_effect.direction = -1;
  e.begin({Method::kEllipse, 1, kDefaultHarmonicMask}, in_effect);
  rotate(e, 1.2, 6000);
  e.stop();
  const auto r = e.fit();
  ASSERT_TRUE(r);
  const auto& p = r->calibration.electrical;
  // Noise-free samples: only the fit's numerics remain (µV level).
  EXPECT_NEAR(p.offset_sin, kTrue.offset_sin, 1e-5);
  EXPECT_NEAR(p.offset_cos, kTrue.offset_cos, 1e-5);
  EXPECT_NEAR(p.amplitude_sin, kTrue.amplitude_sin, 1e-5);
  EXPECT_NEAR(p.amplitude_cos, kTrue.amplitude_cos, 1e-5);
  EXPECT_NEAR(p.beta_rad, kTrue.beta_rad, 1e-5);
  EXPECT_TRUE(r->calibration.calibrated);
  EXPECT_EQ(r->calibration.zero_offset_deg, 33.0) << "the user's zero stays";
  EXPECT_EQ(r->calibration.direction, -1);
  EXPECT_EQ(r->calibration.mechanical, calib::MechanicalCorrection::kNone);
  EXPECT_TRUE(r->figures.has(ResultIndex::kOffsetSinMv));
  EXPECT_NEAR(r->figures.values[static_cast<int>(ResultIndex::kOffsetSinMv)], 30.0f, 0.01f);
  EXPECT_EQ(r->figures.values[static_cast<int>(ResultIndex::kSampleCount)], 6000.0f);
  EXPECT_FALSE(r->figures.has(ResultIndex::kPointCount));
}

TEST(CalibCoreEngine, BoundedMemoryKeepsAUniformTimeOrderedGrid) {
  CalibCoreEngine e(CalibCoreEngineConfig{1000});
  e.begin({Method::kHarmonicConstantSpeed, 3, kDefaultHarmonicMask}, {});
  rotate(e, 3.05, 20000);
  EXPECT_TRUE(e.progress().complete);
  EXPECT_LE(e.kept(), 1000u);
  EXPECT_EQ(e.stride(), 32u);  // 20000 / 32 = 625 ≤ 1000 < 20000 / 16
  e.stop();
  const auto r = e.fit();  // constant speed needs increasing time: the grid was re-sorted
  ASSERT_TRUE(r) << r.error().text;
  EXPECT_EQ(r->calibration.mechanical, calib::MechanicalCorrection::kHarmonic);
  EXPECT_NEAR(r->calibration.electrical.offset_sin, kTrue.offset_sin, 1e-4);
  EXPECT_EQ(r->figures.values[static_cast<int>(ResultIndex::kSampleCount)], 625.0f);
  EXPECT_TRUE(r->figures.has(ResultIndex::kRmsAngleResidualDeg));
}

TEST(CalibCoreEngine, SelfCalibrationCollectsALittleBeyondTheRequestedRevolutions) {
  CalibCoreEngine e;
  e.begin({Method::kHarmonicConstantSpeed, 2, kDefaultHarmonicMask}, {});
  rotate(e, 2.0, 20000);
  EXPECT_FALSE(e.progress().complete) << "2 of 2.02 revolutions";
  EXPECT_EQ(e.progress().percent, 99);
  rotate(e, 0.03, 300, 730.0);
  EXPECT_TRUE(e.progress().complete);
  EXPECT_EQ(e.progress().percent, 100);
}

TEST(CalibCoreEngine, TooLittleDataIsInsufficient) {
  CalibCoreEngine e;
  e.begin({Method::kEllipse, 1, kDefaultHarmonicMask}, {});
  rotate(e, 0.01, 10);
  e.stop();
  EXPECT_EQ(e.fit().error().failure, FitFailure::kInsufficientData);
}

TEST(CalibCoreEngine, MultipointTableReadsTheReference) {
  for (const std::int8_t direction : {std::int8_t{1}, std::int8_t{-1}}) {
    CalibCoreEngine e;
    calib::Calibration in_effect;
    in_effect.calibrated = true;
    in_effect.direction = direction;
    e.begin({Method::kMultipoint, 0, kDefaultHarmonicMask}, in_effect);
    // 24 points every 15°: the measured angle is off from the truth by 5° + 0.2·sin θ.
    for (int i = 0; i < 24; ++i) {
      const double truth = 15.0 * i;
      const double measured = truth + 5.0 + 0.2 * std::sin(truth * std::numbers::pi / 180.0);
      const double user_reference = std::fmod(direction * truth + 720.0, 360.0);
      SampleObservation at{0.0, measured, true, 1};
      ASSERT_TRUE(e.add_point(user_reference, at)) << i;
    }
    EXPECT_EQ(e.progress().points, 24);
    EXPECT_EQ(e.progress().percent, 100);
    EXPECT_FALSE(e.progress().complete) << "MULTIPOINT ends with FINISH only";
    const auto r = e.fit();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->calibration.mechanical, calib::MechanicalCorrection::kTable);
    EXPECT_EQ(r->calibration.table.count, 24);
    // At a point, the user angle is the reference: d·(θm − err(θm)) − zero.
    const calib::Calibration& c = r->calibration;
    const double measured = 90.0 + 5.0 + 0.2;
    double err = 0.0;
    for (std::size_t i = 0; i < c.table.count; ++i)
      if (std::abs(c.table.measured_deg[i] - measured) < 1e-9) err = c.table.error_deg[i];
    double user = std::fmod(direction * (measured - err) - c.zero_offset_deg, 360.0);
    if (user < 0) user += 360.0;
    EXPECT_NEAR(user, std::fmod(direction * 90.0 + 360.0, 360.0), 1e-6) << int(direction);
    EXPECT_EQ(r->figures.values[static_cast<int>(ResultIndex::kPointCount)], 24.0f);
  }
}

TEST(CalibCoreEngine, PointRules) {
  CalibCoreEngine e;
  e.begin({Method::kMultipoint, 0, kDefaultHarmonicMask}, {});
  EXPECT_TRUE(e.add_point(10.0, {0, 100.0, true, 1}));
  EXPECT_EQ(e.add_point(20.0, {0, 100.3, true, 1}).error(), PointError::kDuplicate);
  EXPECT_EQ(e.add_point(20.0, {0, 460.2, true, 1}).error(), PointError::kDuplicate) << "wraps";
  // Three points 120° apart: spacing above 30° → NACK_POINT_SPACING or too few points.
  EXPECT_TRUE(e.add_point(130.0, {0, 220.0, true, 1}));
  EXPECT_TRUE(e.add_point(250.0, {0, 340.0, true, 1}));
  const auto r = e.fit();
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error().failure == FitFailure::kPointSpacing ||
              r.error().failure == FitFailure::kInsufficientData);
  CalibCoreEngine full;
  full.begin({Method::kMultipoint, 0, kDefaultHarmonicMask}, {});
  for (std::size_t i = 0; i < kMaxSessionPoints; ++i)
    ASSERT_TRUE(full.add_point(0.0, {0, 0.51 * static_cast<double>(i) + 0.05, true, 1})) << i;
  EXPECT_EQ(full.add_point(0.0, {0, 359.0, true, 1}).error(), PointError::kTableFull);
}

}  // namespace
}  // namespace agw::gateway::commands

namespace agw::gateway::commands {
namespace {

// ADD_POINT's ReferenceAngle is in the user's frame (after direction and zero): through the real
// run-time path, a MULTIPOINT fit must make the user angle read every reference, whatever the
// direction and the zero in effect before.
TEST(CalibCoreEngine, MultipointReferencesAreUserAnglesThroughTheRunTimePath) {
  for (const std::int8_t direction : {std::int8_t{1}, std::int8_t{-1}}) {
    for (const double zero_before : {0.0, 33.0, 301.5}) {
      SCOPED_TRACE(::testing::Message()
                   << "direction " << int(direction) << " zero " << zero_before);
      calib::Calibration in_effect;
      in_effect.calibrated = true;
      in_effect.electrical = kTrue;
      in_effect.direction = direction;
      in_effect.zero_offset_deg = zero_before;
      CalibCoreEngine e;
      e.begin({Method::kMultipoint, 0, kDefaultHarmonicMask}, in_effect);
      // The shaft at truth 0°, 15°, …: the field angle is off by 5° + 0.3·sin(2·truth). The
      // tester's reference frame puts its 0 at truth 0 and counts in the gateway's direction.
      const auto field_at = [](double truth) {
        return truth + 5.0 + 0.3 * std::sin(2.0 * truth * std::numbers::pi / 180.0);
      };
      const auto reference_at = [&](double truth) {
        return std::fmod(direction * truth + 720.0, 360.0);
      };
      calib::AngleProcessor before(in_effect);
      for (int i = 0; i < 24; ++i) {
        const double truth = 15.0 * i;
        const calib::AngleOutput o = before.process_reference(sample_at(i * 1e-3, field_at(truth)));
        ASSERT_TRUE(o.valid);
        ASSERT_TRUE(
            e.add_point(reference_at(truth), {o.angle_deg, before.measured_deg(), true, 1}));
      }
      const auto r = e.fit();
      ASSERT_TRUE(r);
      calib::AngleProcessor after(r->calibration);
      for (int i = 0; i < 24; ++i) {
        const double truth = 15.0 * i;
        const calib::AngleOutput o = after.process_reference(sample_at(i * 1e-3, field_at(truth)));
        // 1e-6°: noise-free samples, exact table nodes; only the electrical numerics remain.
        EXPECT_NEAR(std::remainder(o.angle_deg - reference_at(truth), 360.0), 0.0, 1e-6)
            << "truth " << truth;
      }
    }
  }
}

}  // namespace
}  // namespace agw::gateway::commands

namespace agw::gateway::commands {
namespace {

/// Feeds a simulated run until the engine says the requested revolutions are covered.
void collect(CalibCoreEngine& e, const calib::sim::Scenario& sc) {
  const auto samples = calib::sim::simulate(sc);
  ASSERT_TRUE(samples) << sc.name;
  for (const calib::Sample& s : *samples) {
    e.feed(s);
    if (e.progress().complete) break;
  }
  e.stop();
}

void collect(CalibCoreEngine& e, std::string_view scenario) {
  const auto sc = calib::sim::named_scenario(scenario);
  ASSERT_TRUE(sc) << scenario;
  collect(e, *sc);
}

float figure(const FitFigures& f, ResultIndex i) {
  EXPECT_TRUE(f.has(i)) << to_string(i);
  return f.value(i);
}

// HARMONIC_CONSTANT_SPEED is the self-calibration with the motion model: on a speed ramp it
// reports the ramp (trend speeds) and the verdict, in the user's direction.
TEST(CalibCoreEngine, SelfCalibrationReportsTheDrivesMotion) {
  for (const std::int8_t direction : {std::int8_t{1}, std::int8_t{-1}}) {
    SCOPED_TRACE(int(direction));
    calib::Calibration in_effect;
    in_effect.direction = direction;
    CalibCoreEngine e;
    e.begin({Method::kHarmonicConstantSpeed, 4, kDefaultHarmonicMask}, in_effect);
    collect(e, "drive-ramp");  // 648 → 792 °/s over 5 revolutions
    const auto r = e.fit();
    ASSERT_TRUE(r) << r.error().text;
    const FitFigures& f = r->figures;
    EXPECT_EQ(r->calibration.mechanical, calib::MechanicalCorrection::kHarmonic);
    EXPECT_EQ(figure(f, ResultIndex::kQuality), static_cast<float>(FitQuality::kGood));
    EXPECT_EQ(figure(f, ResultIndex::kMotionWarnings), 0.0f);
    EXPECT_NEAR(figure(f, ResultIndex::kRevolutions), 4.02, 0.02);
    // 4 of the 5 revolutions: the speed rises 648 → ≈ 763 °/s (v² = v0² + 2·a·travel).
    const double d = direction;
    EXPECT_NEAR(figure(f, ResultIndex::kStartSpeedDps), d * 648.0, 3.0);
    EXPECT_NEAR(figure(f, ResultIndex::kEndSpeedDps), d * 763.0, 3.0);
    EXPECT_NEAR(figure(f, ResultIndex::kMinSpeedDps), d * 648.0, 3.0);
    EXPECT_NEAR(figure(f, ResultIndex::kMaxSpeedDps), d * 763.0, 3.0);
    EXPECT_NEAR(figure(f, ResultIndex::kMeanSpeedDps), d * 705.0, 3.0);
    EXPECT_EQ(figure(f, ResultIndex::kRippleToneCount), 0.0f);
    EXPECT_FALSE(f.has(ResultIndex::kRipple1FrequencyHz));
    EXPECT_LT(figure(f, ResultIndex::kUnexplainedRmsDeg), 0.002f);
    EXPECT_LT(figure(f, ResultIndex::kLeakageEstimateDeg), 0.003f);
    EXPECT_NEAR(figure(f, ResultIndex::kNoiseRmsDeg), 0.0102, 0.002);
  }
}

TEST(CalibCoreEngine, SelfCalibrationReportsRippleTones) {
  CalibCoreEngine e;
  e.begin({Method::kHarmonicConstantSpeed, 4, kDefaultHarmonicMask}, {});
  collect(e, "drive-ramp-ripple");  // ±5 % at 7.3 Hz on the ramp
  const auto r = e.fit();
  ASSERT_TRUE(r) << r.error().text;
  const FitFigures& f = r->figures;
  EXPECT_EQ(figure(f, ResultIndex::kRippleToneCount), 1.0f);
  EXPECT_NEAR(figure(f, ResultIndex::kRipple1FrequencyHz), 7.3, 0.05);
  EXPECT_NEAR(figure(f, ResultIndex::kRipple1SpeedPercent), 5.0, 0.5);
  EXPECT_FALSE(f.has(ResultIndex::kRipple2FrequencyHz));
}

// A stop or a reversal in the run: refused (NACK_FIT_FAILED) with the reason's code and text,
// and the first look's figures that show it.
TEST(CalibCoreEngine, SelfCalibrationRefusesAStopOrAReversalWithItsReason) {
  struct Case {
    std::string_view scenario;
    calib::FitError error;
  };
  for (const Case c : {Case{"drive-stop", calib::FitError::kShaftStopped},
                       Case{"drive-reversal", calib::FitError::kDirectionReversal}}) {
    SCOPED_TRACE(c.scenario);
    CalibCoreEngine e;
    e.begin({Method::kHarmonicConstantSpeed, 3, kDefaultHarmonicMask}, {});
    collect(e, c.scenario);
    const auto r = e.fit();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().failure, FitFailure::kFitFailed);
    EXPECT_EQ(r.error().reason, static_cast<std::uint8_t>(c.error));
    EXPECT_EQ(r.error().text, calib::to_string(c.error));
    const FitFigures& f = r.error().figures;
    EXPECT_GE(figure(f, ResultIndex::kRevolutions), 2.0f);
    EXPECT_NEAR(figure(f, ResultIndex::kMeanSpeedDps), 600.0, 150.0);
    if (c.error == calib::FitError::kShaftStopped)
      EXPECT_LT(std::abs(figure(f, ResultIndex::kMinSpeedDps)), 0.2f * 720.0f);
    else
      EXPECT_LT(figure(f, ResultIndex::kMinSpeedDps), 0.0f) << "backwards";
    EXPECT_FALSE(f.has(ResultIndex::kQuality)) << "the machine's";
  }
}

// Ripple at 2.025 × the rotation frequency (±5 % at 4.05 Hz on 720 °/s) cannot be told from the
// 2nd-harmonic sensor error over 5 revolutions: refused, and the figures of the fit without its
// residual limits show what the fit saw (the unexplained residual behind the refusal).
TEST(CalibCoreEngine, InseparableRippleIsRefusedWithTheFitsFigures) {
  auto sc = calib::sim::named_scenario("drive-ripple");
  ASSERT_TRUE(sc);
  auto& drive = std::get<calib::sim::Drive>(sc->motion.segments.at(0));
  ASSERT_EQ(drive.ripple.size(), 1u);
  drive.ripple[0].frequency_hz = 4.05;
  CalibCoreEngine e;
  e.begin({Method::kHarmonicConstantSpeed, 4, kDefaultHarmonicMask}, {});
  collect(e, *sc);
  const auto r = e.fit();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().failure, FitFailure::kFitFailed);
  const auto reason = static_cast<calib::FitError>(r.error().reason);
  EXPECT_TRUE(reason == calib::FitError::kRippleNotSeparable ||
              reason == calib::FitError::kMotionNotExplained)
      << r.error().text;
  EXPECT_EQ(r.error().text, calib::to_string(reason));
  const FitFigures& f = r.error().figures;
  EXPECT_NEAR(figure(f, ResultIndex::kMeanSpeedDps), 720.0, 10.0);
  EXPECT_NEAR(figure(f, ResultIndex::kRevolutions), 4.02, 0.05);
  EXPECT_TRUE(f.has(ResultIndex::kStartSpeedDps)) << "the fit's figures, not the first look's";
  EXPECT_TRUE(f.has(ResultIndex::kMotionWarnings));
  EXPECT_GT(
      figure(f, ResultIndex::kUnexplainedRmsDeg) + figure(f, ResultIndex::kLeakageEstimateDeg),
      0.003f)
      << "what the refusal rests on";
  EXPECT_FALSE(f.has(ResultIndex::kQuality)) << "the machine's";
}

TEST(CalibCoreEngine, TooFewRevolutionsForTheSelfCalibrationAreInsufficientData) {
  CalibCoreEngine e;
  e.begin({Method::kHarmonicConstantSpeed, 3, kDefaultHarmonicMask}, {});
  rotate(e, 1.5, 15000);  // FINISH before the revolutions are covered
  e.stop();
  const auto r = e.fit();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().failure, FitFailure::kInsufficientData);
  EXPECT_EQ(r.error().reason, static_cast<std::uint8_t>(calib::FitError::kTooFewRevolutions));
  EXPECT_NEAR(figure(r.error().figures, ResultIndex::kRevolutions), 1.5, 0.01);
}

TEST(CalibCoreEngine, EveryMethodGivesAVerdict) {
  CalibCoreEngine e;
  e.begin({Method::kEllipse, 1, kDefaultHarmonicMask}, {});
  rotate(e, 1.2, 6000);
  e.stop();
  const auto r = e.fit();
  ASSERT_TRUE(r);
  EXPECT_EQ(figure(r->figures, ResultIndex::kQuality), static_cast<float>(FitQuality::kGood));
  EXPECT_FALSE(r->figures.has(ResultIndex::kMotionWarnings)) << "no motion model for ELLIPSE";
}

// Every calib refusal has one NACK, its number as REFUSAL_REASON and its words for the log. The
// table is written out (not derived from calib::is_insufficient_data) so that a change in
// calib that moves a refusal to another NACK shows up here as a contract change.
TEST(CalibCoreEngine, EveryCalibRefusalMapsToItsNackAndReason) {
  using calib::FitError;
  const std::pair<FitError, FitFailure> table[] = {
      {FitError::kTooFewSamples, FitFailure::kInsufficientData},
      {FitError::kNonFiniteInput, FitFailure::kFitFailed},
      {FitError::kInsufficientArc, FitFailure::kInsufficientData},
      {FitError::kNotAnEllipse, FitFailure::kFitFailed},
      {FitError::kInsufficientCoverage, FitFailure::kInsufficientData},
      {FitError::kNoMotion, FitFailure::kInsufficientData},
      {FitError::kReferenceMismatch, FitFailure::kFitFailed},
      {FitError::kInvalidOrders, FitFailure::kFitFailed},
      {FitError::kInvalidParameters, FitFailure::kFitFailed},
      {FitError::kTooFewPoints, FitFailure::kInsufficientData},
      {FitError::kTooManyPoints, FitFailure::kFitFailed},
      {FitError::kDuplicatePoint, FitFailure::kFitFailed},
      {FitError::kPointSpacing, FitFailure::kPointSpacing},
      {FitError::kIllConditioned, FitFailure::kFitFailed},
      {FitError::kTimeNotIncreasing, FitFailure::kFitFailed},
      {FitError::kTooFewRevolutions, FitFailure::kInsufficientData},
      {FitError::kShaftStopped, FitFailure::kFitFailed},
      {FitError::kDirectionReversal, FitFailure::kFitFailed},
      {FitError::kRippleNotSeparable, FitFailure::kFitFailed},
      {FitError::kMotionNotExplained, FitFailure::kFitFailed},
      {FitError::kInvalidOptions, FitFailure::kFitFailed},
  };
  ASSERT_EQ(std::size(table), static_cast<std::size_t>(FitError::kInvalidOptions))
      << "a FitError without a row";
  for (std::size_t i = 0; i < std::size(table); ++i) {
    const auto [error, failure] = table[i];
    SCOPED_TRACE(calib::to_string(error));
    EXPECT_EQ(static_cast<std::size_t>(error), i + 1) << "REFUSAL_REASON numbers are the contract";
    const FitRefusal r = refusal_of(error);
    EXPECT_EQ(r.failure, failure);
    EXPECT_EQ(r.reason, static_cast<std::uint8_t>(i + 1));
    EXPECT_EQ(r.text, calib::to_string(error));
    EXPECT_NE(r.text, "unknown fit error");
    EXPECT_EQ(r.figures, FitFigures{});
  }
}

// Refusals from real runs carry their reason: an ellipse run far too short, and a multipoint
// table with one point.
TEST(CalibCoreEngine, RefusalsFromARunCarryTheirReason) {
  CalibCoreEngine ellipse;
  ellipse.begin({Method::kEllipse, 1, kDefaultHarmonicMask}, {});
  rotate(ellipse, 0.01, 10);
  ellipse.stop();
  const auto r = ellipse.fit();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().reason, 0);
  EXPECT_EQ(r.error(), refusal_of(static_cast<calib::FitError>(r.error().reason)));

  CalibCoreEngine table;
  table.begin({Method::kMultipoint, 0, kDefaultHarmonicMask}, {});
  ASSERT_TRUE(table.add_point(0.0, {0, 0.0, true, 1}));
  table.stop();
  const auto t = table.fit();
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error().failure, FitFailure::kInsufficientData);
  EXPECT_EQ(t.error().reason, static_cast<std::uint8_t>(calib::FitError::kTooFewPoints));
  EXPECT_EQ(t.error().text, calib::to_string(calib::FitError::kTooFewPoints));
}

}  // namespace
}  // namespace agw::gateway::commands
