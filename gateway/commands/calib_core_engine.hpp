// gateway/commands/calib_core_engine.hpp — CalibrationEngine on agw_calib: collects samples on
// the sampling thread into a preallocated buffer (bounded memory at any speed: when full, every
// other sample is dropped, keeping a uniform time grid), counts the revolutions covered, and fits
// on the worker with calib::calibrate (ELLIPSE: electrical only; HARMONIC_CONSTANT_SPEED: ellipse
// + harmonics against the drive's modelled motion, the self-calibration, with its motion figures
// and verdict) or calib::MultipointTableBuilder (MULTIPOINT: ADD_POINT points, electrical part
// kept). A refusal maps to its NACK and reason by refusal_of().
//
// Sampling-thread cost per sample: one electrical correction, one atan2, the 360° tracker, a
// store; no allocation, no lock (an atomic in/out counter pairs with stop(), see the .cpp).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "calib/calibrate.hpp"
#include "calib/electrical.hpp"
#include "calib/field_angle_tracker.hpp"
#include "calib/multipoint_table.hpp"
#include "gateway/commands/calibration_engine.hpp"

namespace agw::gateway::commands {

/// ADD_POINT refuses a point closer than this (measured angle) to an earlier one.
inline constexpr double kMinPointSeparationDeg = 0.5;
/// At most this many ADD_POINT points (CollectedPoints is 8 bits on the wire).
inline constexpr std::size_t kMaxSessionPoints = 255;
/// MULTIPOINT progress: this many points (30° spacing) count as 100 %.
inline constexpr std::size_t kFullTablePoints = 12;
/// HARMONIC_CONSTANT_SPEED collects this many revolutions (7.2°) beyond the requested ones:
/// the fit counts the travel with its new electrical correction, the collection with the one
/// in effect (they differ by ≈ 1° on an uncalibrated sensor), and it refuses below the minimum.
inline constexpr double kSelfCalibrationRevolutionMargin = 0.02;

/// A calib refusal as the gateway reports it: NACK_POINT_SPACING for kPointSpacing,
/// NACK_FIT_INSUFFICIENT_DATA for calib::is_insufficient_data(), NACK_FIT_FAILED otherwise;
/// reason = the FitError value (REFUSAL_REASON), text = calib::to_string(e). No figures.
[[nodiscard]] FitRefusal refusal_of(calib::FitError e) noexcept;

struct CalibCoreEngineConfig {
  std::size_t capacity = 50000;  ///< samples kept for a fit (about 3 MB each buffer)
};

class CalibCoreEngine final : public CalibrationEngine {
 public:
  explicit CalibCoreEngine(const CalibCoreEngineConfig& config = {});

  void begin(const CollectionPlan& plan, const calib::Calibration& in_effect) noexcept override;
  void stop() noexcept override;
  std::expected<void, PointError> add_point(double reference_deg,
                                            const SampleObservation& at) noexcept override;
  [[nodiscard]] CollectionProgress progress() const noexcept override;
  void feed(const calib::Sample& sample) noexcept override;
  [[nodiscard]] std::expected<FitOutcome, FitRefusal> fit() override;

  /// Samples kept and the decimation in force (tests).
  [[nodiscard]] std::size_t kept() const noexcept { return kept_; }  ///< slots in use
  [[nodiscard]] std::uint64_t stride() const noexcept { return stride_; }

 private:
  struct Entry {
    std::uint64_t index = 0;  ///< sample number in the collection (time order)
    calib::Sample sample{};
  };
  void store(const calib::Sample& s) noexcept;
  /// Figures of a refused self-calibration (worker).
  void explain_refusal(const calib::CalibrationRequest& request, calib::FitError error,
                       double direction, FitFigures& figures) const;

  CalibCoreEngineConfig config_;
  // written by begin() (control, while not accepting), read by feed()
  CollectionPlan plan_{};
  double target_revolutions_ = 0.0;  ///< collection complete at this many
  calib::Calibration in_effect_{};
  calib::ElectricalCorrection correction_{};
  // sampling thread only (while accepting)
  std::vector<Entry> entries_;
  std::size_t kept_ = 0;
  std::uint64_t seen_ = 0;
  std::uint64_t stride_ = 1;
  std::size_t cursor_ = 0;
  calib::FieldAngleTracker tracker_{};
  bool has_span_ = false;
  double min_deg_ = 0.0, max_deg_ = 0.0;
  // control thread only
  std::array<calib::ReferencePoint, kMaxSessionPoints> points_{};
  std::size_t point_count_ = 0;
  // worker
  std::vector<calib::Sample> ordered_;
  // shared
  std::atomic<bool> accepting_{false};
  std::atomic<int> in_feed_{0};
  std::atomic<double> revolutions_{0.0};
  std::atomic<std::uint8_t> percent_{0};
  std::atomic<bool> complete_{false};
  std::atomic<std::uint16_t> points_published_{0};
};

}  // namespace agw::gateway::commands
