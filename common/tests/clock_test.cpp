// The clock reads: the same clocks std::chrono reads, in nanoseconds.
#include "common/clock.hpp"

#include <gtest/gtest.h>

#include <chrono>

namespace agw::common {
namespace {

TEST(Clock, MonotonicIsSteadyClockInNanoseconds) {
  const auto before = std::chrono::steady_clock::now().time_since_epoch();
  const std::int64_t t = monotonic_ns();
  const auto after = std::chrono::steady_clock::now().time_since_epoch();
  EXPECT_LE(std::chrono::nanoseconds(before).count(), t);
  EXPECT_LE(t, std::chrono::nanoseconds(after).count());
  EXPECT_LE(t, monotonic_ns());
}

TEST(Clock, RealtimeIsSystemClockInNanoseconds) {
  const auto before = std::chrono::system_clock::now().time_since_epoch();
  const std::int64_t t = realtime_ns();
  const auto after = std::chrono::system_clock::now().time_since_epoch();
  EXPECT_LE(std::chrono::duration_cast<std::chrono::nanoseconds>(before).count(), t);
  EXPECT_LE(t, std::chrono::duration_cast<std::chrono::nanoseconds>(after).count());
}

}  // namespace
}  // namespace agw::common
