// gateway/commands/calibration_engine.hpp — what the command state machine needs from the
// calibration math: collect samples for a session, take reference points, and fit. The real
// implementation (calib_engine.hpp) wraps agw_calib; tests use a fake.
//
// Threads (the machine guarantees the sequencing):
//  - control thread: begin(), stop(), add_point(); never while fit() runs.
//  - sampling thread: feed() — noexcept, no allocation, no lock, no I/O (preallocated buffer);
//    it ignores samples unless a collection is running.
//  - any thread: progress() (atomics).
//  - worker thread: fit(), only after stop() returned; may allocate and take milliseconds.
#pragma once

#include <array>
#include <cstdint>
#include <expected>
#include <string_view>

#include "calib/types.hpp"
#include "gateway/commands/command_types.hpp"

namespace agw::gateway::commands {

struct CollectionPlan {
  Method method = Method::kEllipse;
  unsigned revolutions = 1;                            ///< 1..100 (ignored for kMultipoint)
  std::uint16_t harmonic_mask = kDefaultHarmonicMask;  ///< never 0 (0 is mapped to 1..8 before)
  friend bool operator==(const CollectionPlan&, const CollectionPlan&) = default;
};

struct CollectionProgress {
  double revolutions = 0.0;  ///< covered so far
  std::uint8_t percent = 0;  ///< of the plan, 0..100
  std::uint16_t points = 0;  ///< reference points so far (kMultipoint)
  bool complete = false;     ///< revolutions covered (never for kMultipoint): fit now
  friend bool operator==(const CollectionProgress&, const CollectionProgress&) = default;
};

/// The sampling thread's view of the current position, as published after each sample.
struct SampleObservation {
  double angle_deg = 0.0;     ///< user angle (AngleOutput::angle_deg)
  double measured_deg = 0.0;  ///< θm, electrically corrected field angle (AngleProcessor)
  bool valid = false;         ///< false: sensor stale or faulty, no position to use
  std::uint64_t calibration_sequence = 0;  ///< calibration this was computed with
  friend bool operator==(const SampleObservation&, const SampleObservation&) = default;
};

enum class PointError : std::uint8_t {
  kTableFull,  ///< no room for another point
  kDuplicate,  ///< a point at (nearly) the same measured angle exists
};

enum class FitFailure : std::uint8_t {
  kInsufficientData,  ///< NACK_FIT_INSUFFICIENT_DATA
  kFitFailed,         ///< NACK_FIT_FAILED
  kPointSpacing,      ///< NACK_POINT_SPACING
};

/// CALIBRATION_RESULT figures (one frame per present figure).
struct FitFigures {
  std::array<float, kResultIndexCount> values{};
  std::uint32_t present = 0;  ///< bit i: values[i] is set
  static_assert(kResultIndexCount <= 32, "present is a 32-bit mask");
  void set(ResultIndex i, double v) noexcept {
    values[static_cast<unsigned>(i)] = static_cast<float>(v);
    present |= std::uint32_t{1} << static_cast<unsigned>(i);
  }
  [[nodiscard]] bool has(ResultIndex i) const noexcept {
    return (present >> static_cast<unsigned>(i)) & 1u;
  }
  [[nodiscard]] float value(ResultIndex i) const noexcept {
    return values[static_cast<unsigned>(i)];
  }
  friend bool operator==(const FitFigures&, const FitFigures&) = default;
};

struct FitOutcome {
  calib::Calibration calibration{};  ///< complete, calibrated = true, to be put in effect
  FitFigures figures{};              ///< QUALITY among them (the machine adds GOOD if absent)
};

/// A fit that stored nothing: the NACK it maps to, why, and what is known about the run.
struct FitRefusal {
  FitFailure failure = FitFailure::kFitFailed;
  std::uint8_t reason = 0;     ///< REFUSAL_REASON: the calib::FitError value; 0 = none given
  std::string_view text = {};  ///< the reason in words, for the log (static storage)
  FitFigures figures{};        ///< besides METHOD, QUALITY, REFUSAL_REASON (the machine's)
  friend bool operator==(const FitRefusal&, const FitRefusal&) = default;
};

class CalibrationEngine {
 public:
  virtual ~CalibrationEngine() = default;

  /// Starts a collection (forgets any earlier one). `in_effect` is the calibration used until
  /// the fit: the fit keeps what it does not estimate (zero, direction, and for kMultipoint the
  /// electrical part) from it.
  virtual void begin(const CollectionPlan& plan, const calib::Calibration& in_effect) noexcept = 0;
  /// Stops accepting samples; when it returns, feed() no longer touches the buffer. Idempotent.
  virtual void stop() noexcept = 0;
  /// kMultipoint: the position `at` has the true user angle `reference_deg` ([0, 360)).
  virtual std::expected<void, PointError> add_point(double reference_deg,
                                                    const SampleObservation& at) noexcept = 0;
  [[nodiscard]] virtual CollectionProgress progress() const noexcept = 0;
  virtual void feed(const calib::Sample& sample) noexcept = 0;
  [[nodiscard]] virtual std::expected<FitOutcome, FitRefusal> fit() = 0;
};

}  // namespace agw::gateway::commands
