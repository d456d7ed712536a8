// gateway/source/hw/gpio_inputs.hpp — the sensor's GPIO inputs in sample time: the Q0/Q1 latch
// lines (edge events, or levels read once per read()) and the edges of every input line (Q0,
// Q1 and TURNS) merged by time (edge_timeline.hpp), so that a sample taken at t sees the latch
// states and the TURNS decoder as they were at t.
//
// Contract:
//  - open() requests the lines and reads their initial states (start-up: may allocate);
//    reset() sizes the edge buffers (start-up). drain(), apply_until(), read_levels() do not
//    allocate.
//  - drain() takes every queued edge from the kernel: into the timeline, or applied at once when
//    there are no samples to merge with (the ADC is lost), when TURNS is watching its carrier
//    (TurnsChannel::watching_carrier()), or when the edge is older than the last sample
//    (a late edge), or when the timeline is full (its oldest edge).
//  - Applying a TURNS edge hands it to TurnsChannel::on_edge(); a Q edge in the direction the
//    line already has means an edge was lost.
//  - Counts edges, lost, late and early-applied edges and GPIO errors (add_counters()), and
//    latches hw_flag::kEdgesLost, kLateEdge, kGpioError (take_flags()).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "gateway/source/hw/edge_timeline.hpp"
#include "gateway/source/hw/gpio_lines.hpp"
#include "gateway/source/hw/hw_config.hpp"
#include "gateway/source/hw/hw_status.hpp"
#include "gateway/source/hw/loop_fds.hpp"
#include "gateway/source/hw/turns_channel.hpp"

namespace agw::gateway::source::hw {

class GpioInputs {
 public:
  explicit GpioInputs(std::size_t edge_queue_capacity) : timeline_(edge_queue_capacity) {}

  /// Empty edge buffers for a start (allocates).
  void reset(std::size_t edge_queue_capacity);
  /// Requests Q0/Q1 as cfg.latch_mode says, and reads their states.
  std::expected<void, SourceError> open(GpioChip& chip, const HwSourceConfig& cfg);
  void close() noexcept;
  /// Adds the edge lines' descriptors to `poll`.
  void watch(PollSet& poll) const noexcept;

  /// Takes the queued edges of Q0, Q1 and `turns`' line (see the contract). `last_t_ns`: time
  /// of the last sample delivered (none: has_last false); `adc_lost`: no samples to come.
  void drain(TurnsChannel& turns, bool adc_lost, bool has_last, std::int64_t last_t_ns) noexcept;
  /// Applies the merged edges up to t_ns, oldest first.
  void apply_until(std::int64_t t_ns, TurnsChannel& turns) noexcept {
    timeline_.pop_until(t_ns, [&](const TimedEdge& e) { apply(e, turns); });
  }
  /// Applies every merged edge (samples that will never come).
  void apply_all(TurnsChannel& turns) noexcept {
    apply_until(std::numeric_limits<std::int64_t>::max(), turns);
  }
  /// Level mode: reads Q0/Q1 now.
  void read_levels() noexcept;

  [[nodiscard]] bool q0() const noexcept { return state_[0]; }
  [[nodiscard]] bool q1() const noexcept { return state_[1]; }

  void add_counters(HwCounters& c) const noexcept;
  std::uint32_t take_flags() noexcept;

 private:
  void apply(const TimedEdge& e, TurnsChannel& turns) noexcept;
  void gpio_error() noexcept;

  std::array<std::unique_ptr<EdgeEventSource>, 2> edges_;
  std::array<std::unique_ptr<LineReader>, 2> levels_;
  std::array<bool, 2> state_{};
  std::vector<LineEdge> scratch_;
  EdgeTimeline timeline_;
  HwCounters counters_{};  ///< edges, edges_lost, late_edges, edge_queue_overflows, gpio_errors
  std::uint32_t flags_ = 0;
};

}  // namespace agw::gateway::source::hw
