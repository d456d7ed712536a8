// calib/sim/simulator.hpp — the TIMSS-like forward model of a TMAG6180-Q1 / TMAG6181-Q1 with an
// off-axis magnet: shaft angle → field angle → AMR bridges behind the AGC → four single-ended
// outputs with offsets, mismatch, phase error, 3rd harmonic, drift, noise, ADC → Hall latches
// with hysteresis and misalignment → quadrant counter, with faults and sleep windows on a
// schedule. Samples follow the project conventions of calib/types.hpp.
//
// Contract:
//  - Deterministic: the same Scenario (incl. seed) gives bit-identical samples, on any
//    standard library (own RNG, random.hpp).
//  - next() does no allocation, no I/O, no locking; it is safe at 20 kHz in real time.
//  - Sample n is at t = n / sample_rate_hz, skipping the times inside sleep windows.
//  - After the motion plan ends the shaft holds (or the plan repeats, MotionPlan::repeat);
//    next() never stops producing samples, finished() says when one pass is over.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <vector>

#include "calib/sim/motion.hpp"
#include "calib/sim/random.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/types.hpp"

namespace agw::calib::sim {

/// Output levels, as fractions of vcc (DESIGN.md "Output bands"). The datasheet puts the
/// normal outputs at Vcm ± Vout/2 with Vcm 48–52 %, Vout 57–67.5 % (peak-to-peak) and ±56 mV
/// offset, i.e. inside 12–88 %; faults drive the outputs into a diagnostic band outside the
/// normal range. This model uses:
inline constexpr double kNormalRangeLow = 0.10;   ///< normal outputs stay in [10 %, 90 %]
inline constexpr double kNormalRangeHigh = 0.90;  ///<
inline constexpr double kRailMargin = 0.02;       ///< below 2 % or above 98 %: at a rail
/// Diagnostic band: [2 %, 10 %) and (90 %, 98 %]; the simulated fault mode drives 5 % / 95 %.
inline constexpr double kDiagnosticLevelLow = 0.05;
inline constexpr double kDiagnosticLevelHigh = 0.95;

/// What really happened at one sample (the simulator's ground truth).
struct Truth {
  double t_s = 0.0;
  double shaft_deg = 0.0;           ///< continuous, multi-turn
  double shaft_velocity_dps = 0.0;  ///<
  double field_deg = 0.0;           ///< field angle θ at the sensor, continuous, multi-turn
  std::uint32_t faults = 0;         ///< bit (1 << FaultKind) for each active fault
  /// Two-quadrant jumps the counter has seen so far (direction unknown, not counted).
  std::uint32_t counter_ambiguous_steps = 0;
  std::uint64_t index = 0;  ///< t_s = index / sample_rate_hz (sleep windows skip numbers)
};

class Simulator {
 public:
  /// Validates the scenario (validate()) and builds the simulator.
  [[nodiscard]] static std::expected<Simulator, ScenarioError> create(Scenario scenario);

  /// Produces the next sample and its truth. No allocation.
  void next(calib::Sample& sample, Truth& truth) noexcept;
  /// Same, without the truth.
  calib::Sample next() noexcept;

  /// Back to t = 0 with the same seed: the same samples again.
  void reset() noexcept;

  /// True once the next sample lies after the end of one pass of the motion plan.
  [[nodiscard]] bool finished() const noexcept;
  /// Number of samples in one pass (sample times in [0, duration), sleep windows excluded).
  [[nodiscard]] std::size_t sample_count() const noexcept { return sample_count_; }
  [[nodiscard]] double duration_s() const noexcept { return motion_.duration_s(); }

  [[nodiscard]] const Scenario& scenario() const noexcept { return scenario_; }
  [[nodiscard]] const MotionProfile& motion() const noexcept { return motion_; }

 private:
  explicit Simulator(Scenario scenario);

  struct HallState {
    bool q0 = false, q1 = false;
  };
  /// Field angle (continuous) of the shaft state.
  [[nodiscard]] double field_at(double shaft_deg) const noexcept;
  /// One evaluation of the Hall latches (+ counter) at field angle θ and time t.
  void hall_step(double field_deg, double t_s) noexcept;
  /// The sleep schedule of window w: counter sampling at its own instants.
  void run_sleep(const SleepWindow& w) noexcept;
  void faults_at(double t_s) noexcept;

  Scenario scenario_;
  MotionProfile motion_;
  std::size_t sample_count_ = 0;

  // Derived constants.
  double amp_sin_ = 0.0, amp_cos_ = 0.0;
  double beta_rad_ = 0.0;
  double sin_hyst_ = 0.0;  ///< sin(hysteresis/2)

  // Running state (reset() restores it).
  RandomStream noise_;
  std::uint64_t n_ = 0;        ///< number of the next sample (t = n / rate)
  std::uint64_t emitted_ = 0;  ///< samples produced since reset()
  std::size_t next_sleep_ = 0;
  bool have_last_ = false;
  double last_hall_t_ = 0.0;
  double last_hall_field_ = 0.0;
  HallState latch_{};  ///< internal latch states (before latch faults)
  HallState out_{};    ///< latch outputs after faults
  bool counter_valid_ = false;
  int quadrant_ = 0;
  std::int32_t counter_ = 0;
  std::uint32_t ambiguous_ = 0;
  calib::Sample last_{};  ///< previous sample (stuck-signal fault)

  // Fault effects at the current time (faults_at()). Copies of the actions, so that a copied
  // Simulator never refers into another one's scenario.
  struct ActiveFaults {
    std::uint32_t mask = 0;
    double amplitude_scale = 1.0;
    double offset_sin_v = 0.0, offset_cos_v = 0.0;
    std::optional<HallFault> hall;
    std::optional<StuckSignal> stuck;
    std::optional<DiagnosticBandFault> band;
    std::optional<Saturation> saturation;
  } active_{};
};

/// All samples of one pass (sample_count()), with their truth when `truth` is given.
/// Allocates; for tests, tools and benches, not for the real-time path.
[[nodiscard]] std::expected<std::vector<calib::Sample>, ScenarioError> simulate(
    const Scenario& scenario, std::vector<Truth>* truth = nullptr);

// ---------------------------------------------------------------------------------------------
// Model truth, for checking estimators against what was simulated.

/// Continuous field angle θ (degrees) at shaft angle φ (MagnetParams formula).
[[nodiscard]] double field_angle_deg(const MagnetParams& magnet, double shaft_deg) noexcept;

/// The electrical parameters in the calib::ElectricalParams convention (offsets at t = 0).
[[nodiscard]] calib::ElectricalParams electrical_truth(const BridgeParams& bridge) noexcept;

/// The mechanical angle error a perfect electrical calibration leaves, as a function of the
/// measured angle θm: error(θm) = θm − shaft = constant_deg + harmonics (calib convention),
/// for the given orders (Fourier projection, noise-free model incl. the 3rd harmonic).
struct MechanicalErrorTruth {
  double constant_deg = 0.0;  ///< mean error (a zero offset)
  calib::HarmonicCorrection harmonics{};
  double residual_peak_deg = 0.0;  ///< peak error left by the orders not listed
};
[[nodiscard]] MechanicalErrorTruth mechanical_error_truth(const SensorParams& sensor,
                                                          std::span<const std::uint8_t> orders);

}  // namespace agw::calib::sim
