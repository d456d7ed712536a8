// gateway/pipeline/pipeline.hpp — the per-sample path of the daemon: source → calib run-time
// path (AngleProcessor with the calibration in effect) → command machine hand-over → latched
// health → AngleData / Diagnostics frames at their cycle times, sent on the sample ticks.
//
// Contract:
//  - tick(TickTime{due, wake}) (CLOCK_MONOTONIC; the daemon calls it on the sample timer with
//    the timer's deadline, and with the clock's time when the source's poll_fd is readable):
//    reads every sample due at `due` (at most max_samples_per_tick), processes each one (a new
//    calibration from the machine is installed between two samples), retries pending
//    responses, then sends each cyclic frame whose deadline is at most half a tick after
//    `due`. Frames due in the same tick leave in one send_batch() (one sendmmsg). `wake` (when
//    the process woke for the tick) only goes into the timing record: the daemon reads the
//    clock for it only on ticks that record a frame (angle_data_due()).
//  - Deadlines lie on a fixed grid (first tick's due + k·period) that is never shifted. A tick
//    that comes after more than one deadline of a frame (a stalled process) sends that frame
//    once, for the latest of those deadlines, and skips the older ones: no burst, no lost
//    phase (late_frames counts such frames, skipped_deadlines the deadlines skipped; each
//    timing record carries its deadline, the tick's due and wake times and its skip count).
//  - No heap allocation, no I/O, no lock (a test counts operator new over ≥ 10 000 samples),
//    and no system call besides the send: the tick's times come from the caller, the send
//    time of the timing record from its cycle clock (FrameTimingRecorder::now_ns()).
//  - SensorStale: no sample delivered for stale_timeout (also before the first one) → Status
//    FAULT, Angle SNA, SensorStale in the next Diagnostics. Source read errors are counted and
//    the source is read again on the next tick (SampleSource contract).
//  - Diagnostics flags are latched: a flag raised at any sample (or tick, for SensorStale)
//    since the previous Diagnostics frame is reported in the next one, then cleared. Radius and
//    offset drifts are those of the last sample. TxOverflow and CanErrorState come from the
//    transmitter (take_*), CalibrationInvalid from the machine.
//  - Status: angle_status.hpp; DEGRADED uses the health bits latched since the previous
//    AngleData frame, FAULT the current state.
//  - tick() returns kEndOfStream once the source said so (replay, on_end = stop).
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <system_error>

#include "calib/angle_processor.hpp"
#include "calib/types.hpp"
#include "gateway/commands/command_state_machine.hpp"
#include "gateway/pipeline/angle_status.hpp"
#include "gateway/pipeline/can_transmitter.hpp"
#include "gateway/pipeline/cyclic_frames.hpp"
#include "gateway/pipeline/frame_timing.hpp"
#include "gateway/pipeline/response_queue.hpp"
#include "gateway/source/sample_source.hpp"

namespace agw::gateway::pipeline {

struct PipelineConfig {
  calib::AngleProcessorConfig processor{};
  /// Period of the sample timer: frames go out when their deadline is within half of it.
  std::chrono::nanoseconds tick_period{std::chrono::milliseconds(1)};
  std::chrono::nanoseconds stale_timeout{std::chrono::milliseconds(50)};
  bool security_disabled = false;  ///< AngleData.SecurityDisabled
  std::size_t max_samples_per_tick = 4096;
};

/// The times of one tick (CLOCK_MONOTONIC ns).
struct TickTime {
  std::int64_t due_ns = 0;   ///< the tick's time: the timer deadline it is for (fd ticks: now)
  std::int64_t wake_ns = 0;  ///< when the process woke for it (for the timing record)
};

struct PipelineCounters {
  std::uint64_t ticks = 0;
  std::uint64_t samples = 0;
  std::uint64_t invalid_samples = 0;
  std::uint64_t source_errors = 0;  ///< read() errors (transient)
  std::uint64_t stale_periods = 0;  ///< transitions into SensorStale
  std::uint64_t angle_frames = 0;   ///< AngleData frames built
  std::uint64_t diagnostics_frames = 0;
  std::uint64_t frames_not_sent = 0;    ///< cyclic frames the transmitter refused
  std::uint64_t late_frames = 0;        ///< frames sent more than one period after a deadline
  std::uint64_t skipped_deadlines = 0;  ///< deadlines skipped by those late frames
  std::uint64_t send_calls = 0;         ///< transmitter calls (send or send_batch)

