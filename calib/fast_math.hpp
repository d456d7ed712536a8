// calib/fast_math.hpp — the elementary functions of the per-sample path without libm calls
// (on baseline x86-64 even std::floor/std::round are library calls).
//
// Contract: fast_atan2(y, x) returns the angle of (x, y) in radians in [−π, π], like
// std::atan2, with |error| ≤ kFastAtan2MaxErrorRad (3.8e-8 rad = 2.2e-6°) for every finite
// input (tested over the full circle and at the octant edges). fast_atan2(0, 0) = 0.
// No branches on data beyond three selects; no libm call.
#pragma once

#include <cmath>
#include <cstdint>

namespace agw::calib {

/// Bound on |fast_atan2(y, x) − atan2(y, x)|, radians (tests assert it).
inline constexpr double kFastAtan2MaxErrorRad = 4.0e-8;

[[nodiscard]] inline double fast_atan2(double y, double x) noexcept {
  constexpr double kPi = 3.14159265358979323846;
  const double ax = std::fabs(x);
  const double ay = std::fabs(y);
  const bool swap = ay > ax;
  const double num = swap ? ax : ay;
  const double den = swap ? ay : ax;
  const double t = den > 0.0 ? num / den : 0.0;  // in [0, 1]
  const double z = t * t;
  // Near-minimax odd polynomial for atan on [0, 1] (Lawson-weighted least squares, 8 terms).
  double p = -0.00405456687000534701;
  p = p * z + 0.0218629570624060312;
  p = p * z - 0.0559123264436180508;
  p = p * z + 0.0964219739153297095;
  p = p * z - 0.139086296249839545;
  p = p * z + 0.199465656819940180;
  p = p * z - 0.333298607894167055;
  p = p * z + 0.999999335580912677;
  double a = p * t;  // atan(num/den) in [0, π/4]
  if (swap) a = 0.5 * kPi - a;
  if (x < 0.0) a = kPi - a;
  return std::copysign(a, y);
}

/// floor(x) for finite x; exact (falls back to std::floor beyond ±2^52, and for NaN/inf).
[[nodiscard]] inline double fast_floor(double x) noexcept {
  if (!(std::fabs(x) < 4503599627370496.0)) return std::floor(x);
  const double t = static_cast<double>(static_cast<std::int64_t>(x));
  return t > x ? t - 1.0 : t;
}

/// Nearest integer, halves rounded up (floor(x + 0.5)); enough for branch selection.
[[nodiscard]] inline double fast_round(double x) noexcept {
  return fast_floor(x + 0.5);
}

}  // namespace agw::calib
