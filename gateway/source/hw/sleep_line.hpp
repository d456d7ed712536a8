// gateway/source/hw/sleep_line.hpp — the sensor's SLEEP pin (active low at the sensor) as a
// GPIO output, and which sample times it makes invalid: while asleep and for wake_settle after
// the release.
//
// Contract: without a line (GpioLineConfig unused) the sensor is always awake and set() says
// HwErrc::kConfigInvalid. A failed set() is counted (gpio_errors) and latched
// (hw_flag::kGpioError). No allocation after open().
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <system_error>

#include "gateway/source/hw/gpio_lines.hpp"
#include "gateway/source/hw/hw_config.hpp"
#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {

class SleepLine {
 public:
  /// Awake, no wake-up settling (called by HwSource::start()).
  void reset() noexcept {
    asleep_ = false;
    wake_at_ns_ = 0;
  }
  /// Requests the line (driven high: awake) when `line` is used.
  std::expected<void, SourceError> open(GpioChip& chip, const GpioLineConfig& line);
  void close() noexcept { out_.reset(); }

  /// Drives SLEEP; after a release, samples before now_ns + settle_ns are invalid.
  std::error_code set(bool asleep, std::int64_t now_ns, std::int64_t settle_ns) noexcept;
  /// True when a sample taken at t_ns must be dropped.
  [[nodiscard]] bool drops(std::int64_t t_ns) const noexcept {
    return asleep_ || t_ns < wake_at_ns_;
  }

  void add_counters(HwCounters& c) const noexcept { c.gpio_errors += gpio_errors_; }
  std::uint32_t take_flags() noexcept;

 private:
  std::unique_ptr<LineOutput> out_;
  bool asleep_ = false;
  std::int64_t wake_at_ns_ = 0;
  std::uint64_t gpio_errors_ = 0;
  std::uint32_t flags_ = 0;
};

}  // namespace agw::gateway::source::hw
