// How fast SIGTERM ends EventLoop::run() (the gateway must stop cleanly within 100 ms of
// SIGTERM), against the naive baseline of a main loop that sleeps 10 ms between looks at a flag
// set by a signal handler; and the cost of one timer dispatch. Manual time = signal sent →
// run() returned.
#include <benchmark/benchmark.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <semaphore>
#include <thread>

#include "gateway/loop/event_loop.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using agw::gateway::loop::EventLoop;

/// A thread that sends SIGTERM to the process each time it is released, stamping the time.
class Killer {
 public:
  Killer()
      : thread_([this] {
          for (;;) {
            go_.acquire();
            if (quit_.load()) return;
            std::this_thread::sleep_for(std::chrono::microseconds(200));  // let run() block
            sent_.store(Clock::now().time_since_epoch().count());
            ::kill(::getpid(), SIGTERM);
          }
        }) {}
  ~Killer() {
    quit_.store(true);
    go_.release();
    thread_.join();
  }
  void fire() { go_.release(); }
  [[nodiscard]] Clock::time_point sent() const {
    return Clock::time_point(Clock::duration(sent_.load()));
  }

 private:
  std::binary_semaphore go_{0};
  std::atomic<bool> quit_{false};
  std::atomic<Clock::rep> sent_{0};
  std::thread thread_;
};

void BM_SigtermEndsEventLoop(benchmark::State& state) {
  auto created = EventLoop::create();
  if (!created || (*created)->stop_on_signals()) {
    state.SkipWithError("EventLoop setup failed");
    return;
  }
  EventLoop& loop = **created;
  Killer killer;  // created after blocking: inherits the mask, never takes the signal itself
  for (auto _ : state) {
    loop.reset_stop();
    killer.fire();
    (void)loop.run();
    const auto done = Clock::now();
    state.SetIterationTime(std::chrono::duration<double>(done - killer.sent()).count());
  }
}
BENCHMARK(BM_SigtermEndsEventLoop)->UseManualTime()->Unit(benchmark::kMicrosecond);

std::atomic<bool> g_flag{false};
void on_term(int) {
  g_flag.store(true);
}

void BM_SigtermEndsPollingLoopBaseline(benchmark::State& state) {
  struct sigaction sa {};
  sa.sa_handler = on_term;
  sigemptyset(&sa.sa_mask);
  struct sigaction old {};
  ::sigaction(SIGTERM, &sa, &old);
  {
    Killer killer;
    for (auto _ : state) {
      g_flag.store(false);
      killer.fire();
      while (!g_flag.load())
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      const auto done = Clock::now();
      state.SetIterationTime(std::chrono::duration<double>(done - killer.sent()).count());
    }
  }
  ::sigaction(SIGTERM, &old, nullptr);
}
BENCHMARK(BM_SigtermEndsPollingLoopBaseline)
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond)
    ->Iterations(50);

void BM_TimerDispatch(benchmark::State& state) {
  auto created = EventLoop::create();
  std::uint64_t ticks = 0;
  const auto t = created ? (*created)->add_timer([&](std::uint64_t n) { ticks += n; })
                         : std::unexpected(created.error());
  if (!t) {
    state.SkipWithError("EventLoop setup failed");
    return;
  }
  EventLoop& loop = **created;
  for (auto _ : state) {
    (void)loop.arm_after(*t, std::chrono::nanoseconds(1));
    (void)loop.run_once(std::chrono::milliseconds(100));
  }
  benchmark::DoNotOptimize(ticks);
  state.counters["missed"] = static_cast<double>(loop.counters().missed_ticks);
}
BENCHMARK(BM_TimerDispatch);

}  // namespace

BENCHMARK_MAIN();
