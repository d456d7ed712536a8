// CommandStateMachine behaviour beyond the state table: bad arguments, security interplay,
// progress and result frames, fit failures, abort during a fit, persistence failures, the
// zero/direction arithmetic, multipoint points, and a threaded run with a real worker.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <thread>

#include "gateway/commands/command_state_machine.hpp"
#include "gateway/commands/tests/commands_test_support.hpp"

namespace agw::gateway::commands {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

class Machine : public test::MachineFixture {
 protected:
  /// Sends a command that must be refused with `nack` and change nothing.
  void expect_refused(const Command& c, Result nack, bool tick = true) {
    if (tick) sample_tick();
    const MachineSnapshot before = machine_->snapshot();
    const test::EngineCalls calls = engine_.calls;
    const std::string file = test::read_bytes((dir_ / "cal.json").string());
    const Response r = send(c);
    EXPECT_EQ(r.result, nack) << to_string(code_of(c)) << ": got " << to_string(r.result);
    EXPECT_EQ(machine_->snapshot(), before) << to_string(code_of(c));
    EXPECT_EQ(engine_.calls, calls);
    EXPECT_EQ(test::read_bytes((dir_ / "cal.json").string()), file);
    EXPECT_EQ(machine_->take_calibration(), nullptr);
  }
  std::vector<Response> unasked_since(std::size_t from) const {
    return {sink_.responses.begin() + static_cast<std::ptrdiff_t>(from), sink_.responses.end()};
  }
};

TEST_F(Machine, StartsIdleWithTheStoredCalibration) {
  EXPECT_EQ(machine_->state(), CalState::kIdle);
  EXPECT_EQ(machine_->in_effect(), test::stored_calibration());
  EXPECT_FALSE(machine_->calibration_invalid());
  EXPECT_EQ(machine_->security_state(), security::SecurityState::kLocked);
  EXPECT_TRUE(sink_.responses.empty()) << "nothing is sent unasked at start";
}

TEST_F(Machine, CorruptStoreStartsWithDefaultsAndInvalidFlag) {
  initial_ = store::decode_calibration_file("garbage", "x");
  make_machine();
  EXPECT_TRUE(machine_->calibration_invalid());
  EXPECT_EQ(machine_->in_effect(), calib::Calibration{});
  // A fit clears the indication; ABORT of that fit brings it back with the defaults.
  reach(CalState::kFitted);
  EXPECT_FALSE(machine_->calibration_invalid());
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_TRUE(machine_->calibration_invalid());
  EXPECT_EQ(machine_->in_effect(), calib::Calibration{});
}

TEST_F(Machine, SamplingSideGetsEveryNewCalibrationOnce) {
  const calib::Calibration* first = machine_->take_calibration();
  EXPECT_EQ(first, nullptr) << "the fixture's sample_tick took the initial one";
  reach(CalState::kFitted);
  const calib::Calibration* c = machine_->take_calibration();
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(*c, test::FakeEngine::default_outcome().calibration);
  EXPECT_EQ(machine_->take_calibration(), nullptr);
}

TEST_F(Machine, BadArgumentsInEveryStateChangeNothing) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Command bad[] = {
      StartCalibration{static_cast<Method>(3), 3, 0},
      StartCalibration{Method::kEllipse, 0, 0},
      StartCalibration{Method::kHarmonicConstantSpeed, 101, 0},
      // Self-calibration needs 2 revolutions to tell the drive's motion from the sensor error.
      StartCalibration{Method::kHarmonicConstantSpeed, 1, 0},
      StartCalibration{Method::kHarmonicConstantSpeed, 0, 0},
      StartCalibration{Method::kEllipse, 255, 0},
      AddPoint{-0.01},
      AddPoint{360.0},
      AddPoint{nan},
      SetZero{360.0},
      SetZero{-1.0},
      SetZero{nan},
      SetDirection{static_cast<Direction>(2)},
      ReadParameter{13},
      ReadParameter{31},
      ReadParameter{80},
      ReadParameter{255},
  };
  for (const CalState state : {CalState::kIdle, CalState::kCollecting, CalState::kFitting,
                               CalState::kFitted, CalState::kSaved}) {
    SCOPED_TRACE(to_string(state));
    make_machine();
    reach(state, Method::kMultipoint);
    for (const Command& c : bad)
      expect_refused(c, Result::kNackBadArgument);
  }
}

