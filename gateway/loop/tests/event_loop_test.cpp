// Black-box tests of EventLoop: descriptor readiness, timers (periodic grid, missed ticks,
// one-shot, re-arm), removal during dispatch, signals, stop(), errors, and no allocation while
// dispatching. Counts and ordering only — no assertion on how long anything took.
#include "gateway/loop/event_loop.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <expected>
#include <thread>
#include <utility>
#include <vector>

#include "calib/tests/counting_new.hpp"

#include "common/clock.hpp"

namespace agw::gateway::loop {
namespace {

using namespace std::chrono_literals;
using common::monotonic_ns;

constexpr std::int64_t ns(Duration d) noexcept {
  return d.count();
}

struct Pipe {
  int r = -1, w = -1;
  Pipe() {
    int fds[2];
    if (::pipe2(fds, O_NONBLOCK | O_CLOEXEC) == 0) {
      r = fds[0];
      w = fds[1];
    }
  }
  ~Pipe() {
    if (r >= 0) ::close(r);
    if (w >= 0) ::close(w);
  }
  void put() const { ASSERT_EQ(::write(w, "x", 1), 1); }
  void drain() const {
    char buf[64];
    while (::read(r, buf, sizeof buf) > 0) {
    }
  }
};

/// The id of a registration; a failed one fails the test with its message.
EntryId registered(const std::expected<EntryId, std::error_code>& r) {
  EXPECT_TRUE(r) << r.error().message();
  return r.value_or(EntryId{});
}

bool is_blocked(int signo) {
  sigset_t cur;
  pthread_sigmask(SIG_BLOCK, nullptr, &cur);
  return sigismember(&cur, signo) == 1;
}

TEST(EventLoop, ReportsReadableDescriptorWithItsEvents) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  Pipe p;
  std::vector<std::uint32_t> seen;
  seen.reserve(8);
  const EntryId id = registered(loop.add_fd(p.r, EPOLLIN, [&](std::uint32_t ev) {
    seen.push_back(ev);
    p.drain();
  }));
  ASSERT_TRUE(id);

  ASSERT_FALSE(loop.run_once(0ms));
  EXPECT_TRUE(seen.empty()) << "nothing written yet, nothing must be reported";

  p.put();
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_TRUE(seen[0] & EPOLLIN);

  ASSERT_FALSE(loop.run_once(0ms));
  EXPECT_EQ(seen.size(), 1u) << "drained, level-triggered: no second report";
  EXPECT_EQ(loop.counters().fd_events, 1u);
}

TEST(EventLoop, ReportsHangupOfTheWriter) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  Pipe p;
  std::uint32_t got = 0;
  const EntryId id = registered(loop.add_fd(p.r, EPOLLIN, [&](std::uint32_t ev) {
    got = ev;
    loop.stop();
  }));
  ::close(p.w);
  p.w = -1;
  ASSERT_FALSE(loop.run());
  EXPECT_TRUE(got & EPOLLHUP);
  EXPECT_FALSE(loop.remove(id));
}

TEST(EventLoop, ModifyFdSwitchesToWritable) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  Pipe p;
  int writable = 0;
  const EntryId id = registered(loop.add_fd(p.w, 0, [&](std::uint32_t ev) {
    if (ev & EPOLLOUT) ++writable;
  }));
  ASSERT_FALSE(loop.run_once(0ms));
  EXPECT_EQ(writable, 0) << "no events requested";
  ASSERT_FALSE(loop.modify_fd(id, EPOLLOUT));
  ASSERT_FALSE(loop.run_once(1s));
  EXPECT_EQ(writable, 1);
}

TEST(EventLoop, PeriodicTimerCountsEveryExpiration) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::uint64_t calls = 0, expirations = 0;
  const EntryId t = registered(loop.add_periodic(1ms, [&](std::uint64_t n) {
    ++calls;
    expirations += n;
    if (calls == 5) loop.stop();
  }));
  ASSERT_FALSE(loop.run());
  const TimerStats s = loop.timer_stats(t);
  EXPECT_EQ(calls, 5u);
  EXPECT_EQ(s.callbacks, 5u);
  EXPECT_EQ(s.expirations, expirations);
  EXPECT_GE(s.expirations, 5u);
  EXPECT_EQ(s.missed, s.expirations - s.callbacks);
  EXPECT_EQ(loop.counters().missed_ticks, s.missed);
}

