#include "gateway/source/hw/hw_source.hpp"

#include <fmt/format.h>
#include <sys/epoll.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "gateway/source/hw/gpiod_chip.hpp"

namespace agw::gateway::hw {
namespace {

constexpr std::size_t kEdgeScratch = 64;

std::error_code errno_code() noexcept {
  return {errno, std::system_category()};
}

timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

LineRequest make_request(const GpioLineConfig& l) noexcept {
  LineRequest r;
  r.offset = static_cast<unsigned>(l.offset);
  r.active_low = l.active_low;
  r.bias = l.bias;
  return r;
}

}  // namespace

// The TURNS pin as its own drive: pulling low means giving up the edge request and requesting
// the same line as an open-drain output; releasing means the reverse (uAPI v1 allows one
// request per line).
class HwSource::SharedTurnsLine final : public LineOutput {
 public:
  explicit SharedTurnsLine(HwSource& src) noexcept : src_(src) {}
  std::error_code set(bool level) noexcept override { return src_.shared_turns_set(level); }

 private:
  HwSource& src_;
};

HwSource::HwSource(HwSourceConfig cfg, ChipOpener opener)
    : cfg_(std::move(cfg)),
      opener_(opener ? std::move(opener) : ChipOpener(&open_gpiod_chip)),
      name_("hw:" + cfg_.device),
      mapping_(PinMapping::make(cfg_.orientation, cfg_.counter_direction)),
      timeline_(cfg_.edge_queue_capacity),
      decoder_(cfg_.turns.pwm) {}

HwSource::~HwSource() {
  stop();
}

int HwSource::poll_fd() const noexcept {
  return cfg_.capture == CaptureMode::kBuffered ? epoll_fd_ : -1;
}

std::uint32_t HwSource::take_flags() noexcept {
  return std::exchange(flags_, 0u);
}

HwCounters HwSource::hw_counters() const noexcept {
  HwCounters c = hw_;
  const auto& s = decoder_.stats();
  c.turns_glitches = s.glitches;
  c.turns_bad_periods = s.bad_periods;
  c.turns_ambiguous = s.ambiguous;
  c.turns_carrier_losses = s.carrier_losses;
  c.edges_lost += s.edges_lost;
  c.turns_pulses = control_.pulses();
  return c;
}

TurnsState HwSource::turns_state() const noexcept {
  if (!cfg_.turns.enabled) return TurnsState::kDisabled;
  if (control_.busy()) return TurnsState::kDriving;
  return decoder_.state();
}

// ---------------------------------------------------------------------------- start / stop

std::error_code HwSource::start(std::string& what) {
  stop();
  if (auto e = validate_config(cfg_); !e.empty()) {
    what = "hw: config: " + e;
    return HwErrc::kConfigInvalid;
  }
  if (auto ec = iio_.open(cfg_, &what)) {
    stop();
    return ec;
  }
  name_ = fmt::format("hw:{}", iio_.dir_name());
  const std::size_t rec = std::max<std::size_t>(iio_.record_bytes(), 1);
  buf_.assign(rec * (cfg_.read_block_records + 1), std::byte{0});
  scratch_.assign(kEdgeScratch, LineEdge{});
  timeline_ = EdgeTimeline(cfg_.edge_queue_capacity);
  decoder_ = TurnsPwmDecoder(cfg_.turns.pwm);
  rem_ = 0;

  if (auto ec = open_gpio(what)) {
    what = "hw: " + what;
    stop();
    return ec;
  }
  if (auto ec = open_loop_fds(what)) {
    stop();
    return ec;
  }
  if (iio_.fd() >= 0) epoll_add(iio_.fd());

  const double f = cfg_.capture == CaptureMode::kBuffered ? iio_.sampling_frequency_hz()
                                                          : cfg_.sampling_frequency_hz;
  period_ns_ = f > 0.0 ? static_cast<std::int64_t>(std::llround(1e9 / f)) : 0;
  clock_known_ = false;
  has_last_ = false;
  skip_gap_ = true;
  lost_ = false;
  asleep_ = false;
  wake_at_ns_ = 0;
  turns_quiet_until_ns_ = 0;
  start_action_pending_ = cfg_.turns.enabled && cfg_.turns.at_start != TurnsStartAction::kNone;
  turns_direct_ = false;
  observe_until_ns_ = 0;
  started_ = true;
  return {};
}

std::error_code HwSource::open_gpio(std::string& what) {
  const bool any = cfg_.q0.used() || cfg_.sleep.used() || cfg_.turns.enabled;
  if (cfg_.gpio_chip.empty() || !any) return {};
  auto chip = opener_(cfg_.gpio_chip, what);
  if (!chip) return chip.error();
  chip_ = std::move(*chip);

  const std::array<const GpioLineConfig*, 2> q = {&cfg_.q0, &cfg_.q1};
  for (std::size_t i = 0; i < 2; ++i) {
    if (!q[i]->used()) continue;
    const LineRequest req = make_request(*q[i]);
    std::expected<bool, std::error_code> v;
    if (cfg_.latch_mode == LatchMode::kEdges) {
      auto line = chip_->request_edges(req, what);
      if (!line) return line.error();
      q_edges_[i] = std::move(*line);
      v = q_edges_[i]->value();
    } else {
      auto line = chip_->request_input(req, what);
      if (!line) return line.error();
      q_level_[i] = std::move(*line);
      v = q_level_[i]->value();
    }
    if (!v) {
      what = fmt::format("reading Q{} (GPIO line {} of {}) failed: {}", i, req.offset,
                         chip_->name(), std::strerror(v.error().value()));
      return HwErrc::kGpioUnavailable;
    }
    q_state_[i] = *v;
  }
  if (cfg_.turns.enabled) {
    auto line = chip_->request_edges(make_request(cfg_.turns.line), what);
    if (!line) return line.error();
    turns_edges_ = std::move(*line);
    if (cfg_.turns.drive.used()) {
      LineRequest req = make_request(cfg_.turns.drive);
      auto out = chip_->request_output(req, /*initial=*/true, what);
      if (!out) return out.error();
      turns_drive_ = std::move(*out);
    } else {
      turns_drive_ = std::make_unique<SharedTurnsLine>(*this);
    }
    control_ = TurnsPinControl(turns_drive_.get(), cfg_.turns.timing);
  }
  if (cfg_.sleep.used()) {
    auto out = chip_->request_output(make_request(cfg_.sleep), /*initial=*/true, what);  // awake
    if (!out) return out.error();
    sleep_out_ = std::move(*out);
  }
  return {};
}

std::error_code HwSource::open_loop_fds(std::string& what) {
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  watchdog_fd_ = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  pulse_fd_ = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (epoll_fd_ < 0 || watchdog_fd_ < 0 || pulse_fd_ < 0) {
    const auto ec = errno_code();
    what = fmt::format("hw: epoll/timerfd: {}", std::strerror(ec.value()));
    return ec;
  }
  itimerspec its{};
  its.it_value = to_timespec(cfg_.watchdog_interval.count());
  its.it_interval = its.it_value;
  if (::timerfd_settime(watchdog_fd_, 0, &its, nullptr) < 0) {
    const auto ec = errno_code();
    what = fmt::format("hw: timerfd_settime: {}", std::strerror(ec.value()));
    return ec;
  }
  epoll_add(watchdog_fd_);
  epoll_add(pulse_fd_);
  for (auto& q : q_edges_) {
    if (q) epoll_add(q->fd());
  }
  if (turns_edges_) epoll_add(turns_edges_->fd());
  return {};
}

void HwSource::stop() noexcept {
  if (control_.busy() && turns_drive_) (void)turns_drive_->set(true);  // never leave TURNS low
  control_ = TurnsPinControl();
  iio_.close();
  for (auto& q : q_edges_)
    q.reset();
  for (auto& q : q_level_)
    q.reset();
  turns_edges_.reset();
  turns_out_.reset();
  turns_drive_.reset();
  sleep_out_.reset();
  chip_.reset();
  for (int* fd : {&epoll_fd_, &watchdog_fd_, &pulse_fd_}) {
    if (*fd >= 0) ::close(*fd);
    *fd = -1;
  }
  started_ = false;
}

// ---------------------------------------------------------------------------- helpers

void HwSource::epoll_add(int fd) noexcept {
  if (epoll_fd_ < 0 || fd < 0) return;
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = fd;
  (void)::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev);
}

