#include "gateway/source/hw/hw_source.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <utility>

#include "gateway/source/hw/gpiod_chip.hpp"

namespace agw::gateway::source::hw {
namespace {

std::error_code errno_code() noexcept {
  return {errno, std::system_category()};
}

}  // namespace

HwSource::HwSource(HwSourceConfig cfg, ChipOpener opener)
    : cfg_(std::move(cfg)),
      opener_(opener ? std::move(opener) : ChipOpener(&open_gpiod_chip)),
      name_("hw:" + cfg_.device),
      mapping_(PinMapping::make(cfg_.orientation, cfg_.counter_direction)),
      inputs_(cfg_.edge_queue_capacity),
      turns_(cfg_.turns) {}

HwSource::~HwSource() {
  stop();
}

int HwSource::poll_fd() const noexcept {
  return cfg_.capture == CaptureMode::kBuffered ? poll_.fd() : -1;
}

std::uint32_t HwSource::take_flags() noexcept {
  return std::exchange(flags_, 0u) | inputs_.take_flags() | turns_.take_flags() |
         sleep_.take_flags();
}

HwCounters HwSource::hw_counters() const noexcept {
  HwCounters c = hw_;
  inputs_.add_counters(c);
  turns_.add_counters(c);
  sleep_.add_counters(c);
  return c;
}

TurnsState HwSource::turns_state() const noexcept {
  return turns_.state();
}

// ---------------------------------------------------------------------------- start / stop

std::expected<void, SourceError> HwSource::start() {
  stop();
  if (auto e = validate_config(cfg_); !e.empty()) {
    return std::unexpected(
        SourceError{make_error_code(HwErrc::kConfigInvalid), "hw: config: " + e});
  }
  if (auto opened = iio_.open(cfg_); !opened) {
    stop();
    return opened;
  }
  name_ = fmt::format("hw:{}", iio_.dir_name());
  const std::size_t rec = std::max<std::size_t>(iio_.record_bytes(), 1);
  buf_.assign(rec * (cfg_.read_block_records + 1), std::byte{0});
  inputs_.reset(cfg_.edge_queue_capacity);
  turns_.reset();
  rem_ = 0;

  if (auto opened = open_gpio(); !opened) {
    opened.error().message = "hw: " + opened.error().message;
    stop();
    return opened;
  }
  if (auto opened = open_loop_fds(); !opened) {
    stop();
    return opened;
  }
  poll_.add(iio_.fd());

  const double f = cfg_.capture == CaptureMode::kBuffered ? iio_.sampling_frequency_hz()
                                                          : cfg_.sampling_frequency_hz;
  period_ns_ = f > 0.0 ? static_cast<std::int64_t>(std::llround(1e9 / f)) : 0;
  clock_known_ = false;
  has_last_ = false;
  skip_gap_ = true;
  lost_ = false;
  sleep_.reset();
  started_ = true;
  return {};
}

std::expected<void, SourceError> HwSource::open_gpio() {
  const bool any = cfg_.q0.used() || cfg_.sleep.used() || cfg_.turns.enabled;
  if (cfg_.gpio_chip.empty() || !any) return {};
  auto chip = opener_(cfg_.gpio_chip);
  if (!chip) return std::unexpected(std::move(chip.error()));
  chip_ = std::move(*chip);
  if (auto opened = inputs_.open(*chip_, cfg_); !opened) return opened;
  if (auto opened = turns_.open(*chip_, poll_); !opened) return opened;
  return sleep_.open(*chip_, cfg_.sleep);
}

std::expected<void, SourceError> HwSource::open_loop_fds() {
  const bool polled = poll_.open();
  const bool watched = watchdog_.open();
  const bool timed = turns_.open_timer();
  if (!polled || !watched || !timed) {
    const auto ec = errno_code();
    return std::unexpected(
        SourceError{ec, fmt::format("hw: epoll/timerfd: {}", std::strerror(ec.value()))});
  }
  if (!watchdog_.set_periodic(cfg_.watchdog_interval.count())) {
    const auto ec = errno_code();
    return std::unexpected(
        SourceError{ec, fmt::format("hw: timerfd_settime: {}", std::strerror(ec.value()))});
  }
  poll_.add(watchdog_.fd());
  poll_.add(turns_.timer_fd());
  inputs_.watch(poll_);
  if (turns_.edges() != nullptr) poll_.add(turns_.edges()->fd());
  return {};
}

void HwSource::stop() noexcept {
  turns_.close();  // first: never leave TURNS pulled low
  iio_.close();
  inputs_.close();
  sleep_.close();
  chip_.reset();
  poll_.close();
  watchdog_.close();
  started_ = false;
}

// ---------------------------------------------------------------------------- helpers

void HwSource::service_turns(std::int64_t now_ns) noexcept {
  if (turns_.observe_carrier(now_ns)) drain_gpio();
  turns_.service(now_ns);
}

void HwSource::drain_gpio() noexcept {
  inputs_.drain(turns_, lost_, has_last_, last_t_ns_);
}

std::error_code HwSource::lose(std::int64_t now_ns, std::error_code why) noexcept {
  poll_.remove(iio_.fd());
  iio_.close();
  rem_ = 0;
  lost_ = true;
  skip_gap_ = true;
  next_reconnect_ns_ = now_ns + cfg_.reconnect_interval.count();
  ++counters_.read_errors;
  flags_ |= hw_flag::kDeviceLost;
  // Edges queued for samples that will never come: apply them now.
  inputs_.apply_all(turns_);
  return why;
}

bool HwSource::try_reconnect(std::int64_t now_ns) noexcept {
  if (now_ns < next_reconnect_ns_) return false;
  ++hw_.reconnect_attempts;
  next_reconnect_ns_ = now_ns + cfg_.reconnect_interval.count();
  if (iio_.reopen(cfg_)) return false;
  if (iio_.record_bytes() * (cfg_.read_block_records + 1) > buf_.size()) {
    // A different layout than at start() (another driver?) would need a bigger buffer; refuse
    // rather than allocate here.
    iio_.close();
    return false;
  }
  poll_.add(iio_.fd());
  lost_ = false;
  rem_ = 0;
  last_data_ns_ = now_ns;
  next_poll_ns_ = now_ns;
  ++counters_.reconnects;
  flags_ |= hw_flag::kReconnected;
  return true;
}

bool HwSource::finish_sample(std::int64_t t_ns, TiPins& pins, calib::Sample& out) noexcept {
  inputs_.apply_until(t_ns, turns_);
  turns_.count_at(t_ns, pins);
  pins.q0 = inputs_.q0();
  pins.q1 = inputs_.q1();
  has_last_ = true;
  last_t_ns_ = t_ns;
  if (sleep_.drops(t_ns)) {
    ++hw_.dropped_asleep;
    return false;
  }
  mapping_.apply(pins, out);
  out.t_s = static_cast<double>(t_ns) * 1e-9;
  return true;
}

// ---------------------------------------------------------------------------- read

std::expected<std::size_t, std::error_code> HwSource::read(std::span<calib::Sample> out,
                                                           std::int64_t now_ns) noexcept {
  if (!started_) return std::unexpected(make_error_code(source::SourceErrc::kNotStarted));
  if (!clock_known_) {
    clock_known_ = true;
    last_data_ns_ = now_ns;
    next_poll_ns_ = now_ns;
  }
  watchdog_.drain();
  turns_.drain_timer();
  service_turns(now_ns);
  if (lost_ && !try_reconnect(now_ns)) {
    drain_gpio();
    return std::unexpected(make_error_code(HwErrc::kDeviceLost));
  }
  return cfg_.capture == CaptureMode::kBuffered ? read_buffered(out, now_ns)
                                                : read_polled(out, now_ns);
}

std::expected<std::size_t, std::error_code> HwSource::read_buffered(std::span<calib::Sample> out,
                                                                    std::int64_t now_ns) noexcept {
  const std::size_t rec = iio_.record_bytes();
  const std::size_t max_records = std::min<std::size_t>(out.size(), cfg_.read_block_records);
  std::size_t got = 0;
  const bool reading = max_records > 0 && max_records * rec > rem_;
  if (reading) {
    const ssize_t n = ::read(iio_.fd(), buf_.data() + rem_, max_records * rec - rem_);
    if (n < 0) {
      const int e = errno;
      if (e == EOVERFLOW) {
        // Some buffer implementations report a lost scan this way; the data that follows is
        // fine. The timestamp gap (when there is one) counts the samples; count the event here.
        ++hw_.eoverflow;
        ++counters_.overruns;
        flags_ |= hw_flag::kOverrun;
      } else if (e != EAGAIN && e != EWOULDBLOCK && e != EINTR) {
        drain_gpio();
        return std::unexpected(lose(now_ns, make_error_code(HwErrc::kDeviceLost)));
      }
    } else {
      got = static_cast<std::size_t>(n);
    }
  }
  if (got > 0) {
    last_data_ns_ = now_ns;
  } else if (reading && now_ns - last_data_ns_ > cfg_.data_timeout.count()) {
    drain_gpio();
    const HwErrc why = iio_.present() ? HwErrc::kDataTimeout : HwErrc::kDeviceLost;
    return std::unexpected(lose(now_ns, make_error_code(why)));
  }
  // GPIO after the ADC: an edge before a record's sample time is already queued by the kernel
  // when that record can be read (edges are stamped in the interrupt handler).
  drain_gpio();
  inputs_.read_levels();

  const std::size_t total = rem_ + got;
  const std::size_t records = total / rec;
  const std::size_t left = total % rec;
  if (got > 0 && left != 0) {
    ++counters_.short_reads;
    flags_ |= hw_flag::kShortRead;
  }
  std::size_t k = 0;
  for (std::size_t i = 0; i < records; ++i) {
    const std::byte* p = buf_.data() + i * rec;
    std::int64_t t;
    if (iio_.has_timestamp()) {
      t = iio_.timestamp_ns(p);
      if (has_last_ && t <= last_t_ns_) {
        ++hw_.bad_timestamps;
        flags_ |= hw_flag::kBadTimestamp;
        continue;
      }
      if (has_last_ && !skip_gap_ && period_ns_ > 0 &&
          static_cast<double>(t - last_t_ns_) >
              cfg_.overrun_gap_factor * static_cast<double>(period_ns_)) {
        const auto lost =
            std::llround(static_cast<double>(t - last_t_ns_) / static_cast<double>(period_ns_)) - 1;
        if (lost > 0) {
          counters_.overruns += static_cast<std::uint64_t>(lost);
          ++hw_.timestamp_gaps;
          flags_ |= hw_flag::kOverrun;
        }
      }
    } else {
      // No timestamp channel: the newest record is "now", older ones a period apart.
      t = now_ns - static_cast<std::int64_t>(records - 1 - i) * period_ns_;
      if (has_last_ && t <= last_t_ns_) t = last_t_ns_ + 1;
    }
    skip_gap_ = false;
    TiPins pins;
    pins.sin_p = iio_.volts(PinRole::kSinP, p);
    pins.sin_n = iio_.volts(PinRole::kSinN, p);
    pins.cos_p = iio_.volts(PinRole::kCosP, p);
    pins.cos_n = iio_.volts(PinRole::kCosN, p);
    if (finish_sample(t, pins, out[k])) ++k;
  }
  if (left > 0) std::memmove(buf_.data(), buf_.data() + records * rec, left);
  rem_ = left;
  counters_.samples += k;
  return k;
}

std::expected<std::size_t, std::error_code> HwSource::read_polled(std::span<calib::Sample> out,
                                                                  std::int64_t now_ns) noexcept {
  drain_gpio();
  inputs_.read_levels();
  if (out.empty()) return 0;
  if (period_ns_ > 0) {
    if (now_ns < next_poll_ns_) return 0;
    const std::int64_t missed = (now_ns - next_poll_ns_) / period_ns_;
    if (missed > 0 && has_last_) {
      counters_.overruns += static_cast<std::uint64_t>(missed);
      flags_ |= hw_flag::kOverrun;
    }
    next_poll_ns_ += (missed + 1) * period_ns_;
  }
  TiPins pins;
  const std::array<std::pair<PinRole, double*>, 4> roles = {{{PinRole::kSinP, &pins.sin_p},
                                                             {PinRole::kSinN, &pins.sin_n},
                                                             {PinRole::kCosP, &pins.cos_p},
                                                             {PinRole::kCosN, &pins.cos_n}}};
  for (const auto& [role, dst] : roles) {
    auto v = iio_.read_raw_volts(role);
    if (!v) return std::unexpected(lose(now_ns, make_error_code(HwErrc::kDeviceLost)));
    *dst = *v;
  }
  std::int64_t t = now_ns;
  if (has_last_ && t <= last_t_ns_) t = last_t_ns_ + 1;
  const std::size_t k = finish_sample(t, pins, out[0]) ? 1 : 0;
  counters_.samples += k;
  return k;
}

// ---------------------------------------------------------------------------- actions

std::error_code HwSource::turns_action(TurnsAction a, std::int64_t now_ns) noexcept {
  if (!started_) return source::SourceErrc::kNotStarted;
  return turns_.action(a, now_ns);
}

std::error_code HwSource::set_sleep(bool asleep, std::int64_t now_ns) noexcept {
  if (!started_) return source::SourceErrc::kNotStarted;
  return sleep_.set(asleep, now_ns, cfg_.wake_settle.count());
}

}  // namespace agw::gateway::source::hw