TEST_F(Machine, MinimumRevolutionsDependOnTheMethod) {
  unlock();
  EXPECT_EQ(send(StartCalibration{Method::kEllipse, 1, 0}).result, Result::kAck);
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_EQ(send(StartCalibration{Method::kHarmonicConstantSpeed, 1, 0}).result,
            Result::kNackBadArgument);
  EXPECT_EQ(send(StartCalibration{Method::kHarmonicConstantSpeed, 2, 0}).result, Result::kAck);
  EXPECT_EQ(engine_.plan.revolutions, 2u);
}

TEST_F(Machine, RevolutionsAreIgnoredForMultipoint) {
  unlock();
  EXPECT_EQ(send(StartCalibration{Method::kMultipoint, 0, 0}).result, Result::kAck);
  EXPECT_EQ(engine_.plan.method, Method::kMultipoint);
}

TEST_F(Machine, HarmonicOrdersZeroMeansOneToEight) {
  unlock();
  EXPECT_EQ(send(StartCalibration{Method::kHarmonicConstantSpeed, 5, 0}).result, Result::kAck);
  EXPECT_EQ(engine_.plan, (CollectionPlan{Method::kHarmonicConstantSpeed, 5, 0x00FF}));
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_EQ(send(StartCalibration{Method::kHarmonicConstantSpeed, 100, 0x8001}).result,
            Result::kAck);
  EXPECT_EQ(engine_.plan.harmonic_mask, 0x8001);
  EXPECT_EQ(engine_.plan.revolutions, 100u);
  EXPECT_EQ(engine_.began_with, test::stored_calibration());
}

TEST_F(Machine, ReadParameterEchoesIndexAndValue) {
  Response r = send(ReadParameter{static_cast<std::uint8_t>(ParameterIndex::kStoreGeneration)});
  EXPECT_EQ(r.result, Result::kAck);
  EXPECT_EQ(std::get<ParameterPayload>(r.payload), (ParameterPayload{11, std::uint32_t{1}}));
  reach(CalState::kSaved);
  r = send(ReadParameter{static_cast<std::uint8_t>(ParameterIndex::kStoreGeneration)});
  EXPECT_EQ(std::get<ParameterPayload>(r.payload).value, ParameterNumber{std::uint32_t{2}});
  r = send(ReadParameter{static_cast<std::uint8_t>(ParameterIndex::kDbcRevision)});
  EXPECT_EQ(std::get<ParameterPayload>(r.payload), (ParameterPayload{12, kDbcContractRevision}));
  r = send(ReadParameter{static_cast<std::uint8_t>(ParameterIndex::kBetaDeg)});
  EXPECT_TRUE(std::holds_alternative<float>(std::get<ParameterPayload>(r.payload).value));
  // Every undefined index: NACK_BAD_ARGUMENT echoing it (the frame layer passes it on).
  for (unsigned i = 0; i < 256; ++i) {
    if (i <= 12 || (i >= 32 && i <= 79)) continue;
    r = send(ReadParameter{static_cast<std::uint8_t>(i)});
    EXPECT_EQ(r.result, Result::kNackBadArgument) << i;
    EXPECT_EQ(std::get<ParameterPayload>(r.payload).index, i);
  }
}

// ---- security interplay ---------------------------------------------------------------------

TEST_F(Machine, GuardedCommandsNeedTheUnlock) {
  expect_refused(StartCalibration{Method::kEllipse, 3, 0}, Result::kNackLocked);
  expect_refused(ResetDefaults{}, Result::kNackLocked);
  unlock();
  EXPECT_EQ(send(StartCalibration{Method::kEllipse, 3, 0}).result, Result::kAck);
}

TEST_F(Machine, LockedBeatsBusyAndWrongState) {
  reach(CalState::kFitting);
  clock_.advance(security::kUnlockTimeout);
  expect_refused(Save{}, Result::kNackLocked);
  expect_refused(Finish{}, Result::kNackLocked);
}

TEST_F(Machine, AcceptedCommandsKeepTheUnlockAliveRefusedOnesDoNot) {
  unlock();
  for (int i = 0; i < 10; ++i) {
    clock_.advance(seconds(50));
    EXPECT_EQ(send(ReadParameter{0}).result, Result::kAck);
  }
  EXPECT_EQ(machine_->security_state(), security::SecurityState::kUnlocked);
  clock_.advance(seconds(50));
  EXPECT_EQ(send(ReadParameter{99}).result, Result::kNackBadArgument);
  clock_.advance(seconds(10));
  EXPECT_EQ(machine_->security_state(), security::SecurityState::kLocked)
      << "a refused command must not extend the unlock";
}