void HwSource::epoll_del(int fd) noexcept {
  if (epoll_fd_ >= 0 && fd >= 0) (void)::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
}

void HwSource::arm_pulse_timer(std::int64_t now_ns) noexcept {
  if (pulse_fd_ < 0) return;
  itimerspec its{};
  const std::int64_t deadline = control_.next_deadline();
  if (deadline != TurnsPinControl::kNever) {
    its.it_value = to_timespec(std::max<std::int64_t>(deadline - now_ns, 1));
  }
  (void)::timerfd_settime(pulse_fd_, 0, &its, nullptr);
}

void HwSource::drain_timers() noexcept {
  std::uint64_t n = 0;
  for (int fd : {watchdog_fd_, pulse_fd_}) {
    if (fd >= 0) (void)!::read(fd, &n, sizeof n);
  }
}

std::error_code HwSource::shared_turns_set(bool level) noexcept {
  std::string what;  // rare action path: allocation accepted (see header)
  if (!level) {
    if (turns_edges_) epoll_del(turns_edges_->fd());
    turns_edges_.reset();
    LineRequest req = make_request(cfg_.turns.line);
    req.open_drain = true;
    auto out = chip_->request_output(req, /*initial=*/false, what);
    if (!out) {
      ++hw_.gpio_errors;
      flags_ |= hw_flag::kGpioError;
      return out.error();
    }
    turns_out_ = std::move(*out);
    return {};
  }
  // Release the open-drain output first: un-requesting alone may leave the pin driven low
  // until the input request switches its direction.
  if (turns_out_) (void)turns_out_->set(true);
  turns_out_.reset();
  if (turns_edges_) return {};
  auto line = chip_->request_edges(make_request(cfg_.turns.line), what);
  if (!line) {
    ++hw_.gpio_errors;
    flags_ |= hw_flag::kGpioError;
    return line.error();
  }
  turns_edges_ = std::move(*line);
  epoll_add(turns_edges_->fd());
  return {};
}

