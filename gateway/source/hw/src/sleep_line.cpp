#include "gateway/source/hw/sleep_line.hpp"

#include <utility>

namespace agw::gateway::source::hw {

std::expected<void, SourceError> SleepLine::open(GpioChip& chip, const GpioLineConfig& line) {
  if (!line.used()) return {};
  auto out = chip.request_output(line.request(), /*initial=*/true);  // awake
  if (!out) return std::unexpected(std::move(out.error()));
  out_ = std::move(*out);
  return {};
}

std::error_code SleepLine::set(bool asleep, std::int64_t now_ns, std::int64_t settle_ns) noexcept {
  if (!out_) return HwErrc::kConfigInvalid;
  if (auto ec = out_->set(!asleep)) {  // SLEEP is active low at the sensor
    ++gpio_errors_;
    flags_ |= hw_flag::kGpioError;
    return ec;
  }
  if (asleep_ && !asleep) wake_at_ns_ = now_ns + settle_ns;
  asleep_ = asleep;
  return {};
}

std::uint32_t SleepLine::take_flags() noexcept {
  return std::exchange(flags_, 0u);
}

}  // namespace agw::gateway::source::hw
