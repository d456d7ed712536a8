// calib/angle_wrap.hpp — an angle reduced to one turn, defined once for agw_calib (zero
// offsets, table angles, reference unwrapping).
//
// Contract, for finite deg: wrap360(deg) is in [0, 360) (never 360, never −0) and
// wrap180(deg) in (−180, 180], both congruent to deg modulo 360 up to one rounding (std::fmod
// is exact; only adding 360 to a tiny negative rest rounds, and that case gives 0).
// NaN and ±infinity give NaN.
#pragma once

#include <cmath>

namespace agw::calib {

[[nodiscard]] inline double wrap360(double deg) noexcept {
  double w = std::fmod(deg, 360.0);  // (−360, 360), exact
  if (w < 0.0) w += 360.0;           // a rest above −1e-14 rounds up to 360 …
  if (w >= 360.0) w = 0.0;           // … which is 0
  return w + 0.0;                    // −0 → +0; NaN stays NaN
}

[[nodiscard]] inline double wrap180(double deg) noexcept {
  double w = std::fmod(deg, 360.0);  // (−360, 360), exact
  if (w > 180.0) {
    w -= 360.0;  // exact (Sterbenz)
  } else if (w <= -180.0) {
    w += 360.0;
  }
  return w;
}

}  // namespace agw::calib