void HwSource::service_turns(std::int64_t now_ns) noexcept {
  if (!cfg_.turns.enabled) return;
  if (start_action_pending_) {
    bool fire = false;
    TurnsAction action = TurnsAction::kEnable;
    switch (cfg_.turns.at_start) {
      case TurnsStartAction::kNone:
        start_action_pending_ = false;
        break;
      case TurnsStartAction::kEnable:
        fire = true;
        break;
      case TurnsStartAction::kResetAndEnable:
        fire = true;
        action = TurnsAction::kResetAndEnable;
        break;
      case TurnsStartAction::kEnableIfNoCarrier:
        if (observe_until_ns_ == 0) {
          observe_until_ns_ =
              now_ns +
              decoder_.period_ns() * static_cast<std::int64_t>(cfg_.turns.pwm.lost_after_periods +
                                                               cfg_.turns.pwm.confirm_periods + 2);
        }
        // Watch the carrier on the caller's clock, not on sample times: the first ADC block may
        // take longer than the whole observation window. TURNS edges go straight to the
        // decoder in this phase (turns_direct_).
        turns_direct_ = true;
        drain_gpio();
        decoder_.advance_to(now_ns);
        if (decoder_.count()) {
          turns_direct_ = false;
          start_action_pending_ = false;
        } else if (now_ns >= observe_until_ns_) {
          fire = true;
        }
        break;
    }
    if (fire) {
      start_action_pending_ = false;
      turns_direct_ = false;
      if (control_.begin(action, now_ns)) {
        ++hw_.gpio_errors;
        flags_ |= hw_flag::kGpioError;
      }
      decoder_.reset();
      arm_pulse_timer(now_ns);
    }
  }
  if (control_.busy()) {
    if (control_.service(now_ns)) {
      ++hw_.gpio_errors;
      flags_ |= hw_flag::kGpioError;
    }
    if (!control_.busy()) {
      decoder_.reset();
      turns_quiet_until_ns_ = control_.last_release_ns() + cfg_.turns.restart_delay.count();
    }
    arm_pulse_timer(now_ns);
  }
}

void HwSource::apply_edge(const TimedEdge& e) noexcept {
  if (e.role == LineRole::kTurns) {
    if (e.t_ns >= turns_quiet_until_ns_ && !control_.busy()) decoder_.on_edge(e.t_ns, e.rising);
    return;
  }
  const auto i = static_cast<std::size_t>(e.role);
  if (q_state_[i] == e.rising) {
    ++hw_.edges_lost;
    flags_ |= hw_flag::kEdgesLost;
  }
  q_state_[i] = e.rising;
}

