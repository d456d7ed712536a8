// gateway/source/hw/loop_fds.hpp — the descriptors behind HwSource::poll_fd(): an epoll set
// (PollSet) over everything whose readiness means "call read()", and timers (TimerFd: the
// watchdog, the TURNS pulse deadline) on CLOCK_MONOTONIC.
//
// Contract: both are closed (fd() < 0) until open(); every call on a closed one does nothing.
// PollSet::add()/remove() ignore a negative descriptor, and their failures (a descriptor already
// in the set, or already closed) are not errors: the set is a wake-up hint, read() never
// depends on it. No allocation.
#pragma once

#include <sys/epoll.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cstdint>

namespace agw::gateway::source::hw {

class PollSet {
 public:
  PollSet() noexcept = default;
  ~PollSet() { close(); }
  PollSet(const PollSet&) = delete;
  PollSet& operator=(const PollSet&) = delete;

  /// Creates the epoll descriptor; false (errno set) when that fails.
  bool open() noexcept {
    fd_ = ::epoll_create1(EPOLL_CLOEXEC);
    return fd_ >= 0;
  }
  void close() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  [[nodiscard]] int fd() const noexcept { return fd_; }

  void add(int watched) noexcept {
    if (fd_ < 0 || watched < 0) return;
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = watched;
    (void)::epoll_ctl(fd_, EPOLL_CTL_ADD, watched, &ev);
  }
  void remove(int watched) noexcept {
    if (fd_ >= 0 && watched >= 0) (void)::epoll_ctl(fd_, EPOLL_CTL_DEL, watched, nullptr);
  }

 private:
  int fd_ = -1;
};

/// A non-blocking timerfd on CLOCK_MONOTONIC.
class TimerFd {
 public:
  TimerFd() noexcept = default;
  ~TimerFd() { close(); }
  TimerFd(const TimerFd&) = delete;
  TimerFd& operator=(const TimerFd&) = delete;

  /// Creates the timer (disarmed); false (errno set) when that fails.
  bool open() noexcept {
    fd_ = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    return fd_ >= 0;
  }
  void close() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  [[nodiscard]] int fd() const noexcept { return fd_; }

  /// Expires every `period_ns` from now on; false (errno set) when the kernel refuses.
  bool set_periodic(std::int64_t period_ns) noexcept {
    itimerspec its{};
    its.it_value = to_timespec(period_ns);
    its.it_interval = its.it_value;
    return ::timerfd_settime(fd_, 0, &its, nullptr) == 0;
  }
  /// Expires once, `delay_ns` from now; 0 disarms it.
  void set_once(std::int64_t delay_ns) noexcept {
    if (fd_ < 0) return;
    itimerspec its{};
    its.it_value = to_timespec(delay_ns);
    (void)::timerfd_settime(fd_, 0, &its, nullptr);
  }
  /// Consumes the expirations so far (the descriptor stops being readable).
  void drain() noexcept {
    std::uint64_t n = 0;
    if (fd_ >= 0) (void)!::read(fd_, &n, sizeof n);
  }

 private:
  static timespec to_timespec(std::int64_t ns) noexcept {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
    ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
    return ts;
  }

  int fd_ = -1;
};

}  // namespace agw::gateway::source::hw
