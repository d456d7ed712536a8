// FrameTimingRecorder: the ring keeps the latest records, oldest first, and the CSV written at
// exit reads back to the same values.
#include "gateway/pipeline/frame_timing.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "common/clock.hpp"

namespace agw::gateway::pipeline {
namespace {

FrameTiming record(std::uint64_t seq) {
  FrameTiming t;
  t.sequence = seq;
  t.alive = static_cast<std::uint8_t>(seq % 15);
  t.result = seq == 3 ? 1 : 0;
  t.sample_mono_ns = 1'000'000 * static_cast<std::int64_t>(seq);
  t.sample_t_s = 0.25 * static_cast<double>(seq);
  t.deadline_mono_ns = t.sample_mono_ns;
  t.tick_due_mono_ns = t.deadline_mono_ns + 100'000;
  t.wake_mono_ns = t.deadline_mono_ns + 200'000;
  t.send_mono_ns = t.sample_mono_ns + 250'000;
  t.skipped = static_cast<std::uint32_t>(seq);
  return t;
}

TEST(FrameTiming, RingKeepsTheLatestOldestFirst) {
  FrameTimingRecorder r(3);
  EXPECT_EQ(r.size(), 0u);
  for (std::uint64_t i = 0; i < 5; ++i)
    r.record(record(i));
  EXPECT_EQ(r.total(), 5u);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r.at(0).sequence, 2u);
  EXPECT_EQ(r.at(1).sequence, 3u);
  EXPECT_EQ(r.at(2).sequence, 4u);
}

TEST(FrameTiming, CsvReadsBack) {
  FrameTimingRecorder r(10);
  r.set_realtime_offset(1'700'000'000'000'000'000);
  for (std::uint64_t i = 0; i < 4; ++i)
    r.record(record(i));
  const auto path = std::filesystem::temp_directory_path() /
                    ("agw-timing-" + std::to_string(::getpid()) + ".csv");
  const auto written = r.write_csv(path.string());
  ASSERT_TRUE(written) << written.error().to_string();
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    lines.push_back(l);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0],
            "sequence,alive,result,sample_t_s,sample_mono_ns,send_mono_ns,send_real_ns,"
            "deadline_mono_ns,tick_due_mono_ns,wake_mono_ns,skipped");
  EXPECT_EQ(lines[4], "3,3,1,0.75,3000000,3250000,1700000000003250000,3000000,3100000,3200000,3");
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
  std::filesystem::remove(path);
}

TEST(CycleCalibration, MapsCyclesOntoTheMonotonicClock) {
  CycleCalibration c;
  // A counter at 3 cycles per ns, offset 1000 cycles; brackets of 30, 6, 60 cycles.
  const auto at = [](std::int64_t mono, std::uint64_t width) {
    const std::uint64_t mid = 1000 + 3 * static_cast<std::uint64_t>(mono);
    return CyclePoint{mid - width / 2, mono, mid + width / 2};
  };
  c.add(at(1'000'000'000, 30));
  EXPECT_FALSE(c.usable());  // one point: no rate yet
  c.add(at(1'400'000'000, 6));
  EXPECT_FALSE(c.usable());  // 0.4 s: too short a baseline
  c.add(at(2'000'000'000, 60));
  ASSERT_TRUE(c.usable());
  EXPECT_NEAR(c.ns_per_cycle(), 1.0 / 3.0, 1e-12);
  // Anchored on the narrowest recent point (1.4 s), exact here.
  EXPECT_NEAR(static_cast<double>(c.to_mono_ns(1000 + 3 * 2'500'000'000ull)), 2.5e9, 2.0);
  EXPECT_NEAR(static_cast<double>(c.to_mono_ns(1000 + 3 * 1'400'000'000ull)), 1.4e9, 2.0);
}

TEST(FrameTiming, NowFollowsTheClockOnceCalibrated) {
  FrameTimingRecorder r(1);
  const auto mono = [] { return common::monotonic_ns(); };
  const auto point = [&] {
    CyclePoint p;
    p.cycles_before = read_cycles();
    p.mono_ns = mono();
    p.cycles_after = read_cycles();
    return p;
  };
  const std::int64_t before = r.now_ns();  // uncalibrated: a clock read
  EXPECT_EQ(r.clock_reads(), 1u);
  EXPECT_GT(before, 0);
  if (!cycle_counter_invariant()) GTEST_SKIP() << "no invariant cycle counter on this CPU";
  r.calibrate(point());
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  r.calibrate(point());
  ASSERT_TRUE(r.cycle_clock());
  const std::int64_t a = mono();
  const std::int64_t t = r.now_ns();
  const std::int64_t b = mono();
  EXPECT_EQ(r.clock_reads(), 1u);  // calibrated: no clock read
  // Between the two clock reads, give or take a preemption of a loaded machine.
  EXPECT_GE(t, a - 50'000'000);
  EXPECT_LE(t, b + 50'000'000);
}

TEST(FrameTiming, UnwritableFileIsReported) {
  FrameTimingRecorder r(1);
  const auto written = r.write_csv("/nonexistent-dir/t.csv");
  ASSERT_FALSE(written);
  const std::string what = written.error().to_string();
  EXPECT_TRUE(what.starts_with("/nonexistent-dir/t.csv: ")) << what;
}

}  // namespace
}  // namespace agw::gateway::pipeline
