// The sampling-thread calls (take_calibration, observe → CalibCoreEngine::feed) allocate nothing:
// a counting global operator new in this test binary (agw_test_counting_new) checks 10 000 samples
// after warm-up, while a collection runs and while a new calibration is switched in.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "calib/tests/counting_new.hpp"
#include "gateway/commands/calib_core_engine.hpp"
#include "gateway/commands/tests/commands_test_support.hpp"

namespace agw::gateway::commands {
namespace {

calib::Sample sample(int i) {
  const double th = 0.01 * i;
  calib::Sample s;
  s.t_s = i * 1e-4;
  s.sin_p = 1.65 + 0.99 * std::sin(2 * th);
  s.sin_n = 1.65 - 0.99 * std::sin(2 * th);
  s.cos_p = 1.65 + 0.99 * std::cos(2 * th);
  s.cos_n = 1.65 - 0.99 * std::cos(2 * th);
  s.q0 = std::sin(th) < 0;
  s.q1 = std::cos(th) < 0;
  return s;
}

TEST(SamplingPath, CounterCounts) {
  const std::uint64_t before = agw::test::new_calls();
  auto* volatile p = new int(1);
  delete p;
  EXPECT_EQ(agw::test::new_calls() - before, 1u) << "the counting operator new is not in use";
}

TEST(SamplingPath, NoAllocationPerSample) {
  test::UnsecuredStoreParts parts;
  CalibCoreEngine engine(CalibCoreEngineConfig{4096});  // small: the decimation path runs too
  test::RecordingSink sink;
  test::ManualJobRunner jobs;
  CommandStateMachine machine(engine, parts.store, parts.security, jobs, sink, parts.clock,
                              parts.store.load());
  machine.handle(StartCalibration{Method::kEllipse, 100, 0});
  ASSERT_EQ(machine.state(), CalState::kCollecting);

  for (int i = 0; i < 1000; ++i) {  // warm-up
    (void)machine.take_calibration();
    machine.observe(sample(i), 0.0, 0.0, true, parts.clock.now());
  }
  std::uint64_t sampling = 0;  // operator new calls on the sampling side
  long swaps = 0;
  for (int i = 1000; i < 11000; ++i) {
    if (i == 6000) {  // a calibration change arrives in the middle (control side, may allocate)
      machine.handle(Abort{});
      machine.handle(SetDirection{Direction::kCw});
      machine.handle(ReadParameter{0});
    }
    const std::uint64_t before = agw::test::new_calls();
    if (machine.take_calibration() != nullptr) ++swaps;
    machine.observe(sample(i), 0.0, 0.0, true, parts.clock.now());
    sampling += agw::test::new_calls() - before;
  }
  EXPECT_EQ(sampling, 0u) << "allocations on the sampling path";
  EXPECT_GT(engine.stride(), 1u) << "the test must cover the decimation";
  EXPECT_EQ(swaps, 1) << "the new calibration must have been switched in once";
}

}  // namespace
}  // namespace agw::gateway::commands