TEST_F(Machine, UnlockExpiringDuringCollectionLocksFinishNotAbort) {
  reach(CalState::kCollecting);
  clock_.advance(security::kUnlockTimeout);
  expect_refused(Finish{}, Result::kNackLocked);
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_EQ(machine_->state(), CalState::kIdle);
  EXPECT_EQ(engine_.calls.stop, 1);
}

TEST_F(Machine, WrongKeysLockOutThroughTheMachine) {
  for (int i = 0; i < security::kMaxFailedKeys; ++i) {
    const Response seed = send(RequestSeed{});
    ASSERT_EQ(seed.result, Result::kAck);
    EXPECT_NE(std::get<SeedPayload>(seed.payload).seed, 0u);
    const Response key =
        send(SendKey{~compute_key(test::test_secret(), std::get<SeedPayload>(seed.payload).seed)});
    EXPECT_EQ(key.result, Result::kNackWrongKey);
    EXPECT_EQ(key.security_state, i + 1 == security::kMaxFailedKeys
                                      ? security::SecurityState::kLockedOut
                                      : security::SecurityState::kLocked);
  }
  const Response seed = send(RequestSeed{});
  EXPECT_EQ(seed.result, Result::kNackLockedOut);
  EXPECT_EQ(std::get<SeedPayload>(seed.payload).seed, 0u);
  expect_refused(SendKey{0}, Result::kNackLockedOut);
  expect_refused(StartCalibration{Method::kEllipse, 3, 0}, Result::kNackLocked);
  clock_.advance(security::kLockoutDuration);
  unlock();
}

TEST_F(Machine, SeedWhileUnlockedIsZero) {
  unlock();
  const Response r = send(RequestSeed{});
  EXPECT_EQ(r.result, Result::kAck);
  EXPECT_EQ(std::get<SeedPayload>(r.payload).seed, 0u);
  EXPECT_EQ(r.security_state, security::SecurityState::kUnlocked);
}

TEST_F(Machine, InsecureModeAllowsEverythingAndSaysSo) {
  make_machine(/*secured=*/false);
  const Response r = send(StartCalibration{Method::kEllipse, 1, 0});
  EXPECT_EQ(r.result, Result::kAck);
  EXPECT_EQ(r.security_state, security::SecurityState::kDisabled);
  clock_.advance(std::chrono::hours(2));
  EXPECT_EQ(send(Finish{}).result, Result::kAck);
}

// ---- collection, progress and results --------------------------------------------------------

TEST_F(Machine, ProgressFramesAreUnaskedRateLimitedAndEndInAFit) {
  reach(CalState::kCollecting);
  const std::size_t mark = sink_.responses.size();
  machine_->poll();
  EXPECT_EQ(sink_.responses.size(), mark) << "no progress yet: nothing sent";

  clock_.advance(milliseconds(100));
  engine_.next_progress = {0.3, 10, 0, false};
  machine_->poll();
  machine_->poll();  // unchanged: no second frame
  ASSERT_EQ(sink_.responses.size(), mark + 1);
  Response p = sink_.responses.back();
  EXPECT_EQ(p.command, 240);
  EXPECT_EQ(p.result, Result::kAck);
  EXPECT_EQ(p.cal_state, CalState::kCollecting);
  EXPECT_EQ(std::get<ProgressPayload>(p.payload), (ProgressPayload{10, 0.3, 0}));

  clock_.advance(milliseconds(10));  // within the interval: held back
  engine_.next_progress = {0.6, 20, 0, false};
  machine_->poll();
  EXPECT_EQ(sink_.responses.size(), mark + 1);
  clock_.advance(milliseconds(40));
  machine_->poll();
  ASSERT_EQ(sink_.responses.size(), mark + 2);
  EXPECT_EQ(std::get<ProgressPayload>(sink_.responses.back().payload).percent, 20);

  // Revolutions covered: the 100 % frame at once, then the fit starts by itself.
  engine_.next_progress = {3.0, 100, 0, true};
  machine_->poll();
  ASSERT_EQ(sink_.responses.size(), mark + 3);
  EXPECT_EQ(std::get<ProgressPayload>(sink_.responses.back().payload).percent, 100);
  EXPECT_EQ(machine_->state(), CalState::kFitting);
  EXPECT_EQ(engine_.calls.stop, 1);
  EXPECT_EQ(engine_.calls.fit, 0) << "the fit runs on the worker, not in poll()";
  ASSERT_EQ(jobs_.jobs.size(), 1u);

  // Fit result: one CALIBRATION_RESULT per figure, ascending, then FITTED. The engine gave no
  // verdict: the machine adds QUALITY GOOD.
  const std::size_t before_result = sink_.responses.size();
  finish_jobs();
  const auto frames = unasked_since(before_result);
  ASSERT_EQ(frames.size(), 5u);
  const ResultIndex expected[] = {ResultIndex::kMethod, ResultIndex::kSampleCount,
                                  ResultIndex::kRmsRadialResidualMv, ResultIndex::kQuality};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(frames[i].command, 241);
    EXPECT_EQ(frames[i].result, Result::kAck);
    EXPECT_EQ(frames[i].cal_state, CalState::kFitted);
    if (i < 4) {
      EXPECT_EQ(std::get<ResultPayload>(frames[i].payload).index, expected[i]);
    }
  }
  EXPECT_EQ(std::get<ResultPayload>(frames[1].payload).value, 20000.0f);
  EXPECT_EQ(std::get<ResultPayload>(frames[3].payload).value,
            static_cast<float>(FitQuality::kGood));
  // The sequence ends with END_OF_RESULTS, counting the figures before it.
  EXPECT_EQ(std::get<ResultsEndPayload>(frames[4].payload), (ResultsEndPayload{4}));
  EXPECT_EQ(machine_->state(), CalState::kFitted);
  EXPECT_EQ(machine_->in_effect(), test::FakeEngine::default_outcome().calibration);
  machine_->poll();
  EXPECT_EQ(sink_.responses.size(), before_result + 5) << "results are sent once";
}

