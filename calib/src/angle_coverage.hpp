// calib/src/angle_coverage.hpp — how much of a circle a set of angles covers, in 1° bins.
// Used for the arc/coverage quality figures and the "too little arc" refusals.
#pragma once

#include <bitset>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace agw::calib {

class AngleCoverage {
 public:
  /// Marks the 1° bin of `deg` (wrapped to [0, 360)). Non-finite values (and |deg| ≥ 1e15)
  /// are ignored.
  void add(double deg) noexcept {
    if (!(std::fabs(deg) < 1e15)) return;  // also NaN / infinity
    const auto turns = static_cast<std::int64_t>(deg * (1.0 / 360.0));
    double w = deg - 360.0 * static_cast<double>(turns);  // (−360, 360)
    if (w < 0.0) w += 360.0;
    auto bin = static_cast<unsigned>(w);
    if (bin >= 360u) bin = 0;
    bins_.set(bin);
  }
  /// 360 minus the largest circular run of empty bins, degrees in [0, 360]; 0 when empty.
  /// One bin covers 1°, so a single angle gives 1 and a full circle 360.
  [[nodiscard]] double coverage_deg() const noexcept {
    if (bins_.none()) return 0.0;
    if (bins_.all()) return 360.0;
    unsigned start = 0;
    while (!bins_.test(start))
      ++start;  // a set bin exists
    unsigned longest = 0, run = 0;
    for (unsigned i = 1; i <= 360; ++i) {
      const unsigned b = (start + i) % 360;
      if (bins_.test(b)) {
        longest = run > longest ? run : longest;
        run = 0;
      } else {
        ++run;
      }
    }
    return 360.0 - static_cast<double>(longest);
  }
  [[nodiscard]] std::size_t bins_set() const noexcept { return bins_.count(); }

 private:
  std::bitset<360> bins_;
};

}  // namespace agw::calib
