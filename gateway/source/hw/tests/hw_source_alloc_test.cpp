// The per-sample path does not allocate: 10 000 samples with Q0/Q1 edges and a TURNS PWM merged
// in, counted by the replaced global operator new (agw_test_counting_new) around every read() call
// after warm-up.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "calib/tests/counting_new.hpp"
#include "gateway/source/hw/hw_source.hpp"
#include "gateway/source/hw/tests/hw_rig.hpp"
#include "gateway/source/tests/source_test_support.hpp"

namespace agw::gateway::source::hw::test {
namespace {

TEST(HwSourceAlloc, TheCounterCounts) {
  // Without this the test below could pass because nothing is counted.
  const std::uint64_t before = agw::test::new_calls();
  void* canary = ::operator new(16);  // a call, not a new-expression: never elided
  const std::uint64_t counted = agw::test::new_calls() - before;
  ::operator delete(canary);
  EXPECT_EQ(counted, 1u);
}

TEST(HwSourceAlloc, NoAllocationPerSample) {
  Rig rig;
  rig.cfg.turns.enabled = true;
  rig.cfg.turns.line.offset = kTurnsLine;
  auto src = rig.make();
  ASSERT_TRUE(started(src.start()));

  constexpr int kBlock = 50;    // records per read (1 kHz → 50 ms)
  constexpr int kBlocks = 201;  // 1 warm-up block + 200 counted = 10 000 samples
  const std::int64_t base = 100'000'000'000;
  const TurnsPwmConfig pwm;
  std::vector<calib::Sample> out(64);
  std::size_t counted_samples = 0, with_count = 0;
  std::uint64_t allocations = 0;  // inside read() after the warm-up block
  for (int b = 0; b < kBlocks; ++b) {
    const std::int64_t t0 = base + static_cast<std::int64_t>(b) * kBlock * kMs;
    for (int k = 0; k < kBlock; ++k)
      rig.push({k, k, k, k}, t0 + k * kMs);
    // TURNS: count b % 7 for this block; Q0 toggles once per block.
    const double duty = pwm.duty_at_zero + pwm.duty_per_count * (b % 7);
    for (std::int64_t t = t0; t < t0 + kBlock * kMs; t += 400'000) {
      rig.gpio.edge(kTurnsLine, t, true);
      rig.gpio.edge(kTurnsLine, t + static_cast<std::int64_t>(duty * 400'000), false);
    }
    rig.gpio.edge(kQ0Line, t0 + 17 * kMs, b % 2 == 0);
    const std::int64_t now = t0 + kBlock * kMs;

    const std::uint64_t before = agw::test::new_calls();
    auto n = src.read(out, now);
    if (b > 0) allocations += agw::test::new_calls() - before;
    ASSERT_TRUE(n.has_value()) << n.error().message();
    ASSERT_EQ(*n, static_cast<std::size_t>(kBlock));
    if (b > 0) {
      counted_samples += *n;
      for (std::size_t i = 0; i < *n; ++i)
        with_count += out[i].has_quadrant_count ? 1 : 0;
    }
  }
  EXPECT_EQ(counted_samples, 10'000u);
  EXPECT_EQ(allocations, 0u) << "allocations in read() over 10 000 samples";
  // The work was real: the decoder published counts for most samples (each count change costs
  // about a window, 3 ms of 50).
  EXPECT_GT(with_count, 9'000u);
  EXPECT_EQ(src.hw_counters().edge_queue_overflows, 0u);
}

}  // namespace
}  // namespace agw::gateway::source::hw::test
