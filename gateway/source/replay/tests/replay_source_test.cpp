// ReplaySource on real CSV files (written to a temporary directory) and an injected clock:
// pacing by t_s, speed, end of file (stop / hold), loop with increasing t_s, and start-up
// errors with file:line:col.
#include "gateway/source/replay/replay_source.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>

#include "gateway/source/tests/source_test_support.hpp"

namespace agw::gateway::source::replay {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kT0 = 4242 * 1000 * kMs;

class Replay : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("agw-replay-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// `rows` samples 1 ms apart starting at t0_s; sin_p carries the row number.
  std::string write(std::size_t rows, double t0_s = 10.0) {
    const auto path = dir_ / "rec.csv";
    std::ofstream out(path);
    out << "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1,shaft_deg\n";
    for (std::size_t i = 0; i < rows; ++i)
      out << t0_s + 0.001 * static_cast<double>(i) << "," << i << ",1.65,2.6,0.7,0,0,0\n";
    return path.string();
  }
  std::filesystem::path dir_;
};

TEST_F(Replay, PacedByTheFileTimes) {
  ReplayOptions o;
  o.path = write(100);
  ReplaySource s(o);
  ASSERT_TRUE(started(s.start()));
  EXPECT_EQ(s.rows(), 100u);
  std::array<calib::Sample, 64> out{};
  ASSERT_EQ(*s.read(out, kT0), 1u);  // row 0 at the epoch
  EXPECT_EQ(out[0].t_s, 10.0);
  EXPECT_EQ(*s.read(out, kT0 + 5 * kMs), 5u);  // rows 1..5
  EXPECT_EQ(out[4].sin_p, 5.0);
  EXPECT_EQ(s.sample_time_ns(out[4]), kT0 + 5 * kMs);
  EXPECT_EQ(*s.read(out, kT0 + 5 * kMs + kMs / 2), 0u);
}

TEST_F(Replay, SpeedFactor) {
  ReplayOptions o;
  o.path = write(100);
  o.speed = 2.0;
  ReplaySource s(o);
  ASSERT_TRUE(started(s.start()));
  std::array<calib::Sample, 64> out{};
  ASSERT_EQ(*s.read(out, kT0), 1u);
  EXPECT_EQ(*s.read(out, kT0 + 5 * kMs), 10u);  // twice as fast: rows 1..10 in 5 ms
}

TEST_F(Replay, StopReportsEndOfStreamOnceTheRowsAreDone) {
  ReplayOptions o;
  o.path = write(10);
  ReplaySource s(o);
  ASSERT_TRUE(started(s.start()));
  std::array<calib::Sample, 64> out{};
  ASSERT_EQ(*s.read(out, kT0), 1u);
  EXPECT_EQ(*s.read(out, kT0 + 50 * kMs), 9u);
  const auto r = s.read(out, kT0 + 60 * kMs);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), make_error_code(source::SourceErrc::kEndOfStream));
  EXPECT_FALSE(s.read(out, kT0 + 70 * kMs).has_value());  // final
  EXPECT_TRUE(s.at_end());
}

TEST_F(Replay, HoldDeliversNothingMoreWithoutError) {
  ReplayOptions o;
  o.path = write(10);
  o.on_end = ReplayEnd::kHold;
  ReplaySource s(o);
  ASSERT_TRUE(started(s.start()));
  std::array<calib::Sample, 64> out{};
  ASSERT_EQ(*s.read(out, kT0), 1u);
  EXPECT_EQ(*s.read(out, kT0 + 50 * kMs), 9u);
  for (int i = 1; i < 5; ++i) {
    const auto r = s.read(out, kT0 + (50 + i * 100) * kMs);
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(*r, 0u);
  }
}

TEST_F(Replay, LoopKeepsTimeIncreasing) {
  ReplayOptions o;
  o.path = write(10);  // t = 10.000 … 10.009, loop length 10 ms
  o.loop = true;
  ReplaySource s(o);
  ASSERT_TRUE(started(s.start()));
  std::array<calib::Sample, 64> out{};
  ASSERT_EQ(*s.read(out, kT0), 1u);
  const auto n = s.read(out, kT0 + 25 * kMs);  // rows 1..9, 0..9, 0..5
  ASSERT_EQ(*n, 25u);
  for (std::size_t i = 1; i < *n; ++i)
    EXPECT_GT(out[i].t_s, out[i - 1].t_s) << i;
  EXPECT_NEAR(out[9].t_s, 10.010, 1e-9);  // row 0 of the second pass
  EXPECT_EQ(out[9].sin_p, 0.0);
  EXPECT_EQ(s.loops(), 2u);
  EXPECT_EQ(s.sample_time_ns(out[24]), kT0 + 25 * kMs);
}

TEST_F(Replay, MalformedFileNamesTheLine) {
  const auto path = dir_ / "bad.csv";
  std::ofstream(path) << "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1\n0,1,1,1,1,0,0\n0.001,1,x,1,1,0,0\n";
  ReplayOptions o;
  o.path = path.string();
  ReplaySource s(o);
  const auto failed = s.start();
  ASSERT_FALSE(failed);
  const std::string& what = failed.error().message;
  EXPECT_NE(what.find("bad.csv:3:"), std::string::npos) << what;
}

TEST_F(Replay, MissingFileAndTooShortLoop) {
  ReplayOptions o;
  o.path = (dir_ / "nope.csv").string();
  ReplaySource s(o);
  const auto missing = s.start();
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("nope.csv"), std::string::npos) << missing.error().message;
  o.path = write(1);
  o.loop = true;
  ReplaySource one(o);
  const auto too_short = one.start();
  ASSERT_FALSE(too_short);
  EXPECT_NE(too_short.error().message.find("at least two samples"), std::string::npos)
      << too_short.error().message;
}

}  // namespace
}  // namespace agw::gateway::source::replay
