// gateway/source/sim/sim_source.hpp — the `sim` source: the calib sensor model
// (calib::sim::Simulator) paced in real time. Sample n of the scenario (t_s = n / rate, sleep
// windows skipped) is due at epoch + t_s, where the epoch is the now_ns of the first read();
// faults and sleep windows happen on the scenario's schedule.
//
// Contract (in addition to SampleSource's):
//  - start() builds the simulator (the scenario is validated; the error names the field).
//  - read(out, now_ns) delivers every sample due at now_ns, oldest first, at most out.size();
//    call again while it fills `out`. No allocation, no I/O.
//  - Falling behind by more than max_lag (a stalled process) shifts the epoch: simulated time
//    pauses instead of replaying a burst; the samples skipped are counted in overruns.
//  - sample_time_ns(s) = epoch + s.t_s (CLOCK_MONOTONIC): when the sample became due.
//  - last_truth() is the simulator's ground truth of the last sample delivered (tests, demo).
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "calib/sim/scenario.hpp"
#include "calib/sim/simulator.hpp"
#include "gateway/source/sample_source.hpp"

namespace agw::gateway::source::sim {

struct SimSourceOptions {
  /// Lag beyond which the epoch is shifted (simulated time pauses).
  std::chrono::nanoseconds max_lag{std::chrono::milliseconds(200)};
};

class SimSource final : public source::SampleSource {
 public:
  explicit SimSource(calib::sim::Scenario scenario, SimSourceOptions options = {});

  [[nodiscard]] std::string_view name() const noexcept override { return name_; }
  std::expected<void, SourceError> start() override;
  void stop() noexcept override;
  std::expected<std::size_t, std::error_code> read(std::span<calib::Sample> out,
                                                   std::int64_t now_ns) noexcept override;
  [[nodiscard]] source::SourceCounters counters() const noexcept override { return counters_; }
  [[nodiscard]] std::int64_t sample_time_ns(const calib::Sample& s) const noexcept override;

  [[nodiscard]] const calib::sim::Truth& last_truth() const noexcept { return last_truth_; }
  [[nodiscard]] const calib::sim::Scenario& scenario() const noexcept { return scenario_; }
  /// Total simulated time skipped because the process fell behind (max_lag).
  [[nodiscard]] std::int64_t skipped_ns() const noexcept { return skipped_ns_; }

 private:
  calib::sim::Scenario scenario_;
  SimSourceOptions options_;
  std::string name_;
  std::optional<calib::sim::Simulator> sim_;
  bool have_epoch_ = false;
  std::int64_t epoch_ns_ = 0;
  std::int64_t skipped_ns_ = 0;
  bool have_pending_ = false;
  calib::Sample pending_{};
  calib::sim::Truth pending_truth_{};
  calib::sim::Truth last_truth_{};
  source::SourceCounters counters_{};
};

}  // namespace agw::gateway::source::sim
