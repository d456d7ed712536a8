#include "gateway/source/hw/turns_decoder.hpp"

#include <fmt/format.h>

#include <cmath>

namespace agw::gateway::source::hw {

std::string TurnsPwmDecoder::validate(const TurnsPwmConfig& c) {
  if (!(c.carrier_hz > 0.0)) return fmt::format("carrier_hz must be > 0 (is {})", c.carrier_hz);
  if (!(c.period_tolerance > 0.0 && c.period_tolerance < 0.9)) {
    return fmt::format("period_tolerance must be in (0, 0.9) (is {})", c.period_tolerance);
  }
  if (!(c.duty_per_count != 0.0) || !std::isfinite(c.duty_per_count)) {
    return "duty_per_count must be finite and non-zero";
  }
  const double lo = c.duty_at_zero + c.duty_per_count * kMinCount;
  const double hi = c.duty_at_zero + c.duty_per_count * kMaxCount;
  if (std::min(lo, hi) <= 0.0 || std::max(lo, hi) >= 1.0) {
    return fmt::format(
        "duty_at_zero {} and duty_per_count {} map the 11-bit range to duties {:.4f} … {:.4f}; "
        "they must stay inside (0, 1), or the extreme counts have no edges",
        c.duty_at_zero, c.duty_per_count, lo, hi);
  }
  if (c.min_pulse_ns < 0) return "min_pulse_ns must be ≥ 0";
  const double min_high_ns = std::min(lo, 1.0 - hi) * 1e9 / c.carrier_hz;
  if (static_cast<double>(c.min_pulse_ns) >= min_high_ns) {
    return fmt::format("min_pulse_ns {} would remove the shortest real pulse ({:.0f} ns)",
                       c.min_pulse_ns, min_high_ns);
  }
  if (c.average_periods < 1 || c.average_periods > kMaxAveragePeriods) {
    return fmt::format("average_periods must be in 1…{} (is {})", kMaxAveragePeriods,
                       c.average_periods);
  }
  if (c.confirm_periods < 1) return "confirm_periods must be ≥ 1";
  if (c.lost_after_periods < 2) return "lost_after_periods must be ≥ 2";
  if (!(c.max_fraction > 0.0 && c.max_fraction < 0.5)) return "max_fraction must be in (0, 0.5)";
  return {};
}

TurnsPwmDecoder::TurnsPwmDecoder(const TurnsPwmConfig& c) noexcept
    : cfg_(c),
      nominal_ns_(static_cast<std::int64_t>(std::llround(1e9 / c.carrier_hz))),
      lost_ns_(nominal_ns_ * static_cast<std::int64_t>(c.lost_after_periods)) {
  if (cfg_.average_periods < 1) cfg_.average_periods = 1;
  if (cfg_.average_periods > kMaxAveragePeriods) cfg_.average_periods = kMaxAveragePeriods;
}

void TurnsPwmDecoder::reset() noexcept {
  const Stats keep = stats_;
  *this = TurnsPwmDecoder(cfg_);
  stats_ = keep;
}

TurnsState TurnsPwmDecoder::state() const noexcept {
  if (published_) return TurnsState::kValid;
  return lost_ ? TurnsState::kCarrierLost : TurnsState::kWaitingCarrier;
}

void TurnsPwmDecoder::on_edge(std::int64_t t_ns, bool rising) noexcept {
  if (has_pending_) {
    if (t_ns - pending_t_ < cfg_.min_pulse_ns) {
      // A spike: this edge undoes the pending one. Drop both.
      has_pending_ = false;
      ++stats_.glitches;
      return;
    }
    commit(pending_t_, pending_rising_);
  }
  has_pending_ = true;
  pending_t_ = t_ns;
  pending_rising_ = rising;
}

void TurnsPwmDecoder::advance_to(std::int64_t t_ns) noexcept {
  if (has_pending_ && t_ns - pending_t_ >= cfg_.min_pulse_ns) {
    has_pending_ = false;
    commit(pending_t_, pending_rising_);
  }
  if (published_ && t_ns - last_good_t_ > lost_ns_) lose();
}

void TurnsPwmDecoder::lose() noexcept {
  if (published_) ++stats_.carrier_losses;
  published_ = false;
  lost_ = true;
  run_ = 0;
  duty_n_ = 0;
  duty_head_ = 0;
}

void TurnsPwmDecoder::commit(std::int64_t t_ns, bool rising) noexcept {
  // After a silence longer than the loss timeout the old edges are no reference any more.
  if (any_edge_ && t_ns - last_edge_t_ > lost_ns_) {
    if (published_) lose();
    have_rise_ = have_fall_ = false;
    duty_n_ = duty_head_ = 0;
    run_ = 0;
  }
  any_edge_ = true;
  last_edge_t_ = t_ns;

  if (level_known_ && rising == level_) {
    // Same direction twice: an edge in between was lost (kernel queue full, or a spike
    // shorter than the GPIO hardware could see). Restart the period measurement.
    ++stats_.edges_lost;
    have_rise_ = rising;
    have_fall_ = false;
    rise_t_ = t_ns;
    level_ = rising;
    return;
  }
  level_known_ = true;
  level_ = rising;
  if (rising) {
    if (have_rise_ && have_fall_) period_done(t_ns - rise_t_, fall_t_ - rise_t_, t_ns);
    have_rise_ = true;
    have_fall_ = false;
    rise_t_ = t_ns;
  } else if (have_rise_) {
    have_fall_ = true;
    fall_t_ = t_ns;
  }
}

void TurnsPwmDecoder::period_done(std::int64_t period_ns, std::int64_t high_ns,
                                  std::int64_t end_ns) noexcept {
  const double nominal = static_cast<double>(nominal_ns_);
  if (std::abs(static_cast<double>(period_ns) - nominal) > cfg_.period_tolerance * nominal) {
    ++stats_.bad_periods;
    return;
  }
  const double duty = static_cast<double>(high_ns) / static_cast<double>(period_ns);
  const double c = (duty - cfg_.duty_at_zero) / cfg_.duty_per_count;
  if (c < kMinCount - 0.5 || c > kMaxCount + 0.5) {
    ++stats_.bad_periods;
    return;
  }
  ++stats_.periods;
  last_good_t_ = end_ns;

  duty_[duty_head_] = duty;
  duty_head_ = (duty_head_ + 1) % cfg_.average_periods;
  if (duty_n_ < cfg_.average_periods) ++duty_n_;
  // Only a full window counts: one period alone is far too noisy (see the file comment).
  if (duty_n_ < cfg_.average_periods) return;
  double sum = 0.0;
  for (unsigned i = 0; i < duty_n_; ++i)
    sum += duty_[i];
  const double mean_count = (sum / duty_n_ - cfg_.duty_at_zero) / cfg_.duty_per_count;
  const double rounded = std::nearbyint(mean_count);
  if (std::abs(mean_count - rounded) > cfg_.max_fraction) {
    ++stats_.ambiguous;
    run_ = 0;
    return;
  }
  auto k = static_cast<std::int32_t>(rounded);
  if (k < kMinCount) k = kMinCount;
  if (k > kMaxCount) k = kMaxCount;
  if (run_ > 0 && k == candidate_) {
    ++run_;
  } else {
    candidate_ = k;
    run_ = 1;
  }
  if (run_ >= cfg_.confirm_periods) {
    count_ = candidate_;
    published_ = true;
    lost_ = false;
  }
}

}  // namespace agw::gateway::source::hw