TEST_F(Machine, FitFiguresGoOutInAscendingOrderWithTheEnginesVerdict) {
  FitOutcome o = test::FakeEngine::default_outcome();
  o.figures.set(ResultIndex::kLeakageEstimateDeg, 0.001);
  o.figures.set(ResultIndex::kMeanSpeedDps, 720.0);
  o.figures.set(ResultIndex::kMotionWarnings, 8.0);
  o.figures.set(ResultIndex::kQuality, static_cast<double>(FitQuality::kWarning));
  engine_.fit_result = o;
  reach(CalState::kFitting, Method::kHarmonicConstantSpeed);
  const std::size_t mark = sink_.responses.size();
  finish_jobs();
  const auto frames = unasked_since(mark);
  std::vector<unsigned> indices;
  for (const Response& f : frames) {
    if (const auto* p = std::get_if<ResultPayload>(&f.payload)) {
      indices.push_back(static_cast<unsigned>(p->index));
      EXPECT_EQ(p->value, o.figures.value(p->index)) << static_cast<unsigned>(p->index);
    }
  }
  EXPECT_EQ(indices, (std::vector<unsigned>{0, 1, 3, 11, 13, 15, 29}));
  EXPECT_EQ(std::get<ResultsEndPayload>(frames.back().payload), (ResultsEndPayload{7}));
}

TEST_F(Machine, FitFailuresAreReportedAndKeepTheOldCalibration) {
  const std::pair<FitFailure, Result> cases[] = {
      {FitFailure::kInsufficientData, Result::kNackFitInsufficientData},
      {FitFailure::kFitFailed, Result::kNackFitFailed},
      {FitFailure::kPointSpacing, Result::kNackPointSpacing},
  };
  for (const auto& [failure, nack] : cases) {
    make_machine();
    engine_.fit_result = std::unexpected(FitRefusal{failure, 0, {}, {}});
    reach(CalState::kFitting, Method::kMultipoint);
    const std::size_t mark = sink_.responses.size();
    finish_jobs();
    const auto frames = unasked_since(mark);
    ASSERT_EQ(frames.size(), 3u);
    for (const Response& f : frames) {
      EXPECT_EQ(f.command, 241);
      EXPECT_EQ(f.result, nack);
      EXPECT_EQ(f.cal_state, CalState::kIdle);
    }
    EXPECT_EQ(std::get<ResultPayload>(frames[0].payload),
              (ResultPayload{ResultIndex::kMethod, 2.0f}));
    EXPECT_EQ(std::get<ResultPayload>(frames[1].payload),
              (ResultPayload{ResultIndex::kQuality, static_cast<float>(FitQuality::kRefused)}));
    EXPECT_EQ(std::get<ResultsEndPayload>(frames[2].payload), (ResultsEndPayload{2}));
    EXPECT_EQ(machine_->state(), CalState::kIdle);
    EXPECT_EQ(machine_->in_effect(), test::stored_calibration());
    EXPECT_EQ(machine_->take_calibration(), nullptr);
    engine_.fit_result = test::FakeEngine::default_outcome();
  }
}

