// gateway/security/clock.hpp — the monotonic time source of the security session and the
// command state machine, injectable so that tests can step through lock-outs and expiries.
#pragma once

#include <atomic>
#include <chrono>

namespace agw::gateway::security {

using MonotonicTime = std::chrono::steady_clock::time_point;  // CLOCK_MONOTONIC on Linux

class MonotonicClock {
 public:
  virtual ~MonotonicClock() = default;
  [[nodiscard]] virtual MonotonicTime now() const noexcept = 0;
};

/// std::chrono::steady_clock.
class SteadyClock final : public MonotonicClock {
 public:
  [[nodiscard]] MonotonicTime now() const noexcept override {
    return std::chrono::steady_clock::now();
  }
};

/// A clock that moves only when told to (tests). Thread-safe.
class ManualClock final : public MonotonicClock {
 public:
  [[nodiscard]] MonotonicTime now() const noexcept override {
    return MonotonicTime(std::chrono::steady_clock::duration(ticks_.load()));
  }
  void advance(std::chrono::steady_clock::duration d) noexcept { ticks_ += d.count(); }

 private:
  // Starts well away from the epoch so that "now − 60 s" is representable.
  std::atomic<std::chrono::steady_clock::rep> ticks_{
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::hours(1000))
          .count()};
};

}  // namespace agw::gateway::security