TEST(EventLoop, LateWakeupIsOneCallbackWithTheMissedTicksCounted) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::vector<std::uint64_t> calls;
  calls.reserve(4);
  const EntryId t =
      registered(loop.add_periodic(1ms, [&](std::uint64_t n) { calls.push_back(n); }));
  // The loop does not run for ≥ 20 ms: at least 19 deadlines (1 ms apart, first at +1 ms) pass.
  std::this_thread::sleep_for(20ms);
  ASSERT_FALSE(loop.run_once(0ms));
  ASSERT_EQ(calls.size(), 1u) << "missed ticks must not be replayed as a burst of callbacks";
  EXPECT_GE(calls[0], 19u);
  const TimerStats s = loop.timer_stats(t);
  EXPECT_EQ(s.callbacks, 1u);
  EXPECT_EQ(s.expirations, calls[0]);
  EXPECT_EQ(s.missed, calls[0] - 1);
}

TEST(EventLoop, PeriodicDeadlinesAreAbsolute) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::uint64_t first_call = 0;
  const EntryId t = registered(loop.add_timer([&](std::uint64_t n) {
    if (first_call == 0) first_call = n;
  }));
  // A grid that started 10 periods ago has 11 deadlines (t0, t0+1ms, … t0+10ms) behind it: the
  // first callback reports all of them — the grid is anchored at `first`, not at arming time.
  ASSERT_FALSE(loop.arm_periodic(t, monotonic_ns() - ns(10ms), 1ms));
  ASSERT_FALSE(loop.run_once(1s));
  EXPECT_GE(first_call, 11u);
}

TEST(EventLoop, TimerKnowsTheDeadlineOfItsLatestExpiration) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::vector<std::pair<std::uint64_t, std::int64_t>> calls;
  calls.reserve(4);
  EntryId t;
  t = registered(loop.add_timer(
      [&](std::uint64_t n) { calls.emplace_back(n, loop.timer_stats(t).last_deadline_ns); }));
  const std::int64_t first = monotonic_ns() + ns(2ms);
  ASSERT_FALSE(loop.arm_periodic(t, first, 3ms));
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(calls.size(), 1u);
  // Usually 1 expiration; more when the host ran this process more than 3 ms late. Either way
  // the deadline is the grid's, from the count alone (no clock read).
  ASSERT_GE(calls[0].first, 1u);
  EXPECT_EQ(calls[0].second, first + ns(3ms) * static_cast<std::int64_t>(calls[0].first - 1));
  std::this_thread::sleep_for(10ms);  // ≥ 3 more deadlines pass without a wake-up
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(calls.size(), 2u);
  EXPECT_GE(calls[1].first, 3u);
  const auto total = static_cast<std::int64_t>(calls[0].first + calls[1].first);
  EXPECT_EQ(calls[1].second, first + ns(3ms) * static_cast<std::int64_t>(total - 1));
  EXPECT_LE(calls[1].second, monotonic_ns());
  // A one-shot at an absolute time knows it too.
  const std::int64_t at = monotonic_ns() + ns(1ms);
  ASSERT_FALSE(loop.arm_at(t, at));
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(calls.size(), 3u);
  EXPECT_EQ(calls[2].second, at);
}

