// The per-sample path: no heap allocation per sample or per frame in steady state. The real
// parts — the sim source, the pipeline, the command state machine with the real calibration
// engine, the response queue and the frame codecs — run on an injected clock into a fake CAN
// transmitter; global operator new is counted over 10 000 ticks (100 000 samples, 10 000
// AngleData frames at a 1 ms cycle, 100 Diagnostics frames) after warm-up, with commands
// (READ_PARAMETER, REQUEST_SEED, START_CALIBRATION and ABORT) arriving as CAN frames and the
// progress frames they cause.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "calib/sim/scenarios.hpp"
#include "calib/tests/counting_new.hpp"
#include "gateway/commands/calib_core_engine.hpp"
#include "gateway/commands/command_frames.hpp"
#include "gateway/commands/command_state_machine.hpp"
#include "gateway/commands/job_runner.hpp"
#include "gateway/pipeline/pipeline.hpp"
#include "gateway/pipeline/response_queue.hpp"
#include "gateway/pipeline/tests/pipeline_test_support.hpp"
#include "gateway/security/security_session.hpp"
#include "gateway/source/sim/sim_source.hpp"
#include "gateway/source/tests/source_test_support.hpp"
#include "gateway/store/calibration_store.hpp"

namespace agw::gateway::pipeline {
namespace {

constexpr std::int64_t kMs = 1'000'000;

protocol::CanFrame command(std::initializer_list<std::uint8_t> bytes) {
  protocol::CanFrame f;
  f.id = 0x6F0;
  f.len = 8;
  std::size_t i = 0;
  for (std::uint8_t b : bytes)
    f.data[i++] = b;
  return f;
}

TEST(PipelineAllocation, NoneInSteadyStateOverTenThousandTicks) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("agw-alloc-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);

  const auto db = test::parse_dbc(test::project_dbc_text());
  CyclicFrameOptions fo;
  fo.angle_data_cycle = std::chrono::milliseconds(1);  // one AngleData frame per tick
  auto frames = CyclicFrameEncoder::create(db, fo);
  ASSERT_TRUE(frames) << frames.error();
  auto codec = commands::CommandFrameCodec::create(db);
  ASSERT_TRUE(codec) << codec.error();

  auto scenario = calib::sim::named_scenario("demo");
  ASSERT_TRUE(scenario);
  source::sim::SimSource source(*scenario);
  ASSERT_TRUE(source::started(source.start()));

  test::RecordingTransmitter tx;
  tx.record = false;
  security::SteadyClock clock;
  security::SystemRandom random;
  store::PosixFileSystem fs;
  store::CalibrationStore store((dir / "cal.json").string(), fs);
  const store::LoadResult loaded = store.load();
  security::SecuritySession security = security::SecuritySession::disabled(clock, random);
  commands::CalibCoreEngine engine;
  ResponseQueue responses(*codec, tx, clock);
  commands::WorkerThread worker;
  commands::CommandStateMachine machine(engine, store, security, worker, responses, clock, loaded);
  Pipeline pipeline(PipelineConfig{}, *frames, source, tx, &machine, machine.in_effect(),
                    &responses);

  const std::int64_t t0 = 5'000 * kMs;
  std::int64_t t = t0;
  const auto run_ticks = [&](int n) {
    for (int i = 0; i < n; ++i, t += kMs) {
      pipeline.tick(t);
      if (i % 10 == 0) machine.poll();
    }
  };
  // Warm-up: every path once (frames, a command of each kind used below, a progress frame).
  run_ticks(500);
  commands::dispatch_frame(*codec, machine, command({10, 0}));
  commands::dispatch_frame(*codec, machine, command({11}));
  commands::dispatch_frame(*codec, machine,
                           command({1, 0, 100}));  // START ELLIPSE, 100 revolutions
  run_ticks(500);
  commands::dispatch_frame(*codec, machine, command({2}));  // ABORT
  run_ticks(100);

  // The counting operator new is in this binary (else the test could not fail).
  const std::uint64_t probe = agw::test::new_calls();
  void* canary = ::operator new(16);  // a call, not a new-expression: never elided
  EXPECT_EQ(agw::test::new_calls(), probe + 1);
  ::operator delete(canary);

  const std::uint64_t frames_before = tx.count;
  const std::uint64_t samples_before = pipeline.counters().samples;
  const std::uint64_t news_before = agw::test::new_calls();
  for (int block = 0; block < 10; ++block) {
    run_ticks(500);
    commands::dispatch_frame(*codec, machine, command({10, static_cast<std::uint8_t>(block % 8)}));
    commands::dispatch_frame(*codec, machine, command({11}));
    commands::dispatch_frame(*codec, machine,
                             command({1, 0, 100}));  // START (progress frames follow)
    run_ticks(500);
    commands::dispatch_frame(*codec, machine, command({2}));  // ABORT
  }
  const std::uint64_t news = agw::test::new_calls() - news_before;
  const std::uint64_t frames_sent = tx.count - frames_before;
  const std::uint64_t samples = pipeline.counters().samples - samples_before;

  EXPECT_EQ(news, 0u) << "operator new calls in steady state";
  // The test must have done what it claims: ≥ 10 000 samples and frames, commands answered.
  EXPECT_GE(samples, 100'000u);
  EXPECT_GE(frames_sent, 10'000u + 100u + 40u);
  EXPECT_GE(responses.counters().responses, 40u + 3u);
  EXPECT_EQ(pipeline.counters().frames_not_sent, 0u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace agw::gateway::pipeline
