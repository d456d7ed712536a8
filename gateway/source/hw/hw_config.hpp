// gateway/source/hw/hw_config.hpp — everything the hw source needs to know about one board:
// the IIO ADC, the GPIO lines, the TMAG6181 turn counter, and how the pins map onto the
// project's convention. Plain data, no file format: the gateway fills it from its TOML config.
//
// validate_config() checks it before any I/O and names the offending field.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "gateway/source/hw/pin_mapping.hpp"
#include "gateway/source/hw/turns_control.hpp"
#include "gateway/source/hw/turns_decoder.hpp"

namespace agw::gateway::source::hw {

enum class CaptureMode : std::uint8_t {
  kBuffered,   ///< IIO buffer: scan elements + trigger, records read from /dev/iio:deviceN
  kPolledRaw,  ///< fallback for ADCs without a buffer: <chan>_raw read on every due tick
};

enum class LatchMode : std::uint8_t {
  kEdges,  ///< Q0/Q1 edge events, merged into the samples by time (exact; the default)
  kLevel,  ///< Q0/Q1 values read once per read() and given to every sample of that block
};

/// What to do with the TURNS counter at start().
enum class TurnsStartAction : std::uint8_t {
  kNone,               ///< leave it as it is (a running counter keeps its count)
  kEnableIfNoCarrier,  ///< watch for the PWM for lost_after_periods; enable if absent
  kEnable,             ///< enable pulse
  kResetAndEnable,     ///< reset pulse, gap, enable pulse: the count restarts from 0
};

/// A GPIO line; offset < 0 means "not connected".
struct GpioLineConfig {
  int offset = -1;
  /// The board inverts the signal between sensor pin and GPIO (logical value = level at the
  /// sensor pin). For Q0/Q1 this is the "invert Q0/Q1" setting.
  bool active_low = false;
  LineRequest::Bias bias = LineRequest::Bias::kAsIs;
  [[nodiscard]] bool used() const noexcept { return offset >= 0; }
  /// The request for this line (consumer "angle-gateway", not open-drain).
  [[nodiscard]] LineRequest request() const noexcept {
    LineRequest r;
    r.offset = static_cast<unsigned>(offset);
    r.active_low = active_low;
    r.bias = bias;
    return r;
  }
};

struct TurnsConfig {
  bool enabled = false;  ///< TMAG6181 with TURNS wired
  /// TURNS as input (edge events). Open-drain: needs a pull-up (board or bias = kPullUp).
  GpioLineConfig line{};
  /// The output that pulls TURNS low for enable/reset. Unused (offset < 0): the input line
  /// itself is switched to an open-drain output for the pulse and back (one line, re-requested).
  /// Logical value = TURNS level at the sensor (a transistor driver: active_low = true).
  GpioLineConfig drive{};
  TurnsPwmConfig pwm{};
  TurnsTiming timing{};
  TurnsStartAction at_start = TurnsStartAction::kNone;
  /// Samples get no count for this long after our own pulse ends (t_tc_delay + a period).
  std::chrono::nanoseconds restart_delay{std::chrono::milliseconds(2)};
};

struct IioChannelNames {
  /// Scan element / attribute prefixes of the ADC channels wired to the sensor pins. sin_n or
  /// cos_n empty: the ADC measures the pair differentially on sin_p / cos_p (e.g.
  /// "in_voltage0-voltage1"), and the N field of the sample is 0 V.
  std::string sin_p = "in_voltage0";
  std::string sin_n = "in_voltage1";
  std::string cos_p = "in_voltage2";
  std::string cos_n = "in_voltage3";
};

struct HwSourceConfig {
  // ---- IIO ADC
  std::string sysfs_root = "/sys/bus/iio/devices";  ///< tests point this at a built tree
  std::string dev_dir = "/dev";                     ///< where iio:deviceN nodes live
  /// The ADC: its `name` attribute ("ads1015"), a directory name ("iio:device0") or a path
  /// ("/sys/bus/iio/devices/iio:device0"). Required.
  std::string device;
  IioChannelNames channels{};
  CaptureMode capture = CaptureMode::kBuffered;
  double sampling_frequency_hz = 0.0;  ///< written to sampling_frequency; 0: leave as is
  std::string trigger;                 ///< written to trigger/current_trigger; empty: leave
  unsigned buffer_length = 0;          ///< buffer/length in scans; 0: leave
  unsigned watermark = 0;  ///< buffer/watermark; 0: leave (kernel default 1: a wake-up per scan)
  unsigned read_block_records = 64;           ///< records read per read() at most (buffer sizing)
  bool use_timestamp = true;                  ///< enable in_timestamp when the device has it
  std::string timestamp_clock = "monotonic";  ///< current_timestamp_clock; empty: leave

  // ---- GPIO
  std::string gpio_chip = "gpiochip0";  ///< path, name, number or label; empty: no GPIO at all
  LatchMode latch_mode = LatchMode::kEdges;
  GpioLineConfig q0{};
  GpioLineConfig q1{};
  GpioLineConfig sleep{};  ///< SLEEP (active low at the sensor); unused: always awake
  TurnsConfig turns{};

  // ---- mapping onto calib::Sample (pin_mapping.hpp)
  Orientation orientation = Orientation::kMirrored;
  int counter_direction = +1;  ///< +1: TI counter increments as θ_TI increases

  // ---- timeouts and sizing
  std::chrono::nanoseconds data_timeout{std::chrono::milliseconds(500)};  ///< no record → lost
  std::chrono::nanoseconds reconnect_interval{std::chrono::seconds(1)};
  std::chrono::nanoseconds watchdog_interval{std::chrono::milliseconds(50)};  ///< poll_fd wake
  std::chrono::nanoseconds wake_settle{std::chrono::milliseconds(1)};  ///< after SLEEP release
  double overrun_gap_factor = 1.5;  ///< timestamp gap > factor·period → samples were lost
  std::size_t edge_queue_capacity = 1024;
};

/// Empty string when `c` is usable; else "field: problem".
[[nodiscard]] std::string validate_config(const HwSourceConfig& c);

}  // namespace agw::gateway::source::hw
