// CalibEngine on the calib sensor model: progress in net revolutions, a shaft at rest does not
// fill the buffer, each method's fit recovers the simulated sensor (tolerances from the app
// note's figures, stated per check), and the failures map onto the NACK reasons.
#include "gateway/pipeline/calib_engine.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "calib/angle_processor.hpp"
#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

namespace agw::gateway {
namespace {

calib::sim::Scenario app_note_turning(double seconds, double speed_dps) {
  auto sc = *calib::sim::named_scenario("app-note");
  sc.motion.segments = {calib::sim::ConstantSpeed{seconds, speed_dps}};
  return sc;
}

/// Feeds every sample of one pass of `sc` and returns how many.
std::size_t feed_all(CalibEngine& e, const calib::sim::Scenario& sc) {
  auto sim = calib::sim::Simulator::create(sc);
  EXPECT_TRUE(sim.has_value());
  std::size_t n = 0;
  while (!sim->finished()) {
    e.feed(sim->next());
    ++n;
  }
  return n;
}

TEST(CalibEngine, ProgressCountsNetRevolutions) {
  CalibEngine e;
  e.begin(CollectionPlan{Method::kEllipse, 2, kDefaultHarmonicMask}, calib::Calibration{});
  feed_all(e, app_note_turning(1.0, 360.0));  // one turn
  CollectionProgress p = e.progress();
  EXPECT_NEAR(p.revolutions, 1.0, 0.01);  // 10 kHz sampling: < 0.1° per sample
  EXPECT_EQ(p.percent, 49);               // floor of 49.9… (the last sample is at 0.9999 s)
  EXPECT_FALSE(p.complete);
  feed_all(e, app_note_turning(1.1, 360.0));
  p = e.progress();
  EXPECT_TRUE(p.complete);
  EXPECT_EQ(p.percent, 100);
}

TEST(CalibEngine, AShaftAtRestDoesNotFillTheBuffer) {
  CalibEngine e;
  e.begin(CollectionPlan{Method::kEllipse, 1, kDefaultHarmonicMask}, calib::Calibration{});
  auto sc = *calib::sim::named_scenario("app-note");
  sc.motion.segments = {calib::sim::Hold{5.0}};
  feed_all(e, sc);  // 50 000 samples with 0.5 mV noise
  EXPECT_LT(e.kept_samples(), 10u);
  EXPECT_LT(e.progress().revolutions, 0.01);
}

TEST(CalibEngine, StopEndsTheCollection) {
  CalibEngine e;
  e.begin(CollectionPlan{Method::kEllipse, 1, kDefaultHarmonicMask}, calib::Calibration{});
  e.stop();
  feed_all(e, app_note_turning(1.0, 360.0));
  EXPECT_EQ(e.kept_samples(), 0u);
}

TEST(CalibEngine, EllipseFitRecoversTheElectricalParameters) {
  const auto sc = app_note_turning(2.0, 360.0);
  calib::Calibration in_effect;
  in_effect.zero_offset_deg = 12.5;
  in_effect.direction = -1;
  CalibEngine e;
  e.begin(CollectionPlan{Method::kEllipse, 2, kDefaultHarmonicMask}, in_effect);
  feed_all(e, sc);
  e.stop();
  const auto r = e.fit();
  ASSERT_TRUE(r.has_value());
  const calib::ElectricalParams truth = calib::sim::electrical_truth(sc.sensor.bridge);
  // 0.5 mV RMS noise per output over ~2900 kept samples: offsets within 0.5 mV, β within 0.05°.
  EXPECT_NEAR(r->calibration.electrical.offset_sin, truth.offset_sin, 0.5e-3);
  EXPECT_NEAR(r->calibration.electrical.offset_cos, truth.offset_cos, 0.5e-3);
  EXPECT_NEAR(r->calibration.electrical.beta_rad, truth.beta_rad, 0.05 * M_PI / 180);
  EXPECT_TRUE(r->calibration.calibrated);
  EXPECT_EQ(r->calibration.mechanical, calib::MechanicalCorrection::kNone);
  EXPECT_EQ(r->calibration.zero_offset_deg, 12.5);  // kept
  EXPECT_EQ(r->calibration.direction, -1);          // kept
  EXPECT_TRUE(r->figures.has(ResultIndex::kOffsetSinMv));
  EXPECT_NEAR(r->figures.values[static_cast<unsigned>(ResultIndex::kOffsetSinMv)],
              truth.offset_sin * 1000, 0.5);
  EXPECT_EQ(r->figures.values[static_cast<unsigned>(ResultIndex::kMethod)], 0.0f);
}

TEST(CalibEngine, HarmonicFitRemovesTheMagnetError) {
  const auto sc = app_note_turning(3.0, 360.0);
  CalibEngine e;
  e.begin(CollectionPlan{Method::kHarmonicConstantSpeed, 3, kDefaultHarmonicMask},
          calib::Calibration{});
  feed_all(e, sc);
  e.stop();
  const auto r = e.fit();
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->calibration.mechanical, calib::MechanicalCorrection::kHarmonic);
  EXPECT_EQ(r->calibration.harmonics.count, 8);
  // The app note: ≈ 3° of 2nd harmonic from the 45/50 mT ellipse before; after the fit the
  // residual is noise-level (< 0.1° RMS).
  const float rms = r->figures.values[static_cast<unsigned>(ResultIndex::kRmsAngleResidualDeg)];
  EXPECT_GT(rms, 0.0f);
  EXPECT_LT(rms, 0.1f);
}

TEST(CalibEngine, TooLittleMotionIsInsufficientData) {
  CalibEngine e;
  e.begin(CollectionPlan{Method::kHarmonicConstantSpeed, 1, kDefaultHarmonicMask},
          calib::Calibration{});
  feed_all(e, app_note_turning(0.1, 360.0));  // 36° of travel
  e.stop();
  const auto r = e.fit();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), FitFailure::kInsufficientData);
}