TEST(EventLoop, ReadAfterTimerRunsItsCallbackBeforeTheRead) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> seen;  // (argument, reads so far)
  seen.reserve(4);
  EntryId t;
  bool read_in_callback = false;
  t = registered(loop.add_periodic_read_after(1ms, [&](std::uint64_t n) {
    seen.emplace_back(n, loop.counters().fd_reads);
    if (read_in_callback) {
      EXPECT_GE(loop.read_timer(t), 1u);
    }
  }));
  std::this_thread::sleep_for(5ms);  // several expirations pending
  const LoopCounters c0 = loop.counters();
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].first, 0u) << "called before the expirations are read";
  EXPECT_EQ(seen[0].second, c0.fd_reads) << "no read before the callback";
  const TimerStats s = loop.timer_stats(t);
  EXPECT_EQ(loop.counters().fd_reads, c0.fd_reads + 1) << "one read, after the callback";
  EXPECT_EQ(s.callbacks, 1u);
  EXPECT_GE(s.expirations, 4u);
  EXPECT_EQ(s.missed, s.expirations - 1);
  EXPECT_NE(s.last_deadline_ns, 0);
  // read_timer() from the callback: the loop does not read again.
  read_in_callback = true;
  std::this_thread::sleep_for(2ms);
  const LoopCounters c1 = loop.counters();
  ASSERT_FALSE(loop.run_once(1s));
  EXPECT_EQ(loop.counters().fd_reads, c1.fd_reads + 1);
  EXPECT_EQ(loop.timer_stats(t).callbacks, 2u);
}

TEST(EventLoop, NowIsReadOncePerWakeupAndSharedByItsCallbacks) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  Pipe a, b;
  std::vector<std::int64_t> seen;
  seen.reserve(8);
  for (Pipe* p : {&a, &b}) {
    ASSERT_TRUE(loop.add_fd(p->r, EPOLLIN, [&, p](std::uint32_t) {
      p->drain();
      seen.push_back(loop.now_ns());
      seen.push_back(loop.now_ns());
    }));
  }
  a.put();
  b.put();
  const LoopCounters before = loop.counters();
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(seen.size(), 4u) << "both descriptors in one wake-up";
  EXPECT_EQ(seen[0], seen[3]);
  const LoopCounters after = loop.counters();
  EXPECT_EQ(after.clock_reads - before.clock_reads, 1u);
  EXPECT_EQ(after.epoll_waits - before.epoll_waits, 1u);
  // Outside a dispatch every call reads the clock.
  const std::int64_t x = loop.now_ns();
  EXPECT_GE(x, seen[0]);
  EXPECT_EQ(loop.counters().clock_reads - after.clock_reads, 1u);
}

TEST(EventLoop, OneShotFiresOnceAndBeforeALaterOne) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::vector<char> order;
  order.reserve(4);
  const EntryId a = registered(loop.add_oneshot(1ms, [&](std::uint64_t) { order.push_back('a'); }));
  const EntryId b = registered(loop.add_oneshot(50ms, [&](std::uint64_t) {
    order.push_back('b');
    loop.stop();
  }));
  ASSERT_FALSE(loop.run());
  ASSERT_EQ(order.size(), 2u);
  EXPECT_EQ(order[0], 'a');
  EXPECT_EQ(order[1], 'b');
  EXPECT_EQ(loop.timer_stats(a).callbacks, 1u);
  EXPECT_EQ(loop.timer_stats(b).callbacks, 1u);
}

TEST(EventLoop, OneShotCanBeReArmedFromItsCallback) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  int calls = 0;
  EntryId t;
  t = registered(loop.add_oneshot(1ms, [&](std::uint64_t) {
    if (++calls == 3) {
      loop.stop();
    } else {
      (void)loop.arm_after(t, 1ms);
    }
  }));
  ASSERT_FALSE(loop.run());
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(loop.timer_stats(t).missed, 0u);
}

TEST(EventLoop, DisarmedTimerDoesNotFire) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  int fired = 0;
  const EntryId t = registered(loop.add_oneshot(1ms, [&](std::uint64_t) { ++fired; }));
  ASSERT_FALSE(loop.disarm(t));
  const EntryId end = registered(loop.add_oneshot(20ms, [&](std::uint64_t) { loop.stop(); }));
  ASSERT_FALSE(loop.run());
  EXPECT_EQ(fired, 0);
  EXPECT_EQ(loop.timer_stats(end).callbacks, 1u);
}

