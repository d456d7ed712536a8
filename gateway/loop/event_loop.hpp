// gateway/loop/event_loop.hpp — the gateway's single-threaded event loop: epoll for descriptor
// readiness, one timerfd per timer (CLOCK_MONOTONIC, absolute deadlines), one signalfd.
//
// Contract:
//  - Everything is registered at start-up: add_*() allocates (a slot, the callback); events,
//    timer ticks and signals in steady state do not allocate, lock or throw.
//  - Callbacks run on the thread that calls run(), one at a time, in the order epoll reports the
//    events of one wake-up. A callback may add, re-arm or remove anything, including itself; an
//    event for an entry removed earlier in the same wake-up is discarded, never delivered.
//  - Periodic timers keep an absolute grid (deadline_k = first + k·period, kept by the kernel):
//    a late wake-up is reported once with the number of expirations since the last callback
//    (≥ 1); the extra ones are added to TimerStats::missed — ticks are counted, never bunched
//    into a burst of callbacks and never silently lost. TimerStats::last_deadline_ns is the
//    deadline of the latest expiration (computed from the grid and the count: no clock read).
//  - Times are std::int64_t nanoseconds on CLOCK_MONOTONIC (`*_ns`), the sample path's one time
//    type; periods and delays are std::chrono::nanoseconds (Duration), as in the configuration.
//  - now_ns() is the time of the current wake-up: CLOCK_MONOTONIC read once per wake-up, at the
//    first call, and shared by every callback of that wake-up (so a tick costs one clock read
//    however many parts ask for the time).
//  - LoopCounters counts the loop's own system calls (epoll_wait, reads of its timerfds,
//    eventfd and signalfd, clock reads) so that the daemon can report its work per tick.
//  - Signals are delivered through signalfd: handle_signals() blocks them in the calling thread
//    (block them before other threads exist, so those inherit the mask); the old mask is restored
//    when the loop is destroyed. stop_on_signals() makes SIGTERM/SIGINT end run() at once.
//  - stop() may be called from any thread and from a signal handler; run() returns after the
//    callback that is running (if any) finishes.
//  - I/O errors are values: functions that also return a value return
//    std::expected<T, std::error_code>; the others return a bare std::error_code (lely-core
//    style).
#pragma once

#include <signal.h>
#include <sys/epoll.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <expected>
#include <functional>
#include <initializer_list>
#include <memory>
#include <system_error>
#include <vector>

namespace agw::gateway::loop {

/// Identifies a registration; 0 is never a valid id. Stale ids (after remove) are rejected.
struct EntryId {
  std::uint64_t value = 0;
  [[nodiscard]] explicit operator bool() const noexcept { return value != 0; }
  friend bool operator==(EntryId, EntryId) = default;
};

/// Periods and delays.
using Duration = std::chrono::nanoseconds;

/// Called with the epoll event bits (EPOLLIN, EPOLLOUT, EPOLLERR, EPOLLHUP, …).
using FdCallback = std::function<void(std::uint32_t events)>;
/// Called with the number of expirations since the previous call (≥ 1).
using TimerCallback = std::function<void(std::uint64_t expirations)>;
/// Called once per delivered signal.
using SignalCallback = std::function<void(int signo)>;

struct TimerStats {
  std::uint64_t callbacks = 0;    ///< times the callback ran
  std::uint64_t expirations = 0;  ///< deadlines passed (callbacks + missed)
  std::uint64_t missed = 0;       ///< deadlines passed without their own callback (late wake-up)
  /// Deadline (CLOCK_MONOTONIC ns) of the latest expiration, for timers armed with arm_periodic
  /// or arm_at (0 for arm_after); while a callback runs, the deadline it was called for.
  std::int64_t last_deadline_ns = 0;
};

/// Monotonic counters of the loop (never reset).
struct LoopCounters {
  std::uint64_t wakeups = 0;          ///< epoll_wait returns with ≥ 1 event
  std::uint64_t fd_events = 0;        ///< descriptor callbacks run
  std::uint64_t timer_callbacks = 0;  ///< timer callbacks run
  std::uint64_t missed_ticks = 0;     ///< sum of TimerStats::missed over all timers
  std::uint64_t signals = 0;          ///< signals delivered
  std::uint64_t stale_events = 0;     ///< events discarded (entry removed in the same wake-up)
  std::uint64_t wait_errors = 0;      ///< epoll_wait failures other than EINTR
  // The loop's own system calls in dispatch (the daemon's work per tick):
  std::uint64_t epoll_waits = 0;  ///< epoll_wait calls (also those that returned nothing)
  std::uint64_t fd_reads = 0;     ///< read() of the loop's timerfds, eventfd and signalfd
  std::uint64_t clock_reads = 0;  ///< clock_gettime calls by now_ns()
};

class EventLoop {
 public:
  /// Creates the epoll instance and the stop eventfd. On the heap: callbacks (stop_on_signals'
  /// among them) keep the loop's address, so it never moves.
  [[nodiscard]] static std::expected<std::unique_ptr<EventLoop>, std::error_code> create();
  ~EventLoop();
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;

  // ---- descriptors ---------------------------------------------------------------------------
  /// Watches `fd` (not owned) for `events` (EPOLLIN, EPOLLOUT, …; level-triggered unless
  /// EPOLLET is given). EPOLLERR/EPOLLHUP are always reported.
  std::expected<EntryId, std::error_code> add_fd(int fd, std::uint32_t events, FdCallback callback);
  std::error_code modify_fd(EntryId id, std::uint32_t events);

