// gateway/pipeline/frame_timing.hpp — the gateway's timing record, for the end-to-end tests and
// the latency benchmark: one record per AngleData frame with its sequence number, alive
// counter and send result, the sample it carries (its t_s on the source's own time base, e.g.
// the simulator's, and its CLOCK_MONOTONIC time), and where the frame's time went:
//
//   deadline ──(catch-up)── tick due ──(host: scheduling)── wake ──(gateway)── send
//
//  - deadline: the frame's slot on its fixed grid (first tick + k·period);
//  - tick due: the deadline of the sample-timer expiration whose tick sent it (equal to the
//    deadline unless the tick came late, see Pipeline::tick and `skipped`);
//  - wake: when the process woke for that tick;
//  - send: just before send().
//
// All CLOCK_MONOTONIC. Wake and send times come from now_ns(): the cycle counter
// (cycle_clock.hpp) mapped by the calibration points the daemon adds once a second — no system
// call per frame —, or clock_gettime until two points exist or where the counter is not
// invariant (counted in clock_reads()). send_real_ns is send_mono_ns on CLOCK_REALTIME through
// the offset the daemon measures at start and once a second (set_realtime_offset), comparable
// with a receiving socket's SO_TIMESTAMP. Any other time t of a record maps the same way:
//   t_real = t_mono + (send_real_ns − send_mono_ns).
// The ring is allocated at start-up (its pages are touched only as records arrive) and written
// to a CSV file at exit: record() and now_ns() do no allocation, no I/O and (calibrated) no
// system call.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <memory>
#include <new>
#include <string>
#include <system_error>

#include "gateway/pipeline/cycle_clock.hpp"

#include "common/text_file.hpp"

namespace agw::gateway::pipeline {

struct FrameTiming {
  std::uint64_t sequence = 0;         ///< AngleData frames built since start (0-based)
  std::uint8_t alive = 0;             ///< AliveCounter of the frame
  std::uint8_t result = 0;            ///< can::SendResult of the send (0 = sent)
  std::uint32_t skipped = 0;          ///< deadlines before this one the late tick skipped
  std::int64_t sample_mono_ns = 0;    ///< 0 when the frame carried no sample (stale)
  double sample_t_s = 0.0;            ///< Sample::t_s of that sample (source time base)
  std::int64_t deadline_mono_ns = 0;  ///< the frame's slot on its grid
  std::int64_t tick_due_mono_ns = 0;  ///< deadline of the timer tick that sent it
  std::int64_t wake_mono_ns = 0;      ///< wake-up for that tick
  std::int64_t send_mono_ns = 0;      ///< just before send()
  std::int64_t send_real_ns = 0;      ///< send_mono_ns + the realtime offset (set by record())
};

class FrameTimingRecorder {
 public:
  /// Allocates `capacity` records (the ring keeps the latest ones).
  explicit FrameTimingRecorder(std::size_t capacity);

  /// Stores `t` with send_real_ns = send_mono_ns + the current realtime offset.
  void record(const FrameTiming& t) noexcept {
    if (capacity_ == 0) return;
    auto* slot = ::new (storage_.get() + (total_ % capacity_) * sizeof(FrameTiming)) FrameTiming(t);
    slot->send_real_ns = t.send_mono_ns + realtime_offset_ns_;
    ++total_;
  }
  /// CLOCK_REALTIME − CLOCK_MONOTONIC (ns), from two clock reads back to back; the daemon
  /// refreshes it once a second so that NTP slewing does not accumulate.
  void set_realtime_offset(std::int64_t real_minus_mono_ns) noexcept {
    realtime_offset_ns_ = real_minus_mono_ns;
  }
  /// A calibration point of the cycle counter (the daemon's, once a second, off the frame path).
  void calibrate(const CyclePoint& point) noexcept {
    if (cycles_invariant_) calibration_.add(point);
  }
  /// CLOCK_MONOTONIC now, for the wake-up and send times: from the cycle counter once
  /// calibrated, else one clock read.
  [[nodiscard]] std::int64_t now_ns() noexcept;
  [[nodiscard]] bool cycle_clock() const noexcept { return calibration_.usable(); }
  [[nodiscard]] std::uint64_t clock_reads() const noexcept { return clock_reads_; }
  [[nodiscard]] std::uint64_t total() const noexcept { return total_; }
  [[nodiscard]] std::size_t size() const noexcept {
    return total_ < capacity_ ? static_cast<std::size_t>(total_) : capacity_;
  }
  /// i-th kept record, oldest first.
  [[nodiscard]] const FrameTiming& at(std::size_t i) const noexcept;

  /// Writes rows "sequence,alive,result,sample_t_s,sample_mono_ns,send_mono_ns,send_real_ns,
  /// deadline_mono_ns,tick_due_mono_ns,wake_mono_ns,skipped", oldest first, complete or
  /// not at all (common::AtomicTextFile); a failure names the path (FileError::to_string()).
  [[nodiscard]] std::expected<void, common::FileError> write_csv(const std::string& path) const;

 private:
  std::unique_ptr<std::byte[]> storage_;  ///< capacity_ slots, constructed as records arrive
  std::size_t capacity_ = 0;
  std::uint64_t total_ = 0;
  std::int64_t realtime_offset_ns_ = 0;
  bool cycles_invariant_ = cycle_counter_invariant();
  CycleCalibration calibration_;
  std::uint64_t clock_reads_ = 0;
};

}  // namespace agw::gateway::pipeline