void HwSource::drain_gpio() noexcept {
  const std::array<std::pair<EdgeEventSource*, LineRole>, 3> src = {
      {{q_edges_[0].get(), LineRole::kQ0},
       {q_edges_[1].get(), LineRole::kQ1},
       {turns_edges_.get(), LineRole::kTurns}}};
  for (const auto& [line, role] : src) {
    if (line == nullptr) continue;
    for (;;) {
      auto n = line->read_events(scratch_);
      if (!n) {
        ++hw_.gpio_errors;
        flags_ |= hw_flag::kGpioError;
        break;
      }
      for (std::size_t k = 0; k < *n; ++k) {
        ++hw_.edges;
        const TimedEdge e{scratch_[k].t_ns, role, scratch_[k].rising};
        if (lost_ || (turns_direct_ && role == LineRole::kTurns)) {
          apply_edge(e);  // no samples to merge with (ADC gone), or watching the carrier
        } else if (has_last_ && e.t_ns <= last_t_ns_) {
          ++hw_.late_edges;
          flags_ |= hw_flag::kLateEdge;
          apply_edge(e);
        } else {
          TimedEdge evicted{};
          if (timeline_.push(e, evicted)) {
            ++hw_.edge_queue_overflows;
            apply_edge(evicted);
          }
        }
      }
      if (*n < scratch_.size()) break;
    }
  }
}

void HwSource::read_levels() noexcept {
  for (std::size_t i = 0; i < 2; ++i) {
    if (!q_level_[i]) continue;
    auto v = q_level_[i]->value();
    if (!v) {
      ++hw_.gpio_errors;
      flags_ |= hw_flag::kGpioError;
      continue;
    }
    q_state_[i] = *v;
  }
}

std::error_code HwSource::lose(std::int64_t now_ns, std::error_code why) noexcept {
  epoll_del(iio_.fd());
  iio_.close();
  rem_ = 0;
  lost_ = true;
  skip_gap_ = true;
  next_reconnect_ns_ = now_ns + cfg_.reconnect_interval.count();
  ++counters_.read_errors;
  flags_ |= hw_flag::kDeviceLost;
  // Edges queued for samples that will never come: apply them now.
  timeline_.pop_until(std::numeric_limits<std::int64_t>::max(),
                      [this](const TimedEdge& e) { apply_edge(e); });
  return why;
}

bool HwSource::try_reconnect(std::int64_t now_ns) noexcept {
  if (now_ns < next_reconnect_ns_) return false;
  ++hw_.reconnect_attempts;
  next_reconnect_ns_ = now_ns + cfg_.reconnect_interval.count();
  if (iio_.open(cfg_, nullptr)) return false;
  if (iio_.record_bytes() * (cfg_.read_block_records + 1) > buf_.size()) {
    // A different layout than at start() (another driver?) would need a bigger buffer; refuse
    // rather than allocate here.
    iio_.close();
    return false;
  }
  epoll_add(iio_.fd());
  lost_ = false;
  rem_ = 0;
  last_data_ns_ = now_ns;
  next_poll_ns_ = now_ns;
  ++counters_.reconnects;
  flags_ |= hw_flag::kReconnected;
  return true;
}

bool HwSource::finish_sample(std::int64_t t_ns, TiPins& pins, calib::Sample& out) noexcept {
  timeline_.pop_until(t_ns, [this](const TimedEdge& e) { apply_edge(e); });
  if (cfg_.turns.enabled) {
    decoder_.advance_to(t_ns);
    const auto c = decoder_.count();
    pins.has_count = c.has_value() && !control_.busy() && t_ns >= turns_quiet_until_ns_;
    pins.count = c.value_or(0);
    if (!pins.has_count) flags_ |= hw_flag::kTurnsInvalid;
  }
  pins.q0 = q_state_[0];
  pins.q1 = q_state_[1];
  has_last_ = true;
  last_t_ns_ = t_ns;
  if (asleep_ || t_ns < wake_at_ns_) {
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
  if (!started_) return std::unexpected(make_error_code(SourceErrc::kNotStarted));
  if (!clock_known_) {
    clock_known_ = true;
    last_data_ns_ = now_ns;
    next_poll_ns_ = now_ns;
  }
  drain_timers();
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
  read_levels();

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
  read_levels();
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
  if (!started_) return SourceErrc::kNotStarted;
  if (!cfg_.turns.enabled) return HwErrc::kConfigInvalid;
  if (auto ec = control_.begin(a, now_ns)) return ec;
  decoder_.reset();
  arm_pulse_timer(now_ns);
  return {};
}

std::error_code HwSource::set_sleep(bool asleep, std::int64_t now_ns) noexcept {
  if (!started_) return SourceErrc::kNotStarted;
  if (!sleep_out_) return HwErrc::kConfigInvalid;
  if (auto ec = sleep_out_->set(!asleep)) {  // SLEEP is active low at the sensor
    ++hw_.gpio_errors;
    flags_ |= hw_flag::kGpioError;
    return ec;
  }
  if (asleep_ && !asleep) wake_at_ns_ = now_ns + cfg_.wake_settle.count();
  asleep_ = asleep;
  return {};
}

}  // namespace agw::gateway::hw
