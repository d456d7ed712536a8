#include "gateway/source/hw/hw_config.hpp"

#include <fmt/format.h>

#include <array>
#include <utility>

namespace agw::gateway::source::hw {

std::string validate_config(const HwSourceConfig& c) {
  if (c.device.empty()) return "device: empty (an IIO device name, iio:deviceN or a path)";
  if (c.channels.sin_p.empty()) return "channels.sin_p: empty";
  if (c.channels.cos_p.empty()) return "channels.cos_p: empty";
  const std::array<const std::string*, 4> ch = {&c.channels.sin_p, &c.channels.sin_n,
                                                &c.channels.cos_p, &c.channels.cos_n};
  for (std::size_t i = 0; i < ch.size(); ++i) {
    for (std::size_t j = i + 1; j < ch.size(); ++j) {
      if (!ch[i]->empty() && *ch[i] == *ch[j]) {
        return fmt::format("channels: '{}' is given for two pins", *ch[i]);
      }
    }
  }
  if (c.read_block_records < 1 || c.read_block_records > 4096) {
    return fmt::format("read_block_records: {} not in 1…4096", c.read_block_records);
  }
  if (c.sampling_frequency_hz < 0.0) return "sampling_frequency_hz: negative";
  if (c.q0.used() != c.q1.used()) return "q0/q1: give both Hall latch lines or neither";

  std::array<std::pair<const char*, int>, 5> lines = {{{"q0", c.q0.offset},
                                                       {"q1", c.q1.offset},
                                                       {"sleep", c.sleep.offset},
                                                       {"turns.line", -1},
                                                       {"turns.drive", -1}}};
  if (c.turns.enabled) {
    lines[3].second = c.turns.line.offset;
    lines[4].second = c.turns.drive.offset;
  }
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].second >= 0 && c.gpio_chip.empty()) {
      return fmt::format("{}: a GPIO line is configured but gpio_chip is empty", lines[i].first);
    }
    for (std::size_t j = i + 1; j < lines.size(); ++j) {
      if (lines[i].second >= 0 && lines[i].second == lines[j].second) {
        return fmt::format("{} and {}: both use GPIO line {}", lines[i].first, lines[j].first,
                           lines[i].second);
      }
    }
  }
  if (c.turns.enabled) {
    if (!c.turns.line.used()) return "turns.line: TURNS enabled but no line offset";
    if (auto e = TurnsPwmDecoder::validate(c.turns.pwm); !e.empty()) return "turns.pwm: " + e;
    std::string e;
    switch (c.turns.at_start) {
      case TurnsStartAction::kNone:
        break;
      case TurnsStartAction::kEnableIfNoCarrier:
      case TurnsStartAction::kEnable:
        e = TurnsPinControl::validate(c.turns.timing, TurnsAction::kEnable);
        break;
      case TurnsStartAction::kResetAndEnable:
        e = TurnsPinControl::validate(c.turns.timing, TurnsAction::kResetAndEnable);
        break;
    }
    if (!e.empty()) return "turns.at_start: " + e;
    if (c.turns.restart_delay.count() < 0) return "turns.restart_delay: negative";
  }
  if (c.counter_direction != 1 && c.counter_direction != -1) {
    return fmt::format("counter_direction: {} (must be +1 or -1)", c.counter_direction);
  }
  if (c.data_timeout.count() <= 0) return "data_timeout: must be > 0";
  if (c.reconnect_interval.count() <= 0) return "reconnect_interval: must be > 0";
  if (c.watchdog_interval.count() <= 0) return "watchdog_interval: must be > 0";
  if (c.wake_settle.count() < 0) return "wake_settle: negative";
  if (!(c.overrun_gap_factor > 1.0)) return "overrun_gap_factor: must be > 1";
  if (c.edge_queue_capacity < 16) return "edge_queue_capacity: must be ≥ 16";
  return {};
}

}  // namespace agw::gateway::source::hw