TEST_F(Machine, ARefusalCarriesItsReasonAndFiguresAndIsLogged) {
  FitRefusal refusal{FitFailure::kFitFailed, 17, "the shaft stopped", {}};
  refusal.figures.set(ResultIndex::kMinSpeedDps, 0.5);
  refusal.figures.set(ResultIndex::kQuality, 0.0);  // the machine's verdict wins
  engine_.fit_result = std::unexpected(refusal);
  reach(CalState::kFitting, Method::kHarmonicConstantSpeed);
  const std::size_t mark = sink_.responses.size();
  finish_jobs();
  const auto frames = unasked_since(mark);
  ASSERT_EQ(frames.size(), 5u);
  const ResultPayload expected[] = {
      {ResultIndex::kMethod, 1.0f},
      {ResultIndex::kQuality, static_cast<float>(FitQuality::kRefused)},
      {ResultIndex::kRefusalReason, 17.0f},
      {ResultIndex::kMinSpeedDps, 0.5f}};
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(frames[i].result, Result::kNackFitFailed);
    EXPECT_EQ(std::get<ResultPayload>(frames[i].payload), expected[i]) << i;
  }
  EXPECT_EQ(frames[4].result, Result::kNackFitFailed);
  EXPECT_EQ(std::get<ResultsEndPayload>(frames[4].payload), (ResultsEndPayload{4}));
  ASSERT_FALSE(log_.empty());
  EXPECT_EQ(log_.back(), "calibration fit refused (NACK_FIT_FAILED): the shaft stopped");
}

TEST_F(Machine, AbortDuringFitDropsTheResultAndStaysBusyUntilItEnds) {
  reach(CalState::kFitting);
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_EQ(machine_->state(), CalState::kIdle);
  expect_refused(StartCalibration{Method::kEllipse, 3, 0}, Result::kNackBusy);
  EXPECT_EQ(send(Abort{}).result, Result::kAck) << "ABORT in IDLE: ACK, no change";
  const std::size_t mark = sink_.responses.size();
  finish_jobs();
  EXPECT_EQ(sink_.responses.size(), mark) << "an aborted fit sends nothing";
  EXPECT_EQ(machine_->in_effect(), test::stored_calibration());
  EXPECT_EQ(machine_->take_calibration(), nullptr);
  EXPECT_EQ(send(StartCalibration{Method::kEllipse, 3, 0}).result, Result::kAck);
}

TEST_F(Machine, AbortAfterFitReturnsToTheCalibrationBeforeStart) {
  reach(CalState::kFitted);
  ASSERT_NE(machine_->in_effect(), test::stored_calibration());
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_EQ(machine_->in_effect(), test::stored_calibration());
  const calib::Calibration* c = machine_->take_calibration();
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(*c, test::stored_calibration());
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_EQ(machine_->in_effect(), test::stored_calibration()) << "a second ABORT stays";
}

TEST_F(Machine, AbortAfterSaveStays) {
  reach(CalState::kSaved);
  const calib::Calibration saved = machine_->in_effect();
  EXPECT_EQ(send(Abort{}).result, Result::kAck);
  EXPECT_EQ(machine_->state(), CalState::kSaved);
  EXPECT_EQ(machine_->in_effect(), saved);
}

TEST_F(Machine, MultipointPoints) {
  reach(CalState::kCollecting, Method::kMultipoint);
  sample_tick(10.0, 222.5, true);
  EXPECT_EQ(send(AddPoint{15.0}).result, Result::kAck);
  ASSERT_EQ(engine_.points.size(), 1u);
  EXPECT_EQ(engine_.points[0].first, 15.0);
  EXPECT_EQ(engine_.points[0].second.measured_deg, 222.5);
  // The new point count goes out as a progress frame at once.
  const std::size_t mark = sink_.responses.size();
  machine_->poll();
  ASSERT_EQ(sink_.responses.size(), mark + 1);
  EXPECT_EQ(std::get<ProgressPayload>(sink_.responses.back().payload).points, 1);

  engine_.point_result = std::unexpected(PointError::kDuplicate);
  EXPECT_EQ(send(AddPoint{15.0}).result, Result::kNackPointSpacing);
  engine_.point_result = std::unexpected(PointError::kTableFull);
  EXPECT_EQ(send(AddPoint{16.0}).result, Result::kNackBadArgument);
  engine_.point_result = {};
  sample_tick(10.0, 222.5, /*valid=*/false);
  expect_refused(AddPoint{17.0}, Result::kNackNoValidPosition, /*tick=*/false);
}

