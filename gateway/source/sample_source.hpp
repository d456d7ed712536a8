// gateway/source/sample_source.hpp — where sensor samples come from: the simulator (`sim`), a
// recording (`replay:PATH`) or the real sensor (`hw`). The pipeline sees only this interface.
//
// Contract:
//  - start() acquires resources; a failure names what is missing (path, device, line).
//  - read() never blocks and never allocates; it moves the samples that are due at `now_ns`
//    (CLOCK_MONOTONIC) into `out` and returns how many it wrote (0: nothing due yet).
//  - An error from read() is transient by default (device lost, short read): the pipeline
//    flags SensorStale, keeps sending frames, and calls read() again on its next tick; the
//    source reconnects by itself. SourceErrc::kEndOfStream is final (replay with on_end =
//    stop): the daemon stops cleanly.
//  - Sample::t_s is on the source's own time base and strictly increasing; sample_time_ns()
//    maps it onto CLOCK_MONOTONIC (when the sample was taken), for latency records.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>

#include "calib/types.hpp"

namespace agw::gateway::source {

/// Errors every source may return from read() (category "agw.source"). Device-specific codes
/// (e.g. source::hw::HwErrc) have their own categories.
enum class SourceErrc : int {
  kEndOfStream = 1,  ///< no more samples, ever (replay, on_end = stop)
  kNotStarted,       ///< read() before a successful start()
};

[[nodiscard]] const std::error_category& source_category() noexcept;
[[nodiscard]] inline std::error_code make_error_code(SourceErrc e) noexcept {
  return {static_cast<int>(e), source_category()};
}

/// Why start() failed: the code (SourceErrc, errno, or a device's own, e.g. hw::HwErrc) and the
/// message the user sees, naming what is missing (path, device, line); empty when the code's
/// message says it all.
struct SourceError {
  std::error_code code;
  std::string message;
};

/// Monotonic counters every source keeps (never reset while running).
struct SourceCounters {
  std::uint64_t samples = 0;      ///< samples delivered
  std::uint64_t short_reads = 0;  ///< partial records / incomplete reads
  std::uint64_t overruns = 0;     ///< samples lost (buffer overflow, late ticks)
  std::uint64_t read_errors = 0;  ///< failed reads (device lost, I/O error)
  std::uint64_t reconnects = 0;   ///< successful re-opens after a loss
};

class SampleSource {
 public:
  virtual ~SampleSource() = default;
  SampleSource() = default;
  SampleSource(const SampleSource&) = delete;
  SampleSource& operator=(const SampleSource&) = delete;

  /// Short name for logs, e.g. "sim:app-note", "replay:/var/lib/x.csv", "hw:iio:device0".
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;

  /// Opens devices / files. Errors are final for start-up.
  virtual std::expected<void, SourceError> start() = 0;

  /// Releases resources; safe to call twice.
  virtual void stop() noexcept = 0;

  /// A descriptor that becomes readable when samples are ready, for the event loop; -1 when the
  /// source is read on the gateway's sample timer instead.
  [[nodiscard]] virtual int poll_fd() const noexcept { return -1; }

  /// Moves the samples due at now_ns into out (see file comment).
  virtual std::expected<std::size_t, std::error_code> read(std::span<calib::Sample> out,
                                                           std::int64_t now_ns) noexcept = 0;

  [[nodiscard]] virtual SourceCounters counters() const noexcept = 0;

  /// CLOCK_MONOTONIC time (ns) at which sample `s` was taken. Default: t_s is already on
  /// CLOCK_MONOTONIC (hw: IIO timestamps). Sources with their own time base (sim, replay)
  /// override it. No allocation, no I/O.
  [[nodiscard]] virtual std::int64_t sample_time_ns(const calib::Sample& s) const noexcept {
    return static_cast<std::int64_t>(s.t_s * 1e9);
  }
};

}  // namespace agw::gateway::source

template <>
struct std::is_error_code_enum<agw::gateway::source::SourceErrc> : std::true_type {};
