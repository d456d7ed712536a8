// gateway/source/hw/turns_control.hpp — the TMAG6181 TURNS pin as an input for actions:
// hold it low ≥ t_tc_start to enable the counter, hold it low > t_tc_reset to reset it (and
// disable the PWM output). A non-blocking sequencer driven by the caller's clock.
//
// Datasheet timings t_tc_start / t_tc_reset / t_tc_delay are not in the project's facts, so the
// pulse lengths are configuration; validate() refuses zero and an enable pulse that would reach
// the reset length.
//
// Contract:
//  - The output's logical value is the TURNS level at the sensor: 0 = pulled low, 1 = released
//    (open-drain high, the sensor's PWM shows through).
//  - begin() starts a sequence at now_ns and drives the first step at once; service(now_ns)
//    performs the step that is due (call it at next_deadline()); a step lasts at least its
//    duration from the call that started it, so a late call lengthens the running step (keep
//    enable_low_ns well below t_tc_reset). One sequence at a time (kBusy). A failed set() ends
//    the sequence with an attempt to release the line.
//  - No allocation in begin()/service() beyond what the LineOutput does.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <system_error>

#include "gateway/source/hw/gpio_lines.hpp"

namespace agw::gateway::source::hw {

struct TurnsTiming {
  std::int64_t enable_low_ns = 0;  ///< enable pulse: ≥ t_tc_start and < t_tc_reset
  std::int64_t reset_low_ns = 0;   ///< reset pulse: > t_tc_reset
  std::int64_t gap_ns = 0;         ///< released time between reset and enable (≥ 0)
};

enum class TurnsAction : std::uint8_t {
  kEnable,          ///< short low pulse: counter on, PWM output starts after t_tc_delay
  kReset,           ///< long low pulse: counter reset to 0 and PWM output off
  kResetAndEnable,  ///< reset, gap, enable: counting restarts from 0
};

class TurnsPinControl {
 public:
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

  /// Empty when `t` supports `a`; else what is wrong.
  [[nodiscard]] static std::string validate(const TurnsTiming& t, TurnsAction a);

  TurnsPinControl() noexcept = default;
  TurnsPinControl(LineOutput* drive, const TurnsTiming& t) noexcept : out_(drive), timing_(t) {}

  std::error_code begin(TurnsAction a, std::int64_t now_ns) noexcept;
  std::error_code service(std::int64_t now_ns) noexcept;

  [[nodiscard]] bool busy() const noexcept { return step_ < steps_n_; }
  /// True while the line is held low by us (TURNS PWM is not the sensor's).
  [[nodiscard]] bool driving_low() const noexcept { return busy() && !level_; }
  [[nodiscard]] std::int64_t next_deadline() const noexcept { return busy() ? deadline_ : kNever; }
  /// Time of the last release that ended a sequence (the PWM restarts after t_tc_delay).
  [[nodiscard]] std::int64_t last_release_ns() const noexcept { return released_ns_; }
  [[nodiscard]] std::uint64_t pulses() const noexcept { return pulses_; }

 private:
  struct Step {
    bool level;
    std::int64_t duration_ns;
  };
  std::error_code drive(bool level) noexcept;

  LineOutput* out_ = nullptr;
  TurnsTiming timing_{};
  std::array<Step, 3> steps_{};
  std::size_t steps_n_ = 0;
  std::size_t step_ = 0;
  std::int64_t deadline_ = kNever;
  bool level_ = true;
  std::int64_t released_ns_ = 0;
  std::uint64_t pulses_ = 0;
};

}  // namespace agw::gateway::source::hw