// FINISH right after ADD_POINT (no poll() in between): the final point count still goes out,
// as a progress frame before FINISH's answer.
TEST_F(Machine, FinishSendsTheFinalPointCountFirst) {
  reach(CalState::kCollecting, Method::kMultipoint);
  sample_tick(10.0, 222.5, true);
  ASSERT_EQ(send(AddPoint{15.0}).result, Result::kAck);
  const std::size_t mark = sink_.responses.size();
  EXPECT_EQ(send(Finish{}).result, Result::kAck);
  ASSERT_EQ(sink_.responses.size(), mark + 2);
  const Response& p = sink_.responses[mark];
  EXPECT_EQ(p.command, static_cast<std::uint8_t>(CommandCode::kCalibrationProgress));
  EXPECT_EQ(std::get<ProgressPayload>(p.payload).points, 1);
}

TEST_F(Machine, PositionFromBeforeACalibrationChangeIsNotUsed) {
  unlock();
  EXPECT_EQ(send(SetDirection{Direction::kCcw}).result, Result::kAck);
  // No sample has been processed with the new calibration yet.
  machine_->observe(calib::Sample{}, 100.0, 200.0, true, clock_.now());
  const MachineSnapshot before = machine_->snapshot();
  EXPECT_EQ(send(SetZero{0.0}).result, Result::kNackBusy);
  EXPECT_EQ(machine_->snapshot(), before);
  sample_tick();
  EXPECT_EQ(send(SetZero{0.0}).result, Result::kAck);
}

TEST_F(Machine, SetZeroMakesTheCurrentPositionReadTheAngle) {
  unlock();
  for (const double z : {0.0, 90.0, 359.99}) {
    for (const Direction d : {Direction::kCcw, Direction::kCw}) {
      ASSERT_EQ(send(SetDirection{d}).result, Result::kAck);
      // A position θ = 123.4° read through the calibration in effect.
      const calib::Calibration& c = machine_->in_effect();
      const double theta = 123.4;
      const auto reading = [&](const calib::Calibration& cal) {
        double a = std::fmod(cal.direction * theta - cal.zero_offset_deg, 360.0);
        return a < 0 ? a + 360.0 : a;
      };
      sample_tick(reading(c), theta, true);
      ASSERT_EQ(send(SetZero{z}).result, Result::kAck);
      const double now_reads = reading(machine_->in_effect());
      // 1e-9°: only double rounding of a few additions.
      EXPECT_NEAR(std::remainder(now_reads - z, 360.0), 0.0, 1e-9) << z;
      EXPECT_GE(machine_->in_effect().zero_offset_deg, 0.0);
      EXPECT_LT(machine_->in_effect().zero_offset_deg, 360.0);
    }
  }
}

TEST_F(Machine, SetZeroNeedsAValidPosition) {
  unlock();
  sample_tick(10.0, 20.0, false);
  expect_refused(SetZero{0.0}, Result::kNackNoValidPosition, /*tick=*/false);
}

// A sensor that stops delivering samples is never observed as invalid (the sampling side has
// nothing to process): the last position must age out, not stay "valid" for ever.
TEST_F(Machine, PositionOfASensorThatStoppedIsNotUsed) {
  reach(CalState::kCollecting, Method::kMultipoint);
  sample_tick(10.0, 222.5, true);
  clock_.advance(milliseconds(100));  // no sample since: older than the position time-out
  expect_refused(AddPoint{15.0}, Result::kNackNoValidPosition, /*tick=*/false);
  sample_tick(10.0, 222.5, true);  // the sensor is back
  EXPECT_EQ(send(AddPoint{15.0}).result, Result::kAck);
  ASSERT_EQ(send(Abort{}).result, Result::kAck);

  sample_tick();
  clock_.advance(milliseconds(100));
  expect_refused(SetZero{0.0}, Result::kNackNoValidPosition, /*tick=*/false);
  sample_tick();
  EXPECT_EQ(send(SetZero{0.0}).result, Result::kAck);
}

TEST_F(Machine, PositionWithinTheTimeOutIsUsed) {
  unlock();
  sample_tick();
  clock_.advance(milliseconds(40));  // younger than the default 50 ms
  EXPECT_EQ(send(SetZero{0.0}).result, Result::kAck);
}