TEST(EventLoop, EventOfAnEntryRemovedInTheSameWakeupIsDiscarded) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  Pipe p1, p2;
  p1.put();
  p2.put();  // both ready before the wait: one wake-up reports both
  int calls = 0;
  EntryId id1, id2;
  id1 = registered(loop.add_fd(p1.r, EPOLLIN, [&](std::uint32_t) {
    ++calls;
    (void)loop.remove(id2);
  }));
  id2 = registered(loop.add_fd(p2.r, EPOLLIN, [&](std::uint32_t) {
    ++calls;
    (void)loop.remove(id1);
  }));
  ASSERT_FALSE(loop.run_once(1s));
  EXPECT_EQ(calls, 1) << "whichever ran first removed the other";
  EXPECT_EQ(loop.counters().stale_events, 1u);
  ASSERT_FALSE(loop.run_once(0ms));
  EXPECT_EQ(calls, 2) << "the survivor is still registered and still readable";
}

TEST(EventLoop, CallbackMayRemoveItselfAndSlotsAreReused) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  Pipe p;
  p.put();
  int calls = 0;
  EntryId self;
  self = registered(loop.add_fd(p.r, EPOLLIN, [&](std::uint32_t) {
    ++calls;
    EXPECT_FALSE(loop.remove(self));
  }));
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_FALSE(loop.run_once(0ms));
  EXPECT_EQ(calls, 1) << "still readable, but removed";
  EXPECT_TRUE(loop.remove(self)) << "a removed id is stale";
  const EntryId again = registered(loop.add_fd(p.r, EPOLLIN, [&](std::uint32_t) { ++calls; }));
  EXPECT_NE(again, self) << "reused slot, new generation";
  // The old id names the same slot: it must not reach the new entry.
  EXPECT_EQ(loop.remove(self), std::errc::invalid_argument) << "stale id removed the new entry";
  EXPECT_EQ(loop.modify_fd(self, EPOLLIN), std::errc::invalid_argument);
  ASSERT_FALSE(loop.run_once(1s));
  EXPECT_EQ(calls, 2);
}

TEST(EventLoop, StopOnSigtermEndsRunAndRestoresTheMask) {
  ASSERT_FALSE(is_blocked(SIGTERM));
  {
    auto created = EventLoop::create();
    ASSERT_TRUE(created) << created.error().message();
    EventLoop& loop = **created;
    ASSERT_FALSE(loop.stop_on_signals());
    EXPECT_TRUE(is_blocked(SIGTERM));
    EXPECT_TRUE(is_blocked(SIGINT));
    // Another thread (created after blocking, so it inherits the mask) sends the signal to the
    // process while run() waits with nothing else registered.
    std::thread killer([] {
      std::this_thread::sleep_for(10ms);
      ::kill(::getpid(), SIGTERM);
    });
    const std::error_code run_ec = loop.run();
    killer.join();
    EXPECT_FALSE(run_ec);
    EXPECT_EQ(loop.last_signal(), SIGTERM);
    EXPECT_EQ(loop.counters().signals, 1u);
  }
  EXPECT_FALSE(is_blocked(SIGTERM)) << "the old mask is restored with the loop";
}

TEST(EventLoop, SigintAlsoStops) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  ASSERT_FALSE(loop.stop_on_signals());
  ASSERT_EQ(::raise(SIGINT), 0);
  ASSERT_FALSE(loop.run());
  EXPECT_EQ(loop.last_signal(), SIGINT);
}

TEST(EventLoop, CustomSignalCallbackSeesEverySignal) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::vector<int> got;
  got.reserve(4);
  ASSERT_FALSE(loop.handle_signals({SIGUSR1, SIGUSR2}, [&](int s) { got.push_back(s); }));
  ASSERT_EQ(::raise(SIGUSR1), 0);
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(::raise(SIGUSR2), 0);
  ASSERT_FALSE(loop.run_once(1s));
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], SIGUSR1);
  EXPECT_EQ(got[1], SIGUSR2);
  EXPECT_FALSE(loop.stop_requested());
}

TEST(EventLoop, StopFromAnotherThreadWakesABlockedRun) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  std::thread stopper([&] {
    std::this_thread::sleep_for(10ms);
    loop.stop();
  });
  EXPECT_FALSE(loop.run());
  stopper.join();
  EXPECT_TRUE(loop.stop_requested());
}

