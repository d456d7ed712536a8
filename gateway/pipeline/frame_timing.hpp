// gateway/pipeline/frame_timing.hpp — for the latency benchmark: one record per AngleData frame
// (its sequence number, alive counter, the sample it carries — its t_s on the source's own time
// base, e.g. the simulator's, and its CLOCK_MONOTONIC time — and
// the CLOCK_MONOTONIC / CLOCK_REALTIME times just before send()), kept in a ring allocated at
// start-up (its pages are touched only as records arrive) and written to a CSV file at exit.
// record() does no allocation and no I/O.
//
// The sample's CLOCK_REALTIME time, comparable with a receiving socket's SO_TIMESTAMP, is
//   sample_real_ns = send_real_ns − (send_mono_ns − sample_mono_ns)
// (both clocks read back to back, so NTP slewing between sample and send does not matter).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <string>
#include <system_error>

namespace agw::gateway {

struct FrameTiming {
  std::uint64_t sequence = 0;       ///< AngleData frames built since start (0-based)
  std::uint8_t alive = 0;           ///< AliveCounter of the frame
  std::uint8_t result = 0;          ///< can::SendResult of the send (0 = sent)
  std::int64_t sample_mono_ns = 0;  ///< 0 when the frame carried no sample (stale)
  double sample_t_s = 0.0;          ///< Sample::t_s of that sample (source time base)
  std::int64_t send_mono_ns = 0;
  std::int64_t send_real_ns = 0;
};

class FrameTimingRecorder {
 public:
  /// Allocates `capacity` records (the ring keeps the latest ones).
  explicit FrameTimingRecorder(std::size_t capacity);

  void record(const FrameTiming& t) noexcept {
    if (capacity_ == 0) return;
    ::new (storage_.get() + (total_ % capacity_) * sizeof(FrameTiming)) FrameTiming(t);
    ++total_;
  }
  [[nodiscard]] std::uint64_t total() const noexcept { return total_; }
  [[nodiscard]] std::size_t size() const noexcept {
    return total_ < capacity_ ? static_cast<std::size_t>(total_) : capacity_;
  }
  /// i-th kept record, oldest first.
  [[nodiscard]] const FrameTiming& at(std::size_t i) const noexcept;

  /// Writes "sequence,alive,result,sample_t_s,sample_mono_ns,send_mono_ns,send_real_ns" rows,
  /// oldest first (through a temporary file and rename). `what` describes a failure.
  std::error_code write_csv(const std::string& path, std::string& what) const;

 private:
  std::unique_ptr<std::byte[]> storage_;  ///< capacity_ slots, constructed as records arrive
  std::size_t capacity_ = 0;
  std::uint64_t total_ = 0;
};

}  // namespace agw::gateway
