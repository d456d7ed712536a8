// gateway/source/hw/turns_channel.hpp — the TMAG6181 TURNS pin of the hw source: its edge line
// feeding the PWM decoder (turns_decoder.hpp), its drive for enable/reset pulses (a separate
// output, or the same line re-requested as an open-drain output for the pulse and back: uAPI v1
// allows one request per line), the pulse sequencer (turns_control.hpp) with its deadline
// timer, and the start action (TurnsConfig::at_start).
//
// Contract:
//  - Does nothing when TurnsConfig::enabled is false (state() kDisabled).
//  - open() requests the lines (start-up: may allocate); close() releases them and never leaves
//    TURNS pulled low. The edge line's descriptor is kept in the PollSet given to open(), also
//    across the re-requests of a shared line (those allocate: libgpiod).
//  - Edges reach the decoder through on_edge() except while a pulse runs and for
//    restart_delay after its release; count_at() gives no count then either.
//  - Every call runs on the caller's clock (now_ns); the pulse timer expires at the next step.
//  - Failed GPIO operations are counted (gpio_errors in add_counters()) and latched
//    (hw_flag::kGpioError, with kTurnsInvalid for a sample without a count; take_flags()).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <system_error>

#include "gateway/source/hw/gpio_lines.hpp"
#include "gateway/source/hw/hw_config.hpp"
#include "gateway/source/hw/hw_status.hpp"
#include "gateway/source/hw/loop_fds.hpp"
#include "gateway/source/hw/pin_mapping.hpp"
#include "gateway/source/hw/turns_control.hpp"
#include "gateway/source/hw/turns_decoder.hpp"

namespace agw::gateway::source::hw {

class TurnsChannel {
 public:
  explicit TurnsChannel(const TurnsConfig& cfg) noexcept : cfg_(cfg), decoder_(cfg.pwm) {}
  ~TurnsChannel() { close(); }
  TurnsChannel(const TurnsChannel&) = delete;
  TurnsChannel& operator=(const TurnsChannel&) = delete;

  /// A fresh decoder and the start action pending (called by HwSource::start()).
  void reset() noexcept;
  /// Requests the TURNS line (edges) and its drive on `chip`; `poll` watches the edge line.
  std::expected<void, SourceError> open(GpioChip& chip, PollSet& poll);
  /// Creates the pulse timer; false (errno set) when that fails.
  bool open_timer() noexcept { return timer_.open(); }
  void close() noexcept;

  [[nodiscard]] int timer_fd() const noexcept { return timer_.fd(); }
  void drain_timer() noexcept { timer_.drain(); }
  /// The edge line (null when TURNS is not used, or while a shared line is pulled low).
  [[nodiscard]] EdgeEventSource* edges() const noexcept { return edges_.get(); }

  /// During the kEnableIfNoCarrier start action: true, and the caller drains the GPIO edge
  /// queues now (TURNS edges go straight to on_edge(): watching_carrier()), before service().
  bool observe_carrier(std::int64_t now_ns) noexcept;
  [[nodiscard]] bool watching_carrier() const noexcept { return direct_; }
  /// Runs the start action and the pulse step that is due.
  void service(std::int64_t now_ns) noexcept;
  /// Starts a pulse sequence; HwErrc::kConfigInvalid without TURNS, kBusy while one runs.
  std::error_code action(TurnsAction a, std::int64_t now_ns) noexcept;

  void on_edge(std::int64_t t_ns, bool rising) noexcept;
  /// The count valid at t_ns into pins (has_count false: none).
  void count_at(std::int64_t t_ns, TiPins& pins) noexcept;

  [[nodiscard]] TurnsState state() const noexcept;
  /// Adds the decoder's, the pulses' and the GPIO error counters to `c`.
  void add_counters(HwCounters& c) const noexcept;
  std::uint32_t take_flags() noexcept;

 private:
  class SharedLine;

  std::error_code set_shared(bool level) noexcept;
  void arm_timer(std::int64_t now_ns) noexcept;
  void gpio_error() noexcept;

  TurnsConfig cfg_;
  GpioChip* chip_ = nullptr;
  PollSet* poll_ = nullptr;
  std::unique_ptr<EdgeEventSource> edges_;
  std::unique_ptr<LineOutput> shared_out_;  ///< the shared line as open-drain output (a pulse)
  std::unique_ptr<LineOutput> drive_;
  TurnsPwmDecoder decoder_;
  TurnsPinControl control_;
  TimerFd timer_;
  bool start_pending_ = false;
  bool direct_ = false;
  std::int64_t observe_until_ns_ = 0;
  std::int64_t quiet_until_ns_ = 0;
  std::uint64_t gpio_errors_ = 0;
  std::uint32_t flags_ = 0;
};

}  // namespace agw::gateway::source::hw