  // ---- timers --------------------------------------------------------------------------------
  /// A disarmed timer; arm it with arm_periodic / arm_at / arm_after.
  std::expected<EntryId, std::error_code> add_timer(TimerCallback callback);
  /// Periodic timer with its first deadline one period from now.
  std::expected<EntryId, std::error_code> add_periodic(Duration period, TimerCallback callback);
  /// The same, but the callback runs as soon as the timer is readable, before its expirations
  /// are read (it is called with 0): the loop reads them after the callback, unless the
  /// callback does with read_timer(). For a tick whose work must not wait for a system call.
  std::expected<EntryId, std::error_code> add_periodic_read_after(Duration period,
                                                                  TimerCallback callback);
  /// Reads a timer's expirations now (from its callback): their count (0: none pending), with
  /// TimerStats updated as a read by the loop would.
  std::uint64_t read_timer(EntryId timer) noexcept;
  /// One-shot timer firing once after `delay`; it stays registered (re-arm it with arm_after).
  std::expected<EntryId, std::error_code> add_oneshot(Duration delay, TimerCallback callback);

  /// Deadlines first_ns, first_ns + period, … (absolute, CLOCK_MONOTONIC ns). period > 0.
  std::error_code arm_periodic(EntryId timer, std::int64_t first_ns, Duration period);
  std::error_code arm_at(EntryId timer, std::int64_t deadline_ns);  ///< one shot, absolute
  std::error_code arm_after(EntryId timer, Duration delay);         ///< one shot, relative (> 0)
  std::error_code disarm(EntryId timer);
  /// Statistics of a timer; zeros for an unknown id.
  [[nodiscard]] TimerStats timer_stats(EntryId timer) const noexcept;

  // ---- signals -------------------------------------------------------------------------------
  /// Blocks `signals` in the calling thread and delivers them to `callback` through a signalfd.
  /// May be called again to add signals (each signal has one callback; the last one wins).
  std::error_code handle_signals(std::initializer_list<int> signals, SignalCallback callback);
  /// handle_signals({SIGTERM, SIGINT}, stop), remembering the signal in last_signal().
  std::error_code stop_on_signals();
  /// The last signal delivered (0 if none).
  [[nodiscard]] int last_signal() const noexcept { return last_signal_; }

  /// Unregisters a descriptor or a timer (the timer's timerfd is closed). Safe from callbacks.
  std::error_code remove(EntryId id);

  // ---- running -------------------------------------------------------------------------------
  /// Dispatches events until stop(). Returns the error that made it give up (epoll failure),
  /// or {} after stop(). A pending stop() from before run() makes it return at once.
  std::error_code run();
  /// Waits at most `timeout` (negative: forever) and dispatches one batch of events.
  /// Returns {} also when nothing happened.
  std::error_code run_once(Duration timeout);
  /// Makes run() return; async-signal-safe and thread-safe.
  void stop() noexcept;
  /// Clears a previous stop() so that run() can be called again.
  void reset_stop() noexcept;
  [[nodiscard]] bool stop_requested() const noexcept {
    return stop_.load(std::memory_order_acquire);
  }

  /// CLOCK_MONOTONIC at the current wake-up: read at the first call during a dispatch and
  /// the same for every later call of that dispatch; outside a dispatch, read at every call.
  [[nodiscard]] std::int64_t now_ns() noexcept;

  [[nodiscard]] LoopCounters counters() const noexcept { return counters_; }

 private:
  enum class Kind : std::uint8_t { kFree, kFd, kTimer, kSignal, kWake };
  struct Entry {
    Kind kind = Kind::kFree;
    bool zombie = false;  // removed during the current dispatch; reused after it
    int fd = -1;          // watched fd (not owned) or owned timerfd/signalfd/eventfd
    std::uint32_t generation = 1;
    FdCallback on_fd;
    TimerCallback on_timer;
    TimerStats stats;
    std::int64_t first_ns = 0;            // deadline of the first expiration since the last arm
    Duration period{0};                   // 0: one shot
    std::uint64_t armed_expirations = 0;  // expirations since the last arm
    bool read_after = false;              // callback before the read (add_periodic_read_after)
    bool read_done = false;               // read_timer() was called during the current callback
  };

  EventLoop() = default;  // create() opens the descriptors
  std::expected<EntryId, std::error_code> make_entry(Kind kind, int fd, std::uint32_t events);
  Entry* lookup(EntryId id) noexcept;
  [[nodiscard]] const Entry* lookup(EntryId id) const noexcept;
  void dispatch(const epoll_event& ev) noexcept;
  /// Reads the timerfd and accounts the expirations; 0 when nothing was pending.
  std::uint64_t take_expirations(Entry& e) noexcept;
  void dispatch_signals(Entry& e) noexcept;
  void release_zombies() noexcept;

  int epoll_fd_ = -1;
  std::deque<Entry> entries_;    // index = low 32 bits of EntryId - 1; deque: stable references
  std::vector<int> free_slots_;  // reusable indices
  bool dispatching_ = false;
  bool have_now_ = false;  // now_ns_ is the current wake-up's time
  std::int64_t now_ns_ = 0;
  std::atomic<bool> stop_{false};
  int wake_fd_ = -1;  // eventfd written by stop()
  EntryId signal_entry_;
  std::array<SignalCallback, 65> signal_callbacks_{};  // by signal number (1..64)
  bool signal_mask_saved_ = false;
  sigset_t saved_mask_{};  // the thread's mask before the first handle_signals()
  sigset_t handled_{};     // signals routed to the signalfd
  int last_signal_ = 0;
  LoopCounters counters_;
  static constexpr int kMaxEventsPerWakeup = 32;
  std::array<epoll_event, kMaxEventsPerWakeup> events_{};
};

}  // namespace agw::gateway::loop
