// gateway/pipeline/calib_engine.hpp — the CalibrationEngine of the daemon, on agw_calib: it
// collects samples for a session, takes reference points, and fits with calib::calibrate (the
// same path as `angle-calib fit`) or the multipoint table builder.
//
// Contract (CalibrationEngine's, plus):
//  - The sample buffer (max_samples) is allocated once, at construction, and not touched
//    before it is used (no page is faulted in, or freed at exit, for capacity never used);
//    feed() copies into it and does no allocation, lock or I/O. A sample is kept when the
//    electrical angle (from the calibration in effect at begin()) moved at least min_step_deg since
//    the last kept one, so a shaft at rest does not fill the buffer and slow turns are not
//    over-sampled. When the buffer is full, later samples are not kept (progress still counts).
//  - Revolutions = net mechanical rotation (electrical travel / 720°) since begin(): noise at
//    rest does not add up; reversing motion unwinds. complete = revolutions ≥ the plan's.
//  - stop() waits until a feed() running on another thread has left the buffer.
//  - fit(): ELLIPSE → electrical parameters, mechanical correction none (an old correction
//    belongs to the old electrical parameters); HARMONIC_CONSTANT_SPEED → electrical +
//    harmonics of the plan's orders (constant-speed reference); both keep zero and direction.
//    MULTIPOINT → the electrical part in effect + a table through the points; the points give
//    the zero (the current position reads its reference angle). Failures map onto FitFailure
//    (calib::is_insufficient_data → kInsufficientData, point spacing → kPointSpacing).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "calib/electrical.hpp"
#include "calib/multipoint_table.hpp"
#include "calib/types.hpp"
#include "gateway/commands/calibration_engine.hpp"

namespace agw::gateway {

struct CalibEngineConfig {
  std::size_t max_samples = 200'000;  ///< 64 bytes each: 12.8 MB
  double min_step_deg = 0.5;          ///< electrical angle between two kept samples
};

class CalibEngine final : public CalibrationEngine {
 public:
  explicit CalibEngine(const CalibEngineConfig& config = {});

  void begin(const CollectionPlan& plan, const calib::Calibration& in_effect) noexcept override;
  void stop() noexcept override;
  std::expected<void, PointError> add_point(double reference_deg,
                                            const SampleObservation& at) noexcept override;
  [[nodiscard]] CollectionProgress progress() const noexcept override;
  void feed(const calib::Sample& sample) noexcept override;
  [[nodiscard]] std::expected<FitOutcome, FitFailure> fit() override;

  [[nodiscard]] std::size_t kept_samples() const noexcept { return count_; }
  [[nodiscard]] std::uint64_t dropped_samples() const noexcept { return dropped_; }

 private:
  [[nodiscard]] const calib::Sample* samples() const noexcept;

  CalibEngineConfig config_;
  /// Raw storage for `capacity_` samples; slots [0, count_) hold samples (placement new).
  std::unique_ptr<std::byte[]> storage_;
  std::size_t capacity_ = 0;

  // set by begin() (control thread) before accepting_ is released
  CollectionPlan plan_{};
  calib::Calibration in_effect_{};
  calib::ElectricalCorrection correction_{};
  std::array<calib::ReferencePoint, calib::kMaxTablePoints> points_{};
  std::size_t point_count_ = 0;

  // sampling thread
  std::size_t count_ = 0;
  std::uint64_t dropped_ = 0;
  bool have_last_ = false;
  double last_phi_deg_ = 0.0;
  double kept_phi_deg_ = 0.0;
  double travel_deg_ = 0.0;  ///< electrical, signed

  std::atomic<bool> accepting_{false};
  std::atomic<bool> in_feed_{false};
  std::atomic<double> revolutions_{0.0};
  std::atomic<std::uint16_t> points_published_{0};
};

}  // namespace agw::gateway
