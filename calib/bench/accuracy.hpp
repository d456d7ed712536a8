// calib/bench/accuracy.hpp — the accuracy evaluation (target: peak systematic error ≤ 0.01°
// after ellipse + harmonics 1–8), shared by the `calib-accuracy` program (prints the table of
// calib/DESIGN.md) and the accuracy test (asserts it).
//
// Metric: run the AngleProcessor over an evaluation record, error e = position − shaft
// (continuous, degrees, the simulator's truth); bin e by the shaft angle in 1° bins; the
// constant zero offset c is the mean of the bin means; peak systematic error =
// max |bin mean − c|; RMS error = RMS of (e − c) over all valid samples (includes noise).
#pragma once

#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include "calib/angle_processor.hpp"
#include "calib/calibrate.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/types.hpp"

namespace agw::calib::bench {

struct ErrorFigures {
  double peak_systematic_deg = 0.0;
  double rms_deg = 0.0;
  double peak_abs_deg = 0.0;  ///< max |e − c| over single samples (noise included)
  std::size_t samples = 0;    ///< valid samples evaluated
  std::size_t bins = 0;       ///< 1° bins with data (360 for a full evaluation)
};

[[nodiscard]] ErrorFigures evaluate(const Calibration& calibration, std::span<const Sample> samples,
                                    std::span<const sim::Truth> truth,
                                    const AngleProcessorConfig& config = {});

struct Record {
  std::vector<Sample> samples;
  std::vector<sim::Truth> truth;
};

/// A named scenario simulated with its truth (aborts with a message if the name is unknown).
[[nodiscard]] Record simulate_named(const std::string& name);

struct AccuracyRow {
  std::string method;
  std::string error;  ///< non-empty when the calibration failed (to_string(FitError))
  ErrorFigures figures{};
};

/// The README table: calibrate on "app-note" (3 turns at constant speed), evaluate on
/// "app-note-eval" (reversing sweeps ±3 turns), per method; the electrical estimators also
/// behind a round, centred magnet (so the magnet's error does not hide their difference); and
/// the noise-only floor.
[[nodiscard]] std::vector<AccuracyRow> accuracy_table();

}  // namespace agw::calib::bench