TEST_F(Machine, SetDirectionValues) {
  unlock();
  EXPECT_EQ(send(SetDirection{Direction::kCcw}).result, Result::kAck);
  EXPECT_EQ(machine_->in_effect().direction, 1);
  EXPECT_EQ(send(SetDirection{Direction::kCw}).result, Result::kAck);
  EXPECT_EQ(machine_->in_effect().direction, -1);
}

TEST_F(Machine, ResetDefaultsPutsDefaultsInEffectButKeepsTheFile) {
  unlock();
  const std::string file = test::read_bytes((dir_ / "cal.json").string());
  EXPECT_EQ(send(ResetDefaults{}).result, Result::kAck);
  EXPECT_EQ(machine_->in_effect(), calib::Calibration{});
  EXPECT_EQ(test::read_bytes((dir_ / "cal.json").string()), file);
  EXPECT_EQ(send(Load{}).result, Result::kAck);
  EXPECT_EQ(machine_->in_effect(), test::stored_calibration());
}

// ---- persistence ---------------------------------------------------------------------------

TEST_F(Machine, SaveWritesTheCalibrationInEffect) {
  reach(CalState::kFitted);
  sample_tick();
  ASSERT_EQ(send(SetZero{0.0}).result, Result::kAck);
  const calib::Calibration expected = machine_->in_effect();
  ASSERT_EQ(send(Save{}).result, Result::kAck);
  EXPECT_EQ(machine_->state(), CalState::kSaved);
  store::PosixFileSystem real;
  store::CalibrationStore reader((dir_ / "cal.json").string(), real);
  const store::LoadResult r = reader.load();
  ASSERT_EQ(r.status, store::LoadStatus::kLoaded) << r.message;
  EXPECT_EQ(r.stored.calibration, expected);
  EXPECT_EQ(r.stored.generation, 2u);
}

TEST_F(Machine, SaveRunsOffTheCallerAndIsBusyMeanwhile) {
  reach(CalState::kFitted);
  const std::size_t mark = sink_.responses.size();
  machine_->handle(Save{});
  EXPECT_EQ(sink_.responses.size(), mark) << "the SAVE response waits for the write";
  ASSERT_EQ(jobs_.jobs.size(), 1u);
  expect_refused(Abort{}, Result::kNackBusy);
  expect_refused(Load{}, Result::kNackBusy);
  expect_refused(SetZero{0.0}, Result::kNackBusy);
  EXPECT_EQ(send(ReadParameter{0}).result, Result::kAck);
  finish_jobs();
  ASSERT_EQ(sink_.responses.size(), mark + 5);  // 3 refusals, READ_PARAMETER, then SAVE
  EXPECT_EQ(sink_.responses.back().command, static_cast<std::uint8_t>(CommandCode::kSave));
  EXPECT_EQ(sink_.responses.back().result, Result::kAck);
  EXPECT_EQ(sink_.responses.back().cal_state, CalState::kSaved);
}

TEST_F(Machine, FailedSaveIsAStorageErrorAndChangesNothing) {
  for (const test::FaultStep step :
       {test::FaultStep::kCreate, test::FaultStep::kWrite, test::FaultStep::kShortWriteThenEnospc,
        test::FaultStep::kZeroWrite, test::FaultStep::kFsync, test::FaultStep::kClose,
        test::FaultStep::kRename}) {
    SCOPED_TRACE(static_cast<int>(step));
    {
      store::PosixFileSystem real;
      store::CalibrationStore writer((dir_ / "cal.json").string(), real);
      ASSERT_TRUE(writer.save(test::stored_calibration()));
    }
    make_machine();
    reach(CalState::kFitted);
    fs_.fail_step = step;
    fs_.writes = 0;
    expect_refused(Save{}, Result::kNackStorageError);
    EXPECT_EQ(machine_->state(), CalState::kFitted);
    EXPECT_FALSE(log_.empty());
    EXPECT_NE(log_.back().find("SAVE failed"), std::string::npos) << log_.back();
    fs_.fail_step = test::FaultStep::kNone;
    // The old file is intact and still loads.
    store::PosixFileSystem real;
    store::CalibrationStore reader((dir_ / "cal.json").string(), real);
    EXPECT_EQ(reader.load().stored.calibration, test::stored_calibration());
    // A retry works.
    EXPECT_EQ(send(Save{}).result, Result::kAck);
    EXPECT_EQ(reader.load().stored.calibration, test::FakeEngine::default_outcome().calibration);
  }
}