TEST(EventLoop, StopBeforeRunReturnsAtOnceAndResetAllowsAnotherRun) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  int ticks = 0;
  ASSERT_TRUE(loop.add_periodic(1ms, [&](std::uint64_t) { ++ticks; }));
  loop.stop();
  ASSERT_FALSE(loop.run());
  EXPECT_EQ(ticks, 0);
  loop.reset_stop();
  ASSERT_TRUE(loop.add_oneshot(5ms, [&](std::uint64_t) { loop.stop(); }));
  ASSERT_FALSE(loop.run());
  EXPECT_GE(ticks, 1);
}

TEST(EventLoop, ErrorsAreValues) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;

  const auto negative = loop.add_fd(-1, EPOLLIN, [](std::uint32_t) {});
  ASSERT_FALSE(negative);
  EXPECT_EQ(negative.error(), std::errc::invalid_argument);

  // A regular file cannot be watched by epoll.
  const int file = ::open("/proc/self/stat", O_RDONLY | O_CLOEXEC);
  ASSERT_GE(file, 0);
  const auto regular = loop.add_fd(file, EPOLLIN, [](std::uint32_t) {});
  ASSERT_FALSE(regular);
  EXPECT_EQ(regular.error(), std::errc::operation_not_permitted);
  ::close(file);

  const auto no_callback = loop.add_fd(0, EPOLLIN, nullptr);
  ASSERT_FALSE(no_callback) << "a callback is required";
  EXPECT_EQ(no_callback.error(), std::errc::invalid_argument);

  EXPECT_EQ(loop.remove(EntryId{12345}), std::errc::invalid_argument);
  EXPECT_EQ(loop.remove(EntryId{}), std::errc::invalid_argument);

  Pipe p;
  const EntryId fd_id = registered(loop.add_fd(p.r, EPOLLIN, [](std::uint32_t) {}));
  EXPECT_EQ(loop.arm_after(fd_id, 1ms), std::errc::invalid_argument) << "not a timer";
  const auto zero_period = loop.add_periodic(0ms, [](std::uint64_t) {});
  ASSERT_FALSE(zero_period);
  EXPECT_EQ(zero_period.error(), std::errc::invalid_argument);
  EXPECT_EQ(loop.handle_signals({SIGKILL}, [](int) {}), std::errc::invalid_argument);
  EXPECT_EQ(loop.timer_stats(fd_id).callbacks, 0u);
}

TEST(EventLoop, DispatchDoesNotAllocate) {
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  Pipe p;
  std::uint64_t fd_calls = 0, ticks = 0;
  ASSERT_TRUE(loop.add_fd(p.r, EPOLLIN, [&](std::uint32_t) {
    ++fd_calls;
    p.drain();
  }));
  const EntryId t = registered(loop.add_periodic(1ms, [&](std::uint64_t) {
    ++ticks;
    [[maybe_unused]] const auto w = ::write(p.w, "x", 1);
    if (ticks == 50) loop.stop();
  }));
  const EntryId once = registered(loop.add_oneshot(2ms, [&](std::uint64_t) {}));
  ASSERT_FALSE(loop.handle_signals({SIGUSR1}, [&](int) {}));
  ASSERT_EQ(::raise(SIGUSR1), 0);

  const std::uint64_t before = agw::test::new_calls();
  const std::error_code run_ec = loop.run();
  const std::uint64_t after = agw::test::new_calls();
  ASSERT_FALSE(run_ec);
  EXPECT_EQ(after - before, 0u) << "allocations while dispatching timers, fds and signals";
  EXPECT_EQ(ticks, 50u);
  EXPECT_GE(fd_calls, 1u);
  EXPECT_EQ(loop.timer_stats(once).callbacks, 1u);
  EXPECT_EQ(loop.counters().signals, 1u);
  EXPECT_EQ(loop.timer_stats(t).callbacks, 50u);
}

}  // namespace
}  // namespace agw::gateway::loop
