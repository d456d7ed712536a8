// gateway/source/hw/gpiod_chip.hpp — GpioChip on libgpiod 1.6 (the kernel's GPIO character
// device, uAPI v1: one request per line, both-edge events with kernel timestamps).
//
// Limits of uAPI v1 that callers must know: the kernel queues at most 16 events per line and
// drops newer ones silently when the queue is full (read often: TURNS makes 5000 edges/s, i.e.
// the queue spans 3.2 ms); no debounce; a line is requested either for events or as an output,
// never both at once.
#pragma once

#include <expected>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>

#include "gateway/source/hw/gpio_lines.hpp"

namespace agw::gateway::source::hw {

/// Opens a chip by path ("/dev/gpiochip0"), name ("gpiochip0"), number ("0") or label
/// (gpiod_chip_open_lookup). A failure's message names the chip and the reason, e.g.
/// "GPIO chip /dev/gpiochip0 cannot be opened: No such file or directory".
[[nodiscard]] std::expected<std::unique_ptr<GpioChip>, SourceError> open_gpiod_chip(
    std::string_view chip);

}  // namespace agw::gateway::source::hw
