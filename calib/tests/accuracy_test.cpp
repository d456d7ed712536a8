// The accuracy target: calibrate on the app-note run (3 turns, constant speed), evaluate on a
// different run (reversing sweeps ±3 turns); ellipse + harmonics 1–8 must leave a peak
// systematic error ≤ 0.01°. The figures are those of `calib-accuracy` (same
// code, calib/bench/accuracy.hpp).
#include "calib/bench/accuracy.hpp"

#include <gtest/gtest.h>

namespace agw::calib {
namespace {

const bench::AccuracyRow& row(const std::vector<bench::AccuracyRow>& rows, std::string_view m) {
  for (const auto& r : rows) {
    if (r.method.find(m) == 0) return r;
  }
  ADD_FAILURE() << "no row " << m;
  return rows.front();
}

TEST(Accuracy, AppNoteScenario) {
  const auto rows = bench::accuracy_table();
  for (const auto& r : rows) {
    EXPECT_TRUE(r.error.empty()) << r.method << ": " << r.error;
    EXPECT_EQ(r.figures.bins, 360u) << r.method;  // every 1° bin evaluated
  }
  const auto& target = row(rows, "ellipse + harmonics 1-8, constant speed");
  const auto& floor = row(rows, "noise-only floor");
  // The accuracy target: peak systematic error ≤ 0.01°.
  EXPECT_LE(target.figures.peak_systematic_deg, 0.01);
  // The floor is what noise alone gives with this metric (bin means of ≈ 330 samples of
  // 0.01° noise: ≈ 0.0006° each, peak of 360 ≈ 0.002°); the target row is within 2× of it.
  EXPECT_LT(floor.figures.peak_systematic_deg, 0.004);
  EXPECT_LT(target.figures.peak_systematic_deg, 2.0 * floor.figures.peak_systematic_deg + 0.001);
  // Electrical calibration alone leaves the magnet's ≈ 3° 2nd harmonic: the harmonics matter.
  EXPECT_GT(row(rows, "ellipse only").figures.peak_systematic_deg, 2.5);
  EXPECT_GT(row(rows, "min/max only").figures.peak_systematic_deg, 2.5);
  // Behind a round magnet the electrical estimators alone can be compared: the ellipse fit
  // reaches the noise floor (≤ 0.005°); min/max, reading β at a noisy peak, is clearly worse
  // (0.18° in this run) but still sane (< 0.5°).
  const double ellipse_round = row(rows, "ellipse only, round magnet").figures.peak_systematic_deg;
  const double minmax_round = row(rows, "min/max only, round magnet").figures.peak_systematic_deg;
  EXPECT_LE(ellipse_round, 0.005);
  EXPECT_GT(minmax_round, 5.0 * ellipse_round);
  EXPECT_LT(minmax_round, 0.5);
  // Encoder reference: as good as constant speed on this bench.
  EXPECT_LE(row(rows, "ellipse + harmonics 1-8, encoder column").figures.peak_systematic_deg, 0.01);
  // Tables: linear interpolation of the 3° 2nd harmonic, ≤ A·(2w)²/8 at spacing w (0.046° at
  // 10°, 0.011° at 5°), roughly halved by the least-squares nodes.
  EXPECT_LT(row(rows, "ellipse + 36-point table").figures.peak_systematic_deg, 0.04);
  EXPECT_LT(row(rows, "ellipse + 72-point table").figures.peak_systematic_deg, 0.011);
}

TEST(Accuracy, SelfCalibrationOnRealDrives) {
  // ≈ 5 revolutions at 120 rpm: ±10 % ramp, ±5 % ripple at 7.3 Hz, both — each ≤ 0.01° with
  // the motion model, and far from it with the constant-speed model (which the motion model
  // replaces). Synchronous ripple is the physical limit: the self-calibration keeps its
  // ≈ 0.57° (1 % of speed once per revolution = 0.01·360°/2π), the encoder column removes it.
  const auto rows = bench::accuracy_table();
  auto peak = [&](std::string_view m) { return row(rows, m).figures.peak_systematic_deg; };
  EXPECT_LE(peak("self-calibration, speed ramp +-10 % (drive-ramp), motion model"), 0.01);
  EXPECT_LE(peak("self-calibration, ripple +-5 % at 7.3 Hz (drive-ripple), motion model"), 0.01);
  EXPECT_LE(peak("self-calibration, ramp + ripple (drive-ramp-ripple), motion model"), 0.01);
  EXPECT_LE(peak("self-calibration, hand-turned (hand-turned), motion model"), 0.01);
  EXPECT_GT(peak("self-calibration, speed ramp +-10 % (drive-ramp), constant-speed model"), 0.5);
  EXPECT_GT(peak("self-calibration, ripple +-5 % at 7.3 Hz (drive-ripple), constant-speed model"),
            0.05);
  EXPECT_GT(peak("self-calibration, ramp + ripple (drive-ramp-ripple), constant-speed model"), 0.5);
  const double sync =
      peak("self-calibration, synchronous ripple +-1 % (drive-ripple-sync), motion model");
  EXPECT_NEAR(sync, 0.01 * 360.0 / (2.0 * 3.14159265358979), 0.05);
  EXPECT_LE(peak("encoder column, synchronous ripple +-1 % (drive-ripple-sync)"), 0.01);
}

}  // namespace
}  // namespace agw::calib
