// gateway/loop/src/event_loop.cpp — see event_loop.hpp for the contract.
#include "gateway/loop/event_loop.hpp"

#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <ctime>

#include "common/clock.hpp"

namespace agw::gateway::loop {
namespace {

std::error_code last_errno() noexcept {
  return {errno, std::system_category()};
}

timespec to_timespec(Duration d) noexcept {
  const auto ns = d.count();
  return timespec{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
}

void close_fd(int& fd) noexcept {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

constexpr std::uint64_t kIndexMask = 0xFFFF'FFFFu;

}  // namespace

std::expected<std::unique_ptr<EventLoop>, std::error_code> EventLoop::create() {
  std::unique_ptr<EventLoop> loop(new EventLoop());
  sigemptyset(&loop->handled_);
  sigemptyset(&loop->saved_mask_);
  loop->epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  if (loop->epoll_fd_ < 0) return std::unexpected(last_errno());
  loop->wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (loop->wake_fd_ < 0) return std::unexpected(last_errno());
  if (const auto wake = loop->make_entry(Kind::kWake, loop->wake_fd_, EPOLLIN); !wake) {
    return std::unexpected(wake.error());
  }
  return loop;
}

EventLoop::~EventLoop() {
  for (auto& e : entries_) {
    if (e.kind == Kind::kTimer || e.kind == Kind::kSignal) close_fd(e.fd);
  }
  close_fd(wake_fd_);
  close_fd(epoll_fd_);
  if (signal_mask_saved_) {
    // The signalfd is gone; signals still pending (and unread) are delivered with their
    // default action when the mask is restored — the process asked to terminate anyway.
    ::pthread_sigmask(SIG_SETMASK, &saved_mask_, nullptr);
  }
}

std::expected<EntryId, std::error_code> EventLoop::make_entry(Kind kind, int fd,
                                                              std::uint32_t events) {
  std::size_t index = 0;
  if (!free_slots_.empty()) {
    index = static_cast<std::size_t>(free_slots_.back());
    free_slots_.pop_back();
  } else {
    if (entries_.size() >= kIndexMask) {
      return std::unexpected(std::make_error_code(std::errc::too_many_files_open));
    }
    entries_.emplace_back();
    index = entries_.size() - 1;
  }
  Entry& e = entries_[index];
  const EntryId id{(static_cast<std::uint64_t>(e.generation) << 32) | (index + 1)};
  epoll_event ev{};
  ev.events = events;
  ev.data.u64 = id.value;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    const std::error_code failed = last_errno();
    free_slots_.push_back(static_cast<int>(index));
    return std::unexpected(failed);
  }
  e.kind = kind;
  e.fd = fd;
  e.zombie = false;
  e.stats = {};
  e.first_ns = 0;
  e.period = Duration{0};
  e.armed_expirations = 0;
  e.read_after = false;
  e.read_done = false;
  return id;
}

EventLoop::Entry* EventLoop::lookup(EntryId id) noexcept {
  const std::uint64_t low = id.value & kIndexMask;
  if (low == 0 || low > entries_.size()) return nullptr;
  Entry& e = entries_[static_cast<std::size_t>(low - 1)];
  if (e.kind == Kind::kFree || e.zombie || e.generation != (id.value >> 32)) return nullptr;
  return &e;
}

const EventLoop::Entry* EventLoop::lookup(EntryId id) const noexcept {
  return const_cast<EventLoop*>(this)->lookup(id);  // NOLINT: same lookup, read-only use
}

std::expected<EntryId, std::error_code> EventLoop::add_fd(int fd, std::uint32_t events,
                                                          FdCallback callback) {
  if (fd < 0 || !callback)
    return std::unexpected(std::make_error_code(std::errc::invalid_argument));
  const auto id = make_entry(Kind::kFd, fd, events);
  if (id) lookup(*id)->on_fd = std::move(callback);
  return id;
}

std::error_code EventLoop::modify_fd(EntryId id, std::uint32_t events) {
  Entry* e = lookup(id);
  if (e == nullptr || e->kind != Kind::kFd)
    return std::make_error_code(std::errc::invalid_argument);
  epoll_event ev{};
  ev.events = events;
  ev.data.u64 = id.value;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, e->fd, &ev) != 0) return last_errno();
  return {};
}

