// common/clock.hpp — the machine's clocks read as std::int64_t nanoseconds, the time type of the
// sample path (CONTRIBUTING.md, "One time type on the sample path").
//
// Contract: one clock_gettime(2) per call (vDSO on most machines, a system call on a user-mode
// Linux guest); never fails for these clocks on Linux, so no error is returned; no allocation,
// no locking — callable on the per-sample path. CLOCK_MONOTONIC is the time base of every
// `*_ns` variable of the gateway; CLOCK_REALTIME is only read to relate records to wall time.
#pragma once

#include <time.h>

#include <cstdint>

namespace agw::common {

/// The clock `id` now, in nanoseconds since its epoch.
[[nodiscard]] inline std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  ::clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// CLOCK_MONOTONIC now (ns): what std::chrono::steady_clock reads on Linux.
[[nodiscard]] inline std::int64_t monotonic_ns() noexcept {
  return clock_ns(CLOCK_MONOTONIC);
}

/// CLOCK_REALTIME now (ns since 1970).
[[nodiscard]] inline std::int64_t realtime_ns() noexcept {
  return clock_ns(CLOCK_REALTIME);
}

}  // namespace agw::common