TEST_F(Machine, DirectoryFsyncFailureIsReportedToo) {
  reach(CalState::kFitted);
  fs_.fail_step = test::FaultStep::kFsyncDirectory;
  EXPECT_EQ(send(Save{}).result, Result::kNackStorageError);
  EXPECT_EQ(machine_->state(), CalState::kFitted);
}

TEST_F(Machine, LoadOfAMissingOrBrokenFileChangesNothing) {
  unlock();
  ASSERT_EQ(send(ResetDefaults{}).result, Result::kAck);
  std::filesystem::remove((dir_ / "cal.json").string());
  expect_refused(Load{}, Result::kNackNoStoredCalibration);
  test::write_bytes((dir_ / "cal.json").string(), "{ half a file");
  expect_refused(Load{}, Result::kNackStorageError);
  EXPECT_NE(log_.back().find("LOAD refused"), std::string::npos);
  EXPECT_EQ(machine_->in_effect(), calib::Calibration{});
}

TEST_F(Machine, RejectAnswersWithCurrentStatesAndChangesNothing) {
  reach(CalState::kCollecting);
  const MachineSnapshot before = machine_->snapshot();
  machine_->reject(0x55, Result::kNackUnknownCommand);
  ASSERT_FALSE(sink_.responses.empty());
  Response r = sink_.responses.back();
  // Not a command code: the fixed INVALID_COMMAND answer with the byte in the payload.
  EXPECT_EQ(r.command, static_cast<std::uint8_t>(CommandCode::kInvalidCommand));
  EXPECT_EQ(std::get<RejectedPayload>(r.payload), (RejectedPayload{0x55}));
  EXPECT_EQ(r.result, Result::kNackUnknownCommand);
  EXPECT_EQ(r.cal_state, CalState::kCollecting);
  EXPECT_EQ(r.security_state, security::SecurityState::kUnlocked);
  // A command code (here with the wrong length) is answered under its own code.
  machine_->reject(10, Result::kNackBadLength);
  r = sink_.responses.back();
  EXPECT_EQ(r.command, 10);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(r.payload));
  // The response-only codes are not commands either.
  for (const std::uint8_t code : {0, 13, 240, 241, 255}) {
    machine_->reject(code, Result::kNackUnknownCommand);
    EXPECT_EQ(sink_.responses.back().command, 0) << int(code);
    EXPECT_EQ(std::get<RejectedPayload>(sink_.responses.back().payload).command, code);
  }
  EXPECT_EQ(machine_->snapshot(), before);
}

// ---- threads ----------------------------------------------------------------------------------

/// A whole session with a real worker thread and a sampling thread running all the time.
TEST(MachineThreads, SessionWithWorkerAndSamplingThread) {
  test::UnsecuredStoreParts parts;
  test::FakeEngine engine;
  test::RecordingSink sink;
  std::atomic<int> wakes{0};
  CommandMachineConfig config;
  config.wake = [&] { ++wakes; };
  WorkerThread worker;
  auto machine = std::make_unique<CommandStateMachine>(
      engine, parts.store, parts.security, worker, sink, parts.clock, parts.store.load(), config);

  std::atomic<bool> stop{false};
  std::atomic<long> swaps{0};
  calib::Calibration seen{};
  std::thread sampler([&] {
    while (!stop) {
      if (const calib::Calibration* c = machine->take_calibration()) {
        seen = *c;
        ++swaps;
      }
      machine->observe(calib::Sample{}, 1.0, 2.0, true, parts.clock.now());
    }
  });

  machine->handle(StartCalibration{Method::kEllipse, 1, 0});
  while (engine.fed < 1000)
    std::this_thread::yield();
  engine.next_progress = {1.0, 100, 0, true};
  machine->poll();
  EXPECT_EQ(machine->state(), CalState::kFitting);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (machine->state() != CalState::kFitted && std::chrono::steady_clock::now() < deadline) {
    machine->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(machine->state(), CalState::kFitted);
  EXPECT_GE(wakes.load(), 1);
  machine->handle(Save{});
  while (machine->state() != CalState::kSaved && std::chrono::steady_clock::now() < deadline) {
    machine->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(machine->state(), CalState::kSaved);
  // The sampling thread picks the new calibration up by itself.
  while (swaps < 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::yield();
  stop = true;
  sampler.join();
  EXPECT_EQ(seen, test::FakeEngine::default_outcome().calibration);
  EXPECT_EQ(parts.store.load().stored.calibration, seen);
  machine.reset();  // before the worker: the machine waits for no job here
}

}  // namespace
}  // namespace agw::gateway::commands