std::expected<EntryId, std::error_code> EventLoop::add_timer(TimerCallback callback) {
  if (!callback) return std::unexpected(std::make_error_code(std::errc::invalid_argument));
  const int fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (fd < 0) return std::unexpected(last_errno());
  const auto id = make_entry(Kind::kTimer, fd, EPOLLIN);
  if (!id) {
    ::close(fd);
    return id;
  }
  lookup(*id)->on_timer = std::move(callback);
  return id;
}

std::expected<EntryId, std::error_code> EventLoop::add_periodic(Duration period,
                                                                TimerCallback callback) {
  if (period <= Duration::zero()) {
    return std::unexpected(std::make_error_code(std::errc::invalid_argument));
  }
  const auto id = add_timer(std::move(callback));
  if (!id) return id;
  if (const auto ec = arm_periodic(*id, common::monotonic_ns() + period.count(), period); ec) {
    remove(*id);
    return std::unexpected(ec);
  }
  return id;
}

std::expected<EntryId, std::error_code> EventLoop::add_periodic_read_after(Duration period,
                                                                           TimerCallback callback) {
  const auto id = add_periodic(period, std::move(callback));
  if (id) lookup(*id)->read_after = true;
  return id;
}

std::uint64_t EventLoop::read_timer(EntryId timer) noexcept {
  Entry* e = lookup(timer);
  if (e == nullptr || e->kind != Kind::kTimer) return 0;
  e->read_done = true;
  return take_expirations(*e);
}

std::uint64_t EventLoop::take_expirations(Entry& e) noexcept {
  std::uint64_t expirations = 0;
  // EAGAIN: re-armed or disarmed after epoll reported it; nothing is due.
  ++counters_.fd_reads;
  if (::read(e.fd, &expirations, sizeof expirations) != sizeof expirations) return 0;
  if (expirations == 0) return 0;
  e.armed_expirations += expirations;
  if (e.first_ns != 0) {
    const auto k = static_cast<std::int64_t>(e.armed_expirations - 1);
    e.stats.last_deadline_ns = e.first_ns + e.period.count() * k;
  }
  e.stats.expirations += expirations;
  e.stats.missed += expirations - 1;
  counters_.missed_ticks += expirations - 1;
  return expirations;
}

std::expected<EntryId, std::error_code> EventLoop::add_oneshot(Duration delay,
                                                               TimerCallback callback) {
  const auto id = add_timer(std::move(callback));
  if (!id) return id;
  if (const auto ec = arm_after(*id, delay); ec) {
    remove(*id);
    return std::unexpected(ec);
  }
  return id;
}

std::error_code EventLoop::arm_periodic(EntryId timer, std::int64_t first_ns, Duration period) {
  Entry* e = lookup(timer);
  if (e == nullptr || e->kind != Kind::kTimer || period <= Duration::zero()) {
    return std::make_error_code(std::errc::invalid_argument);
  }
  // it_value == 0 would disarm; any real deadline is after boot, so clamp to 1 ns.
  const Duration since_boot{std::max<std::int64_t>(first_ns, 1)};
  const itimerspec spec{to_timespec(period), to_timespec(since_boot)};
  if (::timerfd_settime(e->fd, TFD_TIMER_ABSTIME, &spec, nullptr) != 0) return last_errno();
  e->first_ns = since_boot.count();
  e->period = period;
  e->armed_expirations = 0;
  return {};
}

std::error_code EventLoop::arm_at(EntryId timer, std::int64_t deadline_ns) {
  Entry* e = lookup(timer);
  if (e == nullptr || e->kind != Kind::kTimer) {
    return std::make_error_code(std::errc::invalid_argument);
  }
  const Duration since_boot{std::max<std::int64_t>(deadline_ns, 1)};
  const itimerspec spec{timespec{0, 0}, to_timespec(since_boot)};
  if (::timerfd_settime(e->fd, TFD_TIMER_ABSTIME, &spec, nullptr) != 0) return last_errno();
  e->first_ns = since_boot.count();
  e->period = Duration{0};
  e->armed_expirations = 0;
  return {};
}