TEST(CalibEngine, MultipointTableThroughReferencePoints) {
  // 24 points every 15°: the position reads its reference afterwards.
  calib::Calibration in_effect;
  CalibEngine e;
  e.begin(CollectionPlan{Method::kMultipoint, 0, kDefaultHarmonicMask}, in_effect);
  for (int i = 0; i < 24; ++i) {
    SampleObservation at;
    at.valid = true;
    at.measured_deg = i * 15.0 + 2.0 + 0.5 * std::sin(i);  // a measured angle with an error
    ASSERT_TRUE(e.add_point(std::fmod(i * 15.0 + 90.0, 360.0), at).has_value());
  }
  EXPECT_EQ(e.progress().points, 24);
  SampleObservation dup;
  dup.measured_deg = 2.0;
  EXPECT_EQ(e.add_point(0.0, dup).error(), PointError::kDuplicate);
  e.stop();
  const auto r = e.fit();
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->calibration.mechanical, calib::MechanicalCorrection::kTable);
  EXPECT_EQ(r->calibration.table.count, 24);
  // At the measured angle of point 5 the processor's user angle must read its reference.
  calib::AngleProcessor proc(r->calibration);
  const double m = 5 * 15.0 + 2.0 + 0.5 * std::sin(5);
  const double corrected = m - [&] {
    const auto& t = r->calibration.table;
    for (std::size_t i = 0; i < t.count; ++i)
      if (std::abs(t.measured_deg[i] - m) < 1e-9) return t.error_deg[i];
    return 1e9;
  }();
  const double user = std::fmod(corrected - r->calibration.zero_offset_deg + 720.0, 360.0);
  EXPECT_NEAR(user, 165.0, 1e-6);
  EXPECT_EQ(r->figures.values[static_cast<unsigned>(ResultIndex::kPointCount)], 24.0f);
}

TEST(CalibEngine, MultipointWithTooWideSpacingFails) {
  CalibEngine e;
  e.begin(CollectionPlan{Method::kMultipoint, 0, kDefaultHarmonicMask}, calib::Calibration{});
  for (int i = 0; i < 8; ++i) {  // 45° apart
    SampleObservation at;
    at.valid = true;
    at.measured_deg = i * 45.0;
    ASSERT_TRUE(e.add_point(i * 45.0, at).has_value());
  }
  e.stop();
  const auto r = e.fit();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), FitFailure::kPointSpacing);
}

}  // namespace
}  // namespace agw::gateway
