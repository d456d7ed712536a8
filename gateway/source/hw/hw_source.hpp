// gateway/source/hw/hw_source.hpp — the real TMAG6180/TMAG6181 behind
// gateway::source::SampleSource: the four analog outputs through an IIO ADC, Q0/Q1 and TURNS
// through GPIO lines, mapped onto calib::Sample's convention (pin_mapping.hpp).
//
// Contract (in addition to SampleSource's):
//  - start() fails with a message naming exactly what is missing: the sysfs path, the scan
//    element, the device node, the GPIO chip or line. Nothing is left open on failure.
//  - read() never blocks: it reads at most one block of records (non-blocking), drains the GPIO
//    edge queues, and merges edges into the samples by time, so a sample taken at t carries the
//    latch states and the TURNS count valid at t. No allocation in steady state (buffers are
//    sized in start()); after a loss it reconnects every reconnect_interval with the same,
//    non-allocating IIO set-up (libgpiod re-requests on a shared TURNS line do allocate).
//  - Device lost (read error, or no record for data_timeout while the sysfs entry is gone or
//    silent): read() returns HwErrc::kDeviceLost / kDataTimeout and counts read_errors; later
//    calls return kDeviceLost until the device is back, then reconnects is counted. Partial
//    records are kept for the next read (short_reads counted); EOVERFLOW and timestamp gaps
//    count the lost samples in overruns. Causes are latched in take_flags().
//  - Sample::t_s is the IIO timestamp (CLOCK_MONOTONIC when current_timestamp_clock allows),
//    or, without a timestamp channel, now_ns minus the record's age in sample periods.
//  - poll_fd() is an epoll descriptor over the ADC, the GPIO edge queues and two timers (a
//    watchdog every watchdog_interval, and the TURNS pulse deadline) in buffered mode; -1 in
//    polled mode, where the gateway's sample timer paces read().
//  - The TURNS start action and all actions run from read() on the caller's clock (now_ns).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gateway/source/hw/gpio_inputs.hpp"
#include "gateway/source/hw/gpio_lines.hpp"
#include "gateway/source/hw/hw_config.hpp"
#include "gateway/source/hw/hw_status.hpp"
#include "gateway/source/hw/iio_device.hpp"
#include "gateway/source/hw/loop_fds.hpp"
#include "gateway/source/hw/sleep_line.hpp"
#include "gateway/source/hw/turns_channel.hpp"
#include "gateway/source/sample_source.hpp"

namespace agw::gateway::source::hw {

class HwSource final : public source::SampleSource {
 public:
  using ChipOpener =
      std::function<std::expected<std::unique_ptr<GpioChip>, SourceError>(std::string_view chip)>;

  /// `opener` opens the GPIO chip (default: libgpiod); tests pass a fake.
  explicit HwSource(HwSourceConfig cfg, ChipOpener opener = {});
  ~HwSource() override;

  [[nodiscard]] std::string_view name() const noexcept override { return name_; }
  std::expected<void, SourceError> start() override;
  void stop() noexcept override;
  [[nodiscard]] int poll_fd() const noexcept override;
  std::expected<std::size_t, std::error_code> read(std::span<calib::Sample> out,
                                                   std::int64_t now_ns) noexcept override;
  [[nodiscard]] source::SourceCounters counters() const noexcept override { return counters_; }

  [[nodiscard]] HwCounters hw_counters() const noexcept;
  /// Returns and clears the hw_flag:: bits latched since the previous call.
  std::uint32_t take_flags() noexcept;
  [[nodiscard]] TurnsState turns_state() const noexcept;
  [[nodiscard]] bool device_lost() const noexcept { return lost_; }
  [[nodiscard]] const HwSourceConfig& config() const noexcept { return cfg_; }
  [[nodiscard]] const PinMapping& mapping() const noexcept { return mapping_; }

  /// Starts a TURNS pulse sequence (TurnsPinControl); kBusy while one runs.
  std::error_code turns_action(TurnsAction a, std::int64_t now_ns) noexcept;
  /// Drives SLEEP (low = asleep). Samples are dropped while asleep and for wake_settle after.
  std::error_code set_sleep(bool asleep, std::int64_t now_ns) noexcept;

 private:
  std::expected<void, SourceError> open_gpio();
  std::expected<void, SourceError> open_loop_fds();
  void service_turns(std::int64_t now_ns) noexcept;
  void drain_gpio() noexcept;
  std::error_code lose(std::int64_t now_ns, std::error_code why) noexcept;
  bool try_reconnect(std::int64_t now_ns) noexcept;
  /// Completes one sample at time t (ns) from the pins; false when it is dropped.
  bool finish_sample(std::int64_t t_ns, TiPins& pins, calib::Sample& out) noexcept;
  std::expected<std::size_t, std::error_code> read_buffered(std::span<calib::Sample> out,
                                                            std::int64_t now_ns) noexcept;
  std::expected<std::size_t, std::error_code> read_polled(std::span<calib::Sample> out,
                                                          std::int64_t now_ns) noexcept;

  HwSourceConfig cfg_;
  ChipOpener opener_;
  std::string name_;
  PinMapping mapping_;
  bool started_ = false;

  IioDevice iio_;
  std::vector<std::byte> buf_;
  std::size_t rem_ = 0;

  std::unique_ptr<GpioChip> chip_;  ///< outlives the lines of the three below (stop())
  GpioInputs inputs_;
  TurnsChannel turns_;
  SleepLine sleep_;

  PollSet poll_;
  TimerFd watchdog_;

  bool clock_known_ = false;
  std::int64_t last_data_ns_ = 0;
  bool has_last_ = false;
  std::int64_t last_t_ns_ = 0;
  bool skip_gap_ = true;
  std::int64_t period_ns_ = 0;
  std::int64_t next_poll_ns_ = 0;
  bool lost_ = false;
  std::int64_t next_reconnect_ns_ = 0;

  source::SourceCounters counters_{};
  HwCounters hw_{};  ///< the ADC's and the orchestration's; hw_counters() adds the units'
  std::uint32_t flags_ = 0;
};

}  // namespace agw::gateway::source::hw
