#include "gateway/source/hw/turns_control.hpp"

#include <fmt/format.h>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {

std::string TurnsPinControl::validate(const TurnsTiming& t, TurnsAction a) {
  const bool needs_enable = a != TurnsAction::kReset;
  const bool needs_reset = a != TurnsAction::kEnable;
  if (needs_enable && t.enable_low_ns <= 0) {
    return "turns.enable_low_ns must be set (≥ t_tc_start of the TMAG6181 datasheet, SLYS048 "
           "§5 Switching Characteristics)";
  }
  if (needs_reset && t.reset_low_ns <= 0) {
    return "turns.reset_low_ns must be set (> t_tc_reset of the TMAG6181 datasheet)";
  }
  if (t.enable_low_ns > 0 && t.reset_low_ns > 0 && t.enable_low_ns >= t.reset_low_ns) {
    return fmt::format(
        "turns.enable_low_ns ({}) must be shorter than turns.reset_low_ns ({}): an enable "
        "pulse as long as a reset pulse resets the counter",
        t.enable_low_ns, t.reset_low_ns);
  }
  if (t.gap_ns < 0) return "turns.gap_ns must be ≥ 0";
  return {};
}

std::error_code TurnsPinControl::drive(bool level) noexcept {
  level_ = level;
  return out_->set(level);
}

std::error_code TurnsPinControl::begin(TurnsAction a, std::int64_t now_ns) noexcept {
  if (out_ == nullptr) return make_error_code(HwErrc::kConfigInvalid);
  if (busy()) return make_error_code(HwErrc::kBusy);
  if (!validate(timing_, a).empty()) return make_error_code(HwErrc::kConfigInvalid);
  steps_n_ = 0;
  if (a != TurnsAction::kEnable) steps_[steps_n_++] = {false, timing_.reset_low_ns};
  if (a == TurnsAction::kResetAndEnable) steps_[steps_n_++] = {true, timing_.gap_ns};
  if (a != TurnsAction::kReset) steps_[steps_n_++] = {false, timing_.enable_low_ns};
  step_ = 0;
  deadline_ = now_ns + steps_[0].duration_ns;
  ++pulses_;
  if (auto ec = drive(steps_[0].level)) {
    step_ = steps_n_;
    (void)drive(true);
    return ec;
  }
  return {};
}

std::error_code TurnsPinControl::service(std::int64_t now_ns) noexcept {
  // Each step lasts at least its duration from when it really started: a late call lengthens a
  // step, it never shortens the next one (a shortened gap would merge reset and enable).
  if (busy() && now_ns >= deadline_) {
    ++step_;
    if (!busy()) {
      released_ns_ = now_ns;
      deadline_ = kNever;
      return drive(true);
    }
    deadline_ = now_ns + steps_[step_].duration_ns;
    if (!steps_[step_].level) ++pulses_;
    if (auto ec = drive(steps_[step_].level)) {
      step_ = steps_n_;
      (void)drive(true);
      return ec;
    }
  }
  return {};
}

}  // namespace agw::gateway::source::hw
