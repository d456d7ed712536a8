// calib-accuracy — prints the accuracy table of calib/DESIGN.md (target: peak systematic error
// ≤ 0.01°): calibrate on the simulated "app-note" run, evaluate on "app-note-eval", per method.
#include <cstdio>

#include "calib/bench/accuracy.hpp"

int main() {
  const auto rows = agw::calib::bench::accuracy_table();
  std::printf(
      "Calibration: scenario \"app-note\" (3 turns at 360 deg/s, 10 kHz). Evaluation: "
      "\"app-note-eval\" (sine sweeps over +-3 turns).\n"
      "Peak systematic error = max |mean error| over 1-degree bins of the shaft angle, "
      "constant zero offset removed.\n\n");
  std::printf("| method | peak systematic error (deg) | RMS error (deg) |\n|---|---:|---:|\n");
  for (const auto& r : rows) {
    if (!r.error.empty()) {
      std::printf("| %s | failed: %s | |\n", r.method.c_str(), r.error.c_str());
    } else {
      std::printf("| %s | %.4f | %.4f |\n", r.method.c_str(), r.figures.peak_systematic_deg,
                  r.figures.rms_deg);
    }
  }
  return 0;
}
