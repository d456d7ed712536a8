#include "gateway/source/hw/turns_channel.hpp"

#include <algorithm>
#include <utility>

namespace agw::gateway::source::hw {

// The TURNS pin as its own drive: pulling low means giving up the edge request and requesting
// the same line as an open-drain output; releasing means the reverse.
class TurnsChannel::SharedLine final : public LineOutput {
 public:
  explicit SharedLine(TurnsChannel& turns) noexcept : turns_(turns) {}
  std::error_code set(bool level) noexcept override { return turns_.set_shared(level); }

 private:
  TurnsChannel& turns_;
};

void TurnsChannel::reset() noexcept {
  decoder_ = TurnsPwmDecoder(cfg_.pwm);
  start_pending_ = cfg_.enabled && cfg_.at_start != TurnsStartAction::kNone;
  direct_ = false;
  observe_until_ns_ = 0;
  quiet_until_ns_ = 0;
}

std::expected<void, SourceError> TurnsChannel::open(GpioChip& chip, PollSet& poll) {
  if (!cfg_.enabled) return {};
  chip_ = &chip;
  poll_ = &poll;
  auto line = chip.request_edges(cfg_.line.request());
  if (!line) return std::unexpected(std::move(line.error()));
  edges_ = std::move(*line);
  if (cfg_.drive.used()) {
    auto out = chip.request_output(cfg_.drive.request(), /*initial=*/true);
    if (!out) return std::unexpected(std::move(out.error()));
    drive_ = std::move(*out);
  } else {
    drive_ = std::make_unique<SharedLine>(*this);
  }
  control_ = TurnsPinControl(drive_.get(), cfg_.timing);
  return {};
}

void TurnsChannel::close() noexcept {
  if (control_.busy() && drive_) (void)drive_->set(true);  // never leave TURNS low
  control_ = TurnsPinControl();
  edges_.reset();
  shared_out_.reset();
  drive_.reset();
  timer_.close();
  chip_ = nullptr;
  poll_ = nullptr;
}

void TurnsChannel::gpio_error() noexcept {
  ++gpio_errors_;
  flags_ |= hw_flag::kGpioError;
}

void TurnsChannel::arm_timer(std::int64_t now_ns) noexcept {
  const std::int64_t deadline = control_.next_deadline();
  timer_.set_once(deadline != TurnsPinControl::kNever ? std::max<std::int64_t>(deadline - now_ns, 1)
                                                      : 0);
}

std::error_code TurnsChannel::set_shared(bool level) noexcept {
  // Rare action path: the message of a failed request (allocated) is dropped (see header).
  if (!level) {
    if (edges_) poll_->remove(edges_->fd());
    edges_.reset();
    LineRequest req = cfg_.line.request();
    req.open_drain = true;
    auto out = chip_->request_output(req, /*initial=*/false);
    if (!out) {
      gpio_error();
      return out.error().code;
    }
    shared_out_ = std::move(*out);
    return {};
  }
  // Release the open-drain output first: un-requesting alone may leave the pin driven low
  // until the input request switches its direction.
  if (shared_out_) (void)shared_out_->set(true);
  shared_out_.reset();
  if (edges_) return {};
  auto line = chip_->request_edges(cfg_.line.request());
  if (!line) {
    gpio_error();
    return line.error().code;
  }
  edges_ = std::move(*line);
  poll_->add(edges_->fd());
  return {};
}

bool TurnsChannel::observe_carrier(std::int64_t now_ns) noexcept {
  if (!cfg_.enabled || !start_pending_ || cfg_.at_start != TurnsStartAction::kEnableIfNoCarrier) {
    return false;
  }
  if (observe_until_ns_ == 0) {
    observe_until_ns_ =
        now_ns + decoder_.period_ns() * static_cast<std::int64_t>(cfg_.pwm.lost_after_periods +
                                                                  cfg_.pwm.confirm_periods + 2);
  }
  // Watch the carrier on the caller's clock, not on sample times: the first ADC block may take
  // longer than the whole observation window. TURNS edges go straight to the decoder in this
  // phase.
  direct_ = true;
  return true;
}

void TurnsChannel::service(std::int64_t now_ns) noexcept {
  if (!cfg_.enabled) return;
  if (start_pending_) {
    bool fire = false;
    TurnsAction a = TurnsAction::kEnable;
    switch (cfg_.at_start) {
      case TurnsStartAction::kNone:
        start_pending_ = false;
        break;
      case TurnsStartAction::kEnable:
        fire = true;
        break;
      case TurnsStartAction::kResetAndEnable:
        fire = true;
        a = TurnsAction::kResetAndEnable;
        break;
      case TurnsStartAction::kEnableIfNoCarrier:
        // observe_carrier() ran and the caller drained the edges into the decoder.
        decoder_.advance_to(now_ns);
        if (decoder_.count()) {
          direct_ = false;
          start_pending_ = false;
        } else if (now_ns >= observe_until_ns_) {
          fire = true;
        }
        break;
    }
    if (fire) {
      start_pending_ = false;
      direct_ = false;
      if (control_.begin(a, now_ns)) gpio_error();
      decoder_.reset();
      arm_timer(now_ns);
    }
  }
  if (control_.busy()) {
    if (control_.service(now_ns)) gpio_error();
    if (!control_.busy()) {
      decoder_.reset();
      quiet_until_ns_ = control_.last_release_ns() + cfg_.restart_delay.count();
    }
    arm_timer(now_ns);
  }
}

std::error_code TurnsChannel::action(TurnsAction a, std::int64_t now_ns) noexcept {
  if (!cfg_.enabled) return HwErrc::kConfigInvalid;
  if (auto ec = control_.begin(a, now_ns)) return ec;
  decoder_.reset();
  arm_timer(now_ns);
  return {};
}

void TurnsChannel::on_edge(std::int64_t t_ns, bool rising) noexcept {
  if (t_ns >= quiet_until_ns_ && !control_.busy()) decoder_.on_edge(t_ns, rising);
}

void TurnsChannel::count_at(std::int64_t t_ns, TiPins& pins) noexcept {
  if (!cfg_.enabled) return;
  decoder_.advance_to(t_ns);
  const auto c = decoder_.count();
  pins.has_count = c.has_value() && !control_.busy() && t_ns >= quiet_until_ns_;
  pins.count = c.value_or(0);
  if (!pins.has_count) flags_ |= hw_flag::kTurnsInvalid;
}

TurnsState TurnsChannel::state() const noexcept {
  if (!cfg_.enabled) return TurnsState::kDisabled;
  if (control_.busy()) return TurnsState::kDriving;
  return decoder_.state();
}

void TurnsChannel::add_counters(HwCounters& c) const noexcept {
  const auto& s = decoder_.stats();
  c.turns_glitches = s.glitches;
  c.turns_bad_periods = s.bad_periods;
  c.turns_ambiguous = s.ambiguous;
  c.turns_carrier_losses = s.carrier_losses;
  c.edges_lost += s.edges_lost;
  c.turns_pulses = control_.pulses();
  c.gpio_errors += gpio_errors_;
}

std::uint32_t TurnsChannel::take_flags() noexcept {
  return std::exchange(flags_, 0u);
}

}  // namespace agw::gateway::source::hw
