// gateway/source/hw/pin_mapping.hpp — from the TMAG6180/6181 pins to calib::Sample's convention.
//
// The device (datasheet pseudo-code): θ_TI = 90° − atan2(SIN, COS)/2 (mod 180°), extended to
// 360° with Q1Q0 (00: 0–90°, 10: 90–180°, 11: 180–270°, 01: 270–360°). Solving for the pins:
//   SIN = SIN_P − SIN_N = A·sin 2θ_TI,   COS = COS_P − COS_N = −A·cos 2θ_TI,
//   Q0 = [sin θ_TI < 0],  Q1 = [cos θ_TI < 0],  counter +1 per quadrant, clockwise.
// The project (calib/types.hpp): sin_diff = A·sin 2θ, cos_diff = A·cos 2θ, q0 = [sin θ < 0],
// q1 = [cos θ < 0], quadrant_count +1 per quadrant towards increasing θ, θ counter-clockwise.
//
// Two orientations keep all of this consistent (only the user's zero and direction, which the
// gateway config applies later, are left):
//   kTiMeasured  θ = θ_TI:   sin_diff = SIN,  cos_diff = −COS, q0 = Q0,  q1 = Q1, count = +c
//   kMirrored    θ = −θ_TI:  sin_diff = −SIN, cos_diff = −COS, q0 = !Q0, q1 = Q1, count = −c
// where c is the TURNS count with counter_direction applied (+1: the counter increments as θ_TI
// increases, as the datasheet's "clockwise" for both implies). A sign is applied by swapping P
// and N, so each field still carries one real pin voltage (the pipeline's saturation and
// diagnostic-band checks look at single pins).
//
// kMirrored is the default: if θ_TI grows clockwise (like the counter), θ = −θ_TI grows
// counter-clockwise as the project's θ must. Which one is right for a given mounting is a bench
// check (DESIGN.md), and Calibration::direction can flip the user's angle either way.
#pragma once

#include <cstdint>

#include "calib/types.hpp"

namespace agw::gateway::source::hw {

enum class Orientation : std::uint8_t { kTiMeasured, kMirrored };

/// The pins as the device drives them (voltages; Hall bits at the sensor's pins, i.e. after any
/// board inverter has been undone by the GPIO request's active_low).
struct TiPins {
  double sin_p = 0.0, sin_n = 0.0, cos_p = 0.0, cos_n = 0.0;
  bool q0 = false, q1 = false;
  bool has_count = false;
  std::int32_t count = 0;  ///< TI's counter value, 11-bit signed
};

/// The mapping as data: which pin feeds which Sample field.
struct PinMapping {
  bool swap_sin = false;   ///< sin_p ← SIN_N, sin_n ← SIN_P
  bool swap_cos = true;    ///< cos_p ← COS_N, cos_n ← COS_P
  bool invert_q0 = false;  ///< q0 ← !Q0
  bool invert_q1 = false;  ///< q1 ← !Q1
  std::int8_t count_sign = +1;

  [[nodiscard]] static PinMapping make(Orientation o, int counter_direction) noexcept;

  /// Maps one reading; `out.t_s` is left alone.
  void apply(const TiPins& pins, calib::Sample& out) const noexcept;

  friend constexpr bool operator==(const PinMapping&, const PinMapping&) = default;
};

/// Wraps to the 11-bit two's-complement range [−1024, 1023].
[[nodiscard]] constexpr std::int32_t wrap_count11(std::int64_t v) noexcept {
  const std::int64_t m = calib::kQuadrantCountModulus;
  std::int64_t r = ((v % m) + m) % m;
  if (r >= m / 2) r -= m;
  return static_cast<std::int32_t>(r);
}

}  // namespace agw::gateway::source::hw
