// calib/types.hpp — the value types every part of the product shares: one sensor sample, the
// calibration parameters, and the per-sample result. Plain data, fixed size, no allocation, so
// they can be copied across threads and stored as they are.
//
// Conventions (a contract; README "Conventions"):
//   θ is the magnetic field angle at the sensor in degrees, counter-clockwise positive.
//   sin_diff = sin_p − sin_n = A·sin 2θ,  cos_diff = cos_p − cos_n = A·cos 2θ  (A ≈ 0.6·Vcc).
//   q0 = 1 where sin θ < 0, q1 = 1 where cos θ < 0 (Gray code: 0–90° → Q1Q0 = 00, 90–180° → 10,
//   180–270° → 11, 270–360° → 01).
//   quadrant_count (TMAG6181) changes by +1 for each quadrant boundary crossed towards
//   increasing θ; it is an 11-bit two's-complement counter, range [−1024, 1023], that wraps.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace agw::calib {

/// One reading of the sensor in the project convention.
struct Sample {
  double t_s = 0.0;  ///< sample time in seconds; strictly increasing within a stream
  double sin_p = 0.0, sin_n = 0.0, cos_p = 0.0, cos_n = 0.0;  ///< the four outputs, volts
  bool q0 = false;                                            ///< Hall latch: 1 where sin θ < 0
  bool q1 = false;                                            ///< Hall latch: 1 where cos θ < 0
  bool has_quadrant_count = false;  ///< true for a TMAG6181 (counter below is valid)
  std::int32_t quadrant_count = 0;  ///< 11-bit wrapping counter, see file comment

  [[nodiscard]] constexpr double sin_diff() const noexcept { return sin_p - sin_n; }
  [[nodiscard]] constexpr double cos_diff() const noexcept { return cos_p - cos_n; }
};

/// Range of the TMAG6181 quadrant counter (11 bit, two's complement).
inline constexpr std::int32_t kQuadrantCountModulus = 2048;

/// Electrical model of the two differential channels:
///   sin_diff = offset_sin + amplitude_sin·sin(φ + beta),  cos_diff = offset_cos +
///   amplitude_cos·cos φ
/// with φ = 2θ the electrical angle. Volts and radians.
struct ElectricalParams {
  double offset_sin = 0.0;
  double offset_cos = 0.0;
  double amplitude_sin = 1.98;  ///< 0.6·Vcc at Vcc = 3.3 V
  double amplitude_cos = 1.98;
  double beta_rad = 0.0;  ///< orthogonality (phase) error of the sine channel

  friend constexpr bool operator==(const ElectricalParams&, const ElectricalParams&) = default;
};

inline constexpr std::size_t kMaxHarmonics = 16;

/// Harmonic model of the mechanical angle error as a function of the (electrically corrected)
/// 360° angle θm, in degrees:  error(θm) = Σ_i cos_coef[i]·cos(order[i]·θm) +
/// sin_coef[i]·sin(order[i]·θm). The corrected angle is θm − error(θm).
struct HarmonicCorrection {
  std::uint8_t count = 0;  ///< number of used entries
  std::array<std::uint8_t, kMaxHarmonics> order{};
  std::array<double, kMaxHarmonics> cos_coef{};
  std::array<double, kMaxHarmonics> sin_coef{};

  friend constexpr bool operator==(const HarmonicCorrection&, const HarmonicCorrection&) = default;
};

inline constexpr std::size_t kMaxTablePoints = 360;

/// Multipoint (look-up table) correction: at measured angle measured_deg[i] (ascending, in
/// [0, 360)) the error is error_deg[i] = measured − reference. Between points the error is
/// interpolated linearly, wrapping around 360°. Spacing above 30° is refused when built.
struct MultipointTable {
  std::uint16_t count = 0;
  std::array<double, kMaxTablePoints> measured_deg{};
  std::array<double, kMaxTablePoints> error_deg{};

  friend constexpr bool operator==(const MultipointTable&, const MultipointTable&) = default;
};

enum class MechanicalCorrection : std::uint8_t { kNone = 0, kHarmonic = 1, kTable = 2 };

/// Everything that maps raw samples to the user's angle. Persisted by the gateway.
struct Calibration {
  bool calibrated = false;  ///< false: defaults in use (NOT_CALIBRATED)
  ElectricalParams electrical{};
  MechanicalCorrection mechanical = MechanicalCorrection::kNone;
  HarmonicCorrection harmonics{};
  MultipointTable table{};
  /// User angle = wrap360(direction·θcorrected − zero_offset_deg).
  double zero_offset_deg = 0.0;
  std::int8_t direction = +1;  ///< +1 or −1

  friend constexpr bool operator==(const Calibration&, const Calibration&) = default;
};

/// Health flags of one processed sample (bit mask). The numeric values are a contract: they
/// appear in ANGLES.csv `flags` and map 1:1 onto Diagnostics signals.
namespace health {
inline constexpr std::uint32_t kRadiusOutOfRange = 1u << 0;  ///< radius outside limits
inline constexpr std::uint32_t kOffsetDrift = 1u << 1;       ///< online offset vs calibrated
inline constexpr std::uint32_t kHallMismatch = 1u << 2;      ///< Hall quadrant vs AMR disagree
inline constexpr std::uint32_t kSaturated = 1u << 3;         ///< an output at a rail
inline constexpr std::uint32_t kDiagnosticBand = 1u << 4;    ///< outputs in the fault band
inline constexpr std::uint32_t kSignalStuck = 1u << 5;       ///< outputs frozen
inline constexpr std::uint32_t kNotCalibrated = 1u << 6;     ///< default calibration in use
}  // namespace health

/// Result of processing one sample.
struct AngleOutput {
  double t_s = 0.0;
  double angle_deg = 0.0;     ///< user angle in [0, 360)
  double position_deg = 0.0;  ///< continuous multi-turn position (user direction and zero)
  std::int32_t turns = 0;     ///< floor(position / 360)
  double velocity_dps = 0.0;  ///< tracking-filter velocity, deg/s
  double radius = 0.0;        ///< measured amplitude radius relative to calibrated (1 = nominal)
  double offset_drift_sin_v = 0.0;  ///< online offset estimate − calibrated offset, volts
  double offset_drift_cos_v = 0.0;
  std::uint32_t flags = 0;  ///< health:: bits
  bool valid = false;       ///< false when the angle cannot be trusted (fault band, stuck…)
};

}  // namespace agw::calib