  std::uint64_t calibration_swaps = 0;  ///< calibrations installed between samples
  std::uint64_t backlog_ticks = 0;      ///< ticks that hit max_samples_per_tick
};

enum class TickOutcome : std::uint8_t { kRunning, kEndOfStream };

class Pipeline {
 public:
  static constexpr std::size_t kReadChunk = 256;

  /// `machine` (may be null: then `initial` stays in effect), `responses` and `timing` may be
  /// null. Everything must outlive the pipeline.
  Pipeline(const PipelineConfig& config, CyclicFrameEncoder& frames, source::SampleSource& source,
           CanTransmitter& tx, commands::CommandStateMachine* machine,
           const calib::Calibration& initial, ResponseQueue* responses = nullptr,
           FrameTimingRecorder* timing = nullptr) noexcept;

  /// Times on CLOCK_MONOTONIC, the time base of the machine's clock (SteadyClock); `due`
  /// stamps the positions this tick hands to the command machine.
  TickOutcome tick(const TickTime& time) noexcept;
  /// True when a tick for `due_ns` will send (and record) an AngleData frame.
  [[nodiscard]] bool angle_data_due(std::int64_t due_ns) const noexcept {
    return !started_ || due_ns + config_.tick_period.count() / 2 >= next_angle_ns_;
  }
  /// A tick whose due time is its wake time.
  TickOutcome tick(std::int64_t now_ns) noexcept { return tick(TickTime{now_ns, now_ns}); }

  [[nodiscard]] const PipelineCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const calib::AngleOutput& last_output() const noexcept { return last_; }
  [[nodiscard]] bool has_output() const noexcept { return have_output_; }
  [[nodiscard]] bool stale() const noexcept { return stale_; }
  [[nodiscard]] AngleStatus last_status() const noexcept { return last_status_; }
  [[nodiscard]] std::error_code last_source_error() const noexcept { return last_error_; }
  [[nodiscard]] const calib::AngleProcessor& processor() const noexcept { return processor_; }

 private:
  void process(const calib::Sample& s) noexcept;
  void encode_angle_data() noexcept;  ///< into out_[0]
  void encode_diagnostics_into(protocol::CanFrame& out) noexcept;
  /// For a frame whose next deadline is `next_ns`, at a tick for `due_ns`: nullopt when it is
  /// not due; else the deadline served (the latest one due), with the grid advanced past it
  /// and the older deadlines skipped counted (`skipped`, late_frames, skipped_deadlines).
  std::optional<std::int64_t> due(std::int64_t& next_ns, std::int64_t period_ns,
                                  std::int64_t due_ns, std::uint32_t& skipped) noexcept;

  PipelineConfig config_;
  CyclicFrameEncoder* frames_;
  source::SampleSource* source_;
  CanTransmitter* tx_;
  commands::CommandStateMachine* machine_;
  ResponseQueue* responses_;
  FrameTimingRecorder* timing_;
  calib::AngleProcessor processor_;

  std::array<calib::Sample, kReadChunk> buffer_{};
  calib::AngleOutput last_{};
  bool have_output_ = false;
  std::int64_t last_sample_mono_ns_ = 0;
  std::int64_t tick_now_ns_ = 0;  // now_ns of the tick in progress (observe() time)
  double last_sample_t_s_ = 0.0;
  bool started_ = false;
  bool ended_ = false;
  std::int64_t last_arrival_ns_ = 0;
  bool stale_ = false;
  std::uint32_t angle_flags_ = 0;  ///< health bits since the previous AngleData frame
  std::uint32_t diag_flags_ = 0;   ///< health bits since the previous Diagnostics frame
  bool diag_stale_ = false;        ///< SensorStale since the previous Diagnostics frame
  std::int64_t next_angle_ns_ = 0;
  std::int64_t next_diag_ns_ = 0;
  AngleStatus last_status_ = AngleStatus::kFault;
  std::error_code last_error_{};
  std::array<protocol::CanFrame, 2> out_{};  ///< this tick's frames, sent in one batch
  std::array<can::SendResult, 2> results_{};
  std::uint8_t angle_alive_ = 0;
  PipelineCounters counters_{};
};

}  // namespace agw::gateway::pipeline