std::error_code EventLoop::arm_after(EntryId timer, Duration delay) {
  Entry* e = lookup(timer);
  if (e == nullptr || e->kind != Kind::kTimer) {
    return std::make_error_code(std::errc::invalid_argument);
  }
  const itimerspec spec{timespec{0, 0}, to_timespec(std::max(delay, Duration{1}))};
  if (::timerfd_settime(e->fd, 0, &spec, nullptr) != 0) return last_errno();
  e->first_ns = 0;  // relative: the deadline is not known without a clock read
  e->period = Duration{0};
  e->armed_expirations = 0;
  return {};
}

std::error_code EventLoop::disarm(EntryId timer) {
  Entry* e = lookup(timer);
  if (e == nullptr || e->kind != Kind::kTimer) {
    return std::make_error_code(std::errc::invalid_argument);
  }
  const itimerspec spec{};
  if (::timerfd_settime(e->fd, 0, &spec, nullptr) != 0) return last_errno();
  return {};
}

TimerStats EventLoop::timer_stats(EntryId timer) const noexcept {
  const Entry* e = lookup(timer);
  if (e == nullptr || e->kind != Kind::kTimer) return {};
  return e->stats;
}

std::error_code EventLoop::handle_signals(std::initializer_list<int> signals,
                                          SignalCallback callback) {
  if (!callback) return std::make_error_code(std::errc::invalid_argument);
  sigset_t added;
  sigemptyset(&added);
  for (const int s : signals) {
    if (s <= 0 || s >= static_cast<int>(signal_callbacks_.size()) || s == SIGKILL || s == SIGSTOP) {
      return std::make_error_code(std::errc::invalid_argument);
    }
    sigaddset(&added, s);
  }
  if (const int rc =
          ::pthread_sigmask(SIG_BLOCK, &added, signal_mask_saved_ ? nullptr : &saved_mask_);
      rc != 0) {
    return {rc, std::system_category()};
  }
  signal_mask_saved_ = true;
  for (const int s : signals)
    sigaddset(&handled_, s);

  if (Entry* e = lookup(signal_entry_); e != nullptr) {
    if (::signalfd(e->fd, &handled_, 0) < 0) return last_errno();
  } else {
    const int fd = ::signalfd(-1, &handled_, SFD_NONBLOCK | SFD_CLOEXEC);
    if (fd < 0) return last_errno();
    const auto entry = make_entry(Kind::kSignal, fd, EPOLLIN);
    if (!entry) {
      ::close(fd);
      return entry.error();
    }
    signal_entry_ = *entry;
  }
  for (const int s : signals)
    signal_callbacks_[static_cast<std::size_t>(s)] = callback;
  return {};
}

std::error_code EventLoop::stop_on_signals() {
  return handle_signals({SIGTERM, SIGINT}, [this](int) { stop(); });
}

std::error_code EventLoop::remove(EntryId id) {
  Entry* e = lookup(id);
  if (e == nullptr || e->kind == Kind::kWake) {
    return std::make_error_code(std::errc::invalid_argument);
  }
  std::error_code result;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, e->fd, nullptr) != 0) {
    // A watched fd closed by its owner before remove() has already left the epoll set.
    if (errno != EBADF && errno != ENOENT) result = last_errno();
  }
  if (e->kind == Kind::kTimer || e->kind == Kind::kSignal) close_fd(e->fd);
  if (id == signal_entry_) signal_entry_ = {};
  ++e->generation;  // events already queued for this id are now stale
  if (e->generation == 0) e->generation = 1;
  if (dispatching_) {
    e->zombie = true;  // its callback may be running: free it after the batch
  } else {
    e->kind = Kind::kFree;
    e->on_fd = nullptr;
    e->on_timer = nullptr;
    free_slots_.push_back(static_cast<int>((id.value & kIndexMask) - 1));
  }
  return result;
}

