// gateway/source/hw/gpio_lines.hpp — the small GPIO surface the hw source needs: read a line,
// take its timestamped edges, drive a line. The libgpiod 1.6 implementation is gpiod_chip.hpp;
// tests use a fake that replays recorded edge sequences.
//
// Contract:
//  - Values are logical: a line requested active-low reads 1 when the pin is low, and its edges
//    are reported in the logical sense (the kernel does the inversion).
//  - EdgeEventSource::read_events() never blocks: it returns 0 when no edge is queued. Edges of
//    one line come in time order; t_ns is CLOCK_MONOTONIC (kernel ≥ 5.7; older kernels stamp
//    GPIO events with CLOCK_REALTIME — not supported).
//  - Requests (GpioChip::request_*) may allocate and are made at start-up or on a rare,
//    explicit action (re-requesting the shared TURNS line); the per-sample calls do not.
#pragma once

#include <cstdint>
#include <expected>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <system_error>

#include "gateway/source/sample_source.hpp"

namespace agw::gateway::source::hw {

struct LineEdge {
  std::int64_t t_ns = 0;  ///< CLOCK_MONOTONIC, nanoseconds
  bool rising = false;    ///< logical 0 → 1
};

struct LineRequest {
  unsigned offset = 0;
  bool active_low = false;
  bool open_drain = false;  ///< outputs only: 1 releases the line (TURNS is open-drain)
  enum class Bias : std::uint8_t { kAsIs, kDisable, kPullUp, kPullDown } bias = Bias::kAsIs;
  const char* consumer = "angle-gateway";
};

class LineReader {
 public:
  virtual ~LineReader() = default;
  LineReader() = default;
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;
  /// Current logical value.
  virtual std::expected<bool, std::error_code> value() noexcept = 0;
};

class EdgeEventSource : public LineReader {
 public:
  /// Readable when edges are queued (for epoll).
  [[nodiscard]] virtual int fd() const noexcept = 0;
  /// Moves up to out.size() queued edges into `out`; 0 when none.
  virtual std::expected<std::size_t, std::error_code> read_events(
      std::span<LineEdge> out) noexcept = 0;
};

class LineOutput {
 public:
  virtual ~LineOutput() = default;
  LineOutput() = default;
  LineOutput(const LineOutput&) = delete;
  LineOutput& operator=(const LineOutput&) = delete;
  /// Sets the logical value (for an open-drain line: 0 pulls low, 1 releases).
  virtual std::error_code set(bool value) noexcept = 0;
};

/// One GPIO chip. A failed request's SourceError names the chip and the line.
class GpioChip {
 public:
  virtual ~GpioChip() = default;
  GpioChip() = default;
  GpioChip(const GpioChip&) = delete;
  GpioChip& operator=(const GpioChip&) = delete;

  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
  virtual std::expected<std::unique_ptr<LineReader>, SourceError> request_input(
      const LineRequest& req) = 0;
  virtual std::expected<std::unique_ptr<EdgeEventSource>, SourceError> request_edges(
      const LineRequest& req) = 0;
  virtual std::expected<std::unique_ptr<LineOutput>, SourceError> request_output(
      const LineRequest& req, bool initial) = 0;
};

}  // namespace agw::gateway::source::hw
