// Pipeline on an injected clock: frames at their cycle times (on the tick grid), their content
// decoded back through the codec, E2E valid, Status and SensorStale, latched Diagnostics flags,
// TxOverflow / CanErrorState from the transmitter, SecurityDisabled, pending responses retried.
#include "gateway/pipeline/pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "calib/sim/scenarios.hpp"
#include "gateway/pipeline/tests/pipeline_test_support.hpp"
#include "gateway/source/sim/sim_source.hpp"
#include "gateway/source/tests/source_test_support.hpp"
#include "protocol/e2e.hpp"

namespace agw::gateway::pipeline {
namespace {

using test::decoded;
using test::decoded_raw;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kT0 = 1'000'000 * kMs;  // an arbitrary CLOCK_MONOTONIC start

struct Rig {
  explicit Rig(source::SampleSource& source, PipelineConfig config = {}, CyclicFrameOptions fo = {},
               FrameTimingRecorder* timing = nullptr)
      : frames(test::project_encoder(fo)),
        pipeline(config, frames, source, tx, nullptr, calib::Calibration{}, nullptr, timing) {}
  /// Ticks every `tick_ms` from kT0 for `duration_ms` (a tick at t = 0 too).
  void run(std::int64_t from_ms, std::int64_t duration_ms, std::int64_t tick_ms = 1) {
    for (std::int64_t t = from_ms; t < from_ms + duration_ms; t += tick_ms)
      pipeline.tick(kT0 + t * kMs);
  }
  test::RecordingTransmitter tx;
  CyclicFrameEncoder frames;
  Pipeline pipeline;
};

TEST(Pipeline, FramesAtTheDbcCycleTimesOnTheTickGrid) {
  test::ScriptedSource source;
  Rig rig(source);
  rig.run(0, 1000);  // 1000 ticks of 1 ms
  const auto angle = rig.tx.with_id(0x190);
  const auto diag = rig.tx.with_id(0x191);
  // Deadlines 0, 10, …, 990 ms and 0, 100, …, 900 ms: exactly 100 and 10 frames.
  EXPECT_EQ(angle.size(), 100u);
  EXPECT_EQ(diag.size(), 10u);
  EXPECT_EQ(rig.pipeline.counters().late_frames, 0u);
  EXPECT_EQ(rig.pipeline.counters().samples,
            9991u);  // 10 kHz, t = 0 … 0.999 s due by the last tick
}

TEST(Pipeline, OneMillisecondCycleFromTheConfiguration) {
  test::ScriptedSource source;
  CyclicFrameOptions fo;
  fo.angle_data_cycle = std::chrono::milliseconds(1);
  Rig rig(source, {}, fo);
  rig.run(0, 500);
  EXPECT_EQ(rig.tx.with_id(0x190).size(), 500u);
}

TEST(Pipeline, LateTickSendsOneFrameForTheLatestDeadlineAndKeepsTheGrid) {
  test::ScriptedSource source;
  FrameTimingRecorder timing(64);
  Rig rig(source, {}, {}, &timing);
  auto& pipeline = rig.pipeline;
  auto& tx = rig.tx;
  rig.run(0, 100);
  const std::size_t before = tx.with_id(0x190).size();
  ASSERT_EQ(before, 10u);
  // 50 ms of ticks missing (a stalled process): the tick for 150 ms woke at 153 ms.
  pipeline.tick(TickTime{kT0 + 150 * kMs, kT0 + 153 * kMs});
  EXPECT_EQ(tx.with_id(0x190).size(), before + 1);  // one frame, no burst
  EXPECT_EQ(pipeline.counters().late_frames, 1u);
  EXPECT_EQ(pipeline.counters().skipped_deadlines, 5u);  // 100, 110, 120, 130, 140 ms
  for (std::int64_t t = 151; t < 200; ++t)
    pipeline.tick(kT0 + t * kMs);
  // The grid stayed where it was: 160, 170, 180, 190 ms.
  EXPECT_EQ(tx.with_id(0x190).size(), before + 5);
  ASSERT_EQ(timing.size(), 15u);
  const FrameTiming& late = timing.at(10);
  EXPECT_EQ(late.deadline_mono_ns, kT0 + 150 * kMs);  // served: the latest deadline due
  EXPECT_EQ(late.tick_due_mono_ns, kT0 + 150 * kMs);
  EXPECT_EQ(late.wake_mono_ns, kT0 + 153 * kMs);
  EXPECT_EQ(late.skipped, 5u);
  EXPECT_GE(late.send_mono_ns, 0);
  for (std::size_t i = 11; i < timing.size(); ++i) {
    EXPECT_EQ(timing.at(i).deadline_mono_ns,
              kT0 + (150 + 10 * static_cast<std::int64_t>(i - 10)) * kMs);
    EXPECT_EQ(timing.at(i).skipped, 0u);
  }
  for (std::size_t i = 0; i < 10; ++i)
    EXPECT_EQ(timing.at(i).deadline_mono_ns, kT0 + 10 * static_cast<std::int64_t>(i) * kMs);
}

TEST(Pipeline, FramesFollowTheTickDeadlineNotTheWakeUp) {
  // Every tick wakes 0.8 ms after its deadline: frames still serve the deadline grid, none is
  // late, and the record keeps the three times apart.
  test::ScriptedSource source;
  FrameTimingRecorder timing(64);
  Rig rig(source, {}, {}, &timing);
  auto& pipeline = rig.pipeline;
  timing.set_realtime_offset(1'000'000'000);
  for (std::int64_t t = 0; t < 100; ++t)
    pipeline.tick(TickTime{kT0 + t * kMs, kT0 + t * kMs + 800'000});
  ASSERT_EQ(timing.size(), 10u);
  EXPECT_EQ(pipeline.counters().late_frames, 0u);
  for (std::size_t i = 0; i < timing.size(); ++i) {
    const FrameTiming& r = timing.at(i);
    EXPECT_EQ(r.deadline_mono_ns, kT0 + 10 * static_cast<std::int64_t>(i) * kMs);
    EXPECT_EQ(r.tick_due_mono_ns, r.deadline_mono_ns);
    EXPECT_EQ(r.wake_mono_ns, r.deadline_mono_ns + 800'000);
    EXPECT_EQ(r.send_real_ns, r.send_mono_ns + 1'000'000'000);
    EXPECT_EQ(r.sequence, i);
  }
  // The send times: the recorder's clock (no calibration here: one clock read per frame).
  EXPECT_EQ(timing.clock_reads(), 10u);
}

TEST(Pipeline, FramesDueInOneTickLeaveInOneBatch) {
  test::ScriptedSource source;
  Rig rig(source);
  const auto& tx = rig.tx;
  const auto& pipeline = rig.pipeline;
  rig.run(0, 1000);
  // 100 AngleData and 10 Diagnostics frames; the 10 ticks with both made one call each.
  EXPECT_EQ(tx.with_id(0x190).size(), 100u);
  EXPECT_EQ(tx.with_id(0x191).size(), 10u);
  EXPECT_EQ(pipeline.counters().send_calls, 100u);
  EXPECT_EQ(tx.batches, 100u);
}

TEST(Pipeline, AngleDataFollowsTheSensorAndPassesE2E) {
  test::ScriptedSource source;  // ideal sensor, 360 deg/s; default calibration fits it exactly
  Rig rig(source);
  rig.run(0, 2000);
  const auto& codec = rig.frames.angle_data_codec();
  protocol::E2EChecker checker(rig.frames.angle_data_e2e());
  const auto frames = rig.tx.with_id(0x190);
  ASSERT_EQ(frames.size(), 200u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto r = checker.check(frames[i].payload());
    ASSERT_EQ(r.status, protocol::E2EStatus::kOk)  // also the first: counter 0 after 14
        << "frame " << i << ": " << protocol::to_string(r.status);
    EXPECT_EQ(decoded_raw(codec, frames[i], "AliveCounter"), i % 15);
    EXPECT_EQ(decoded_raw(codec, frames[i], "SecurityDisabled"), 0u);
  }
  // Frame k (k ≥ 1) at t = 10k ms carries the last sample due, t = 10k ms (a tick at exactly
  // the sample time delivers it). Tolerance: 0.05° — an ideal sensor leaves only the tracking
  // filter's lag at 360 deg/s and the 0.01° quantisation.
  for (std::size_t k = 20; k < frames.size(); ++k) {
    const double t = static_cast<double>(k) * 0.010;
    const double angle = decoded(codec, frames[k], "Angle");
    double err = std::fmod(angle - source.truth_deg(t) + 540.0, 360.0) - 180.0;
    EXPECT_LT(std::abs(err), 0.05) << "frame " << k;
    // Status NOT_CALIBRATED: the default calibration is in use.
    EXPECT_EQ(decoded_raw(codec, frames[k], "Status"), 1u);
    EXPECT_NEAR(decoded(codec, frames[k], "Velocity"), 360.0, 1.0);
    const double frac = t - std::floor(t);
    if (frac > 0.05 && frac < 0.95) {  // away from the 0°/360° edge of a turn
      EXPECT_EQ(decoded(codec, frames[k], "Turns"), std::floor(t)) << "frame " << k;
    }
  }
}

TEST(Pipeline, StaleSourceFaultsAndLatchesSensorStale) {
  test::ScriptedSource source;
  source.stop_after_s = 0.2;  // the sensor goes silent after 200 ms
  PipelineConfig pc;
  pc.stale_timeout = std::chrono::milliseconds(30);
  Rig rig(source, pc);
  rig.run(0, 1000);
  const auto& ac = rig.frames.angle_data_codec();
  const auto& dc = rig.frames.diagnostics_codec();
  const auto angle = rig.tx.with_id(0x190);
  // Last sample at 200 ms; the tick at 231 ms is the first with now − last arrival > 30 ms, so
  // the frames at 190…230 ms carry an angle, those from 240 ms on are FAULT with Angle SNA.
  for (std::size_t k = 1; k < angle.size(); ++k) {
    const bool stale = k * 10 >= 240;
    EXPECT_EQ(decoded_raw(ac, angle[k], "Status"), stale ? 4u : 1u) << "frame " << k;
    if (stale) {
      EXPECT_EQ(decoded_raw(ac, angle[k], "Angle"), 65535u) << "frame " << k;
    }
  }
  const auto diag = rig.tx.with_id(0x191);
  ASSERT_EQ(diag.size(), 10u);
  EXPECT_EQ(decoded_raw(dc, diag[2], "SensorStale"), 0u);  // 200 ms
  EXPECT_EQ(decoded_raw(dc, diag[3], "SensorStale"), 1u);  // 300 ms
  EXPECT_EQ(decoded_raw(dc, diag[9], "SensorStale"), 1u);
  EXPECT_EQ(rig.pipeline.counters().stale_periods, 1u);
}

TEST(Pipeline, NoSampleAtAllIsFaultFromTheFirstFrame) {
  test::ScriptedSource source;
  source.fail_reads = true;
  Rig rig(source);
  rig.run(0, 100);
  const auto angle = rig.tx.with_id(0x190);
  ASSERT_FALSE(angle.empty());
  EXPECT_EQ(decoded_raw(rig.frames.angle_data_codec(), angle[0], "Status"), 4u);
  EXPECT_EQ(decoded_raw(rig.frames.angle_data_codec(), angle[0], "Angle"), 65535u);
  EXPECT_EQ(rig.pipeline.counters().source_errors, 100u);  // read again on every tick
}

TEST(Pipeline, DiagnosticFlagsAreLatchedBetweenDiagnosticsFrames) {
  // fault-diagnostic-band: the outputs sit in the diagnostic band for t in [2, 4) s. Run the
  // sim with a shorter fault (5 ms, between two Diagnostics frames): the flag must appear in
  // exactly the next Diagnostics frame, although no frame was sent while it was active.
  auto sc = calib::sim::named_scenario("fault-diagnostic-band");
  ASSERT_TRUE(sc.has_value());
  sc->faults[0].start_s = 0.520;
  sc->faults[0].end_s = 0.525;
  source::sim::SimSource source(*sc);
  ASSERT_TRUE(source::started(source.start()));
  Rig rig(source);
  rig.run(0, 1000);
  const auto& dc = rig.frames.diagnostics_codec();
  const auto diag = rig.tx.with_id(0x191);
  ASSERT_EQ(diag.size(), 10u);
  for (std::size_t k = 0; k < diag.size(); ++k)
    EXPECT_EQ(decoded_raw(dc, diag[k], "DiagnosticBand"), k == 6 ? 1u : 0u)
        << "frame at " << k * 100 << " ms";
  // AngleData: the frame at 530 ms reports DEGRADED (a flag since the previous AngleData frame,
  // valid again now).
  const auto& ac = rig.frames.angle_data_codec();
  const auto angle = rig.tx.with_id(0x190);
  EXPECT_EQ(decoded_raw(ac, angle[53], "Status"), 3u);
  EXPECT_EQ(decoded_raw(ac, angle[51], "Status"), 1u);
}

TEST(Pipeline, FaultScenarioGivesFaultStatusAndTheFlag) {
  auto sc = calib::sim::named_scenario("fault-stuck-signal");  // frozen outputs in [2, 4) s
  ASSERT_TRUE(sc.has_value());
  source::sim::SimSource source(*sc);
  ASSERT_TRUE(source::started(source.start()));
  Rig rig(source);
  rig.run(0, 3000);
  const auto& ac = rig.frames.angle_data_codec();
  const auto& dc = rig.frames.diagnostics_codec();
  const auto angle = rig.tx.with_id(0x190);
  const auto diag = rig.tx.with_id(0x191);
  // stuck_timeout 50 ms: by 2.1 s the signal counts as stuck.
  EXPECT_EQ(decoded_raw(ac, angle[210], "Status"), 4u);
  EXPECT_EQ(decoded_raw(ac, angle[210], "Angle"), 65535u);
  EXPECT_EQ(decoded_raw(dc, diag[22], "SignalStuck"), 1u);
  EXPECT_EQ(decoded_raw(dc, diag[15], "SignalStuck"), 0u);
}

TEST(Pipeline, TxOverflowAndCanStateComeFromTheTransmitter) {
  test::ScriptedSource source;
  Rig rig(source);
  rig.run(0, 50);
  rig.tx.result = can::SendResult::kQueueFull;  // 20 ms of a full TX queue
  rig.run(50, 20);
  rig.tx.result = can::SendResult::kSent;
  rig.tx.state = can::CanErrorState::kBusOff;
  rig.run(70, 100);
  const auto& dc = rig.frames.diagnostics_codec();
  const auto diag = rig.tx.with_id(0x191);
  ASSERT_EQ(diag.size(), 2u);  // at 0 and 100 ms
  EXPECT_EQ(decoded_raw(dc, diag[0], "TxOverflow"), 0u);
  EXPECT_EQ(decoded_raw(dc, diag[1], "TxOverflow"), 1u);
  EXPECT_EQ(decoded_raw(dc, diag[1], "CanErrorState"), 3u);
  EXPECT_EQ(rig.pipeline.counters().frames_not_sent, 2u);  // AngleData at 50 and 60 ms
}

TEST(Pipeline, SecurityDisabledBit) {
  test::ScriptedSource source;
  PipelineConfig pc;
  pc.security_disabled = true;
  Rig rig(source, pc);
  rig.run(0, 30);
  for (const auto& f : rig.tx.with_id(0x190))
    EXPECT_EQ(decoded_raw(rig.frames.angle_data_codec(), f, "SecurityDisabled"), 1u);
}

TEST(Pipeline, EndOfStreamIsReported) {
  class Ending final : public source::SampleSource {
   public:
    std::string_view name() const noexcept override { return "ending"; }
    std::expected<void, source::SourceError> start() override { return {}; }
    void stop() noexcept override {}
    std::expected<std::size_t, std::error_code> read(std::span<calib::Sample>,
                                                     std::int64_t) noexcept override {
      return std::unexpected(make_error_code(source::SourceErrc::kEndOfStream));
    }
    source::SourceCounters counters() const noexcept override { return {}; }
  } source;
  Rig rig(source);
  EXPECT_EQ(rig.pipeline.tick(kT0), TickOutcome::kEndOfStream);
  EXPECT_EQ(rig.pipeline.counters().source_errors, 0u);
}

}  // namespace
}  // namespace agw::gateway::pipeline