void EventLoop::release_zombies() noexcept {
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    Entry& e = entries_[i];
    if (!e.zombie) continue;
    e.zombie = false;
    e.kind = Kind::kFree;
    e.on_fd = nullptr;
    e.on_timer = nullptr;
    free_slots_.push_back(static_cast<int>(i));
  }
}

std::error_code EventLoop::run() {
  while (!stop_requested()) {
    if (auto ec = run_once(Duration{-1}); ec) return ec;
  }
  return {};
}

std::error_code EventLoop::run_once(Duration timeout) {
  int timeout_ms = -1;
  if (timeout >= Duration::zero()) {
    // Round up so that a short timeout does not become a busy poll.
    const auto ms = (timeout.count() + 999'999) / 1'000'000;
    timeout_ms = static_cast<int>(std::min<std::int64_t>(ms, INT_MAX));
  }
  const int n = ::epoll_wait(epoll_fd_, events_.data(), kMaxEventsPerWakeup, timeout_ms);
  ++counters_.epoll_waits;
  if (n < 0) {
    if (errno == EINTR) return {};
    ++counters_.wait_errors;
    return last_errno();
  }
  if (n == 0) return {};
  ++counters_.wakeups;
  dispatching_ = true;
  have_now_ = false;
  for (int i = 0; i < n && !stop_requested(); ++i)
    dispatch(events_[static_cast<std::size_t>(i)]);
  dispatching_ = false;
  have_now_ = false;
  release_zombies();
  return {};
}

void EventLoop::dispatch(const epoll_event& ev) noexcept {
  Entry* e = lookup(EntryId{ev.data.u64});
  if (e == nullptr) {
    ++counters_.stale_events;
    return;
  }
  switch (e->kind) {
    case Kind::kFd:
      ++counters_.fd_events;
      e->on_fd(ev.events);
      break;
    case Kind::kTimer: {
      if (e->read_after) {
        // The callback first (its work must not wait for the read), then the read.
        const EntryId id{ev.data.u64};
        e->read_done = false;
        ++e->stats.callbacks;
        ++counters_.timer_callbacks;
        e->on_timer(0);
        Entry* still = lookup(id);  // the callback may have removed it
        if (still != nullptr && !still->read_done) take_expirations(*still);
        break;
      }
      const std::uint64_t expirations = take_expirations(*e);
      if (expirations == 0) break;
      ++e->stats.callbacks;
      ++counters_.timer_callbacks;
      e->on_timer(expirations);
      break;
    }
    case Kind::kSignal:
      dispatch_signals(*e);
      break;
    case Kind::kWake: {
      std::uint64_t value = 0;
      ++counters_.fd_reads;
      [[maybe_unused]] const auto r = ::read(wake_fd_, &value, sizeof value);
      break;
    }
    case Kind::kFree:
      break;
  }
}

void EventLoop::dispatch_signals(Entry& e) noexcept {
  signalfd_siginfo info{};
  while ((++counters_.fd_reads, ::read(e.fd, &info, sizeof info)) ==
         static_cast<ssize_t>(sizeof info)) {
    const int signo = static_cast<int>(info.ssi_signo);
    ++counters_.signals;
    last_signal_ = signo;
    if (signo > 0 && signo < static_cast<int>(signal_callbacks_.size())) {
      const SignalCallback& cb = signal_callbacks_[static_cast<std::size_t>(signo)];
      if (cb) cb(signo);
    }
    if (e.zombie || e.fd < 0) break;  // removed by the callback
  }
}

std::int64_t EventLoop::now_ns() noexcept {
  if (dispatching_ && have_now_) return now_ns_;
  ++counters_.clock_reads;
  now_ns_ = common::monotonic_ns();
  have_now_ = dispatching_;
  return now_ns_;
}

void EventLoop::stop() noexcept {
  stop_.store(true, std::memory_order_release);
  if (wake_fd_ >= 0) {
    const std::uint64_t one = 1;
    [[maybe_unused]] const auto r = ::write(wake_fd_, &one, sizeof one);
  }
}

void EventLoop::reset_stop() noexcept {
  stop_.store(false, std::memory_order_release);
}

}  // namespace agw::gateway::loop
