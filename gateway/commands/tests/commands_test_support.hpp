// Test support for the command state machine: a scripted engine, a recording sink, a job runner
// that runs jobs only when told, and a fixture that drives the machine into each state.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <deque>
#include <functional>
#include <vector>

#include "gateway/commands/command_state_machine.hpp"
#include "gateway/security/tests/security_test_support.hpp"
#include "gateway/store/tests/store_test_support.hpp"

namespace agw::gateway::test {

struct EngineCalls {
  int begin = 0, stop = 0, add_point = 0, fit = 0;
  friend bool operator==(const EngineCalls&, const EngineCalls&) = default;
};

/// Progress and outcomes are set by the test; calls are counted.
class FakeEngine final : public commands::CalibrationEngine {
 public:
  EngineCalls calls;
  commands::CollectionPlan plan{};
  calib::Calibration began_with{};
  std::vector<std::pair<double, commands::SampleObservation>> points;
  std::atomic<long> fed{0};
  std::atomic<bool> accepting{false};
  commands::CollectionProgress next_progress{};
  std::expected<void, commands::PointError> point_result{};
  std::expected<commands::FitOutcome, commands::FitRefusal> fit_result = default_outcome();

  static commands::FitOutcome default_outcome() {
    commands::FitOutcome o;
    o.calibration = sample_calibration(0.5);
    o.calibration.zero_offset_deg = 0.0;
    o.figures.set(commands::ResultIndex::kMethod, 0);
    o.figures.set(commands::ResultIndex::kSampleCount, 20000);
    o.figures.set(commands::ResultIndex::kRmsRadialResidualMv, 0.5);
    return o;
  }

  void begin(const commands::CollectionPlan& p,
             const calib::Calibration& in_effect) noexcept override {
    ++calls.begin;
    plan = p;
    began_with = in_effect;
    points.clear();
    next_progress = {};
    accepting = true;
  }
  void stop() noexcept override {
    ++calls.stop;
    accepting = false;
  }
  std::expected<void, commands::PointError> add_point(
      double reference_deg, const commands::SampleObservation& at) noexcept override {
    ++calls.add_point;
    if (point_result) {
      points.emplace_back(reference_deg, at);
      next_progress.points = static_cast<std::uint16_t>(points.size());
    }
    return point_result;
  }
  [[nodiscard]] commands::CollectionProgress progress() const noexcept override {
    return next_progress;
  }
  void feed(const calib::Sample&) noexcept override {
    if (accepting) ++fed;
  }
  [[nodiscard]] std::expected<commands::FitOutcome, commands::FitRefusal> fit() override {
    ++calls.fit;
    return fit_result;
  }
};

class RecordingSink final : public commands::ResponseSink {
 public:
  std::vector<commands::Response> responses;
  void send(const commands::Response& r) noexcept override { responses.push_back(r); }
};

class ManualJobRunner final : public commands::JobRunner {
 public:
  std::deque<std::function<void()>> jobs;
  void submit(std::function<void()> job) override { jobs.push_back(std::move(job)); }
  void run_all() {
    while (!jobs.empty()) {
      auto job = std::move(jobs.front());
      jobs.pop_front();
      job();
    }
  }
};

/// The stored calibration the fixture starts from (a valid file, generation 1).
inline calib::Calibration stored_calibration() {
  return sample_calibration(0.25);
}

/// What a machine needs besides its engine, job runner and sink, for the tests that wire one
/// by hand: a manual clock, security off, and a store on the real file system in a fresh
/// directory (nothing stored).
struct UnsecuredStoreParts {
  security::ManualClock clock;
  ScriptedRandom random;
  security::SecuritySession security = security::SecuritySession::disabled(clock, random);
  TempDir dir;
  store::PosixFileSystem fs;
  store::CalibrationStore store{(dir / "cal.json").string(), fs};
};

class MachineFixture : public ::testing::Test {
 protected:
  MachineFixture() {
    store::PosixFileSystem real;
    store::CalibrationStore writer((dir_ / "cal.json").string(), real);
    EXPECT_TRUE(writer.save(stored_calibration()));
    initial_ = store_.load();
    EXPECT_EQ(initial_.status, store::LoadStatus::kLoaded) << initial_.message;
    make_machine();
  }

  void make_machine(bool secured = true) {
    machine_.reset();
    security_ = std::make_unique<security::SecuritySession>(
        secured ? security::SecuritySession(test_secret(), clock_, random_)
                : security::SecuritySession::disabled(clock_, random_));
    machine_ = std::make_unique<commands::CommandStateMachine>(engine_, store_, *security_, jobs_,
                                                               sink_, clock_, initial_, config());
    sample_tick();
  }
  virtual commands::CommandMachineConfig config() {
    commands::CommandMachineConfig c;
    c.log = [this](std::string_view line) { log_.emplace_back(line); };
    return c;
  }

  /// One sample through the sampling side: takes a new calibration, observes the position.
  void sample_tick(double angle_deg = 100.0, double measured_deg = 200.0, bool valid = true) {
    (void)machine_->take_calibration();
    machine_->observe(calib::Sample{}, angle_deg, measured_deg, valid, clock_.now());
  }

  /// Sends a command and returns the single response it caused (also running a deferred
  /// SAVE's job). Fails the test unless exactly one response came.
  commands::Response send(const commands::Command& c) {
    const std::size_t before = sink_.responses.size();
    machine_->handle(c);
    if (std::holds_alternative<commands::Save>(c) && sink_.responses.size() == before)
      finish_jobs();
    // Exactly one answer; unasked progress frames (e.g. FINISH's final counts) may precede it.
    std::size_t answers = 0;
    for (std::size_t i = before; i < sink_.responses.size(); ++i)
      if (sink_.responses[i].command !=
          static_cast<std::uint8_t>(commands::CommandCode::kCalibrationProgress))
        ++answers;
    EXPECT_EQ(answers, 1u) << "exactly one response per command";
    return sink_.responses.empty() ? commands::Response{} : sink_.responses.back();
  }
  void finish_jobs() {
    jobs_.run_all();
    machine_->poll();
  }
  void unlock() {
    const commands::Response seed = send(commands::RequestSeed{});
    ASSERT_EQ(seed.result, commands::Result::kAck);
    const std::uint32_t s = std::get<commands::SeedPayload>(seed.payload).seed;
    ASSERT_EQ(send(commands::SendKey{security::compute_key(test_secret(), s)}).result,
              commands::Result::kAck);
    ASSERT_EQ(machine_->security_state(), security::SecurityState::kUnlocked);
  }
  void start(commands::Method method = commands::Method::kEllipse, std::uint8_t revolutions = 3) {
    ASSERT_EQ(send(commands::StartCalibration{method, revolutions, 0}).result,
              commands::Result::kAck);
    ASSERT_EQ(machine_->state(), commands::CalState::kCollecting);
  }
  /// Drives the machine (unlocked) into `state`.
  void reach(commands::CalState state, commands::Method method = commands::Method::kEllipse) {
    unlock();
    if (state == commands::CalState::kIdle) return;
    start(method);
    if (state == commands::CalState::kCollecting) return;
    ASSERT_EQ(send(commands::Finish{}).result, commands::Result::kAck);
    ASSERT_EQ(machine_->state(), commands::CalState::kFitting);
    if (state == commands::CalState::kFitting) return;
    finish_jobs();
    ASSERT_EQ(machine_->state(), commands::CalState::kFitted);
    if (state == commands::CalState::kFitted) return;
    ASSERT_EQ(send(commands::Save{}).result, commands::Result::kAck);
    ASSERT_EQ(machine_->state(), commands::CalState::kSaved);
  }

  security::ManualClock clock_;
  ScriptedRandom random_;
  TempDir dir_;
  FaultInjectingFileSystem fs_;
  store::CalibrationStore store_{(dir_ / "cal.json").string(), fs_};
  store::LoadResult initial_;
  FakeEngine engine_;
  ManualJobRunner jobs_;
  RecordingSink sink_;
  std::vector<std::string> log_;
  std::unique_ptr<security::SecuritySession> security_;
  std::unique_ptr<commands::CommandStateMachine> machine_;
};

}  // namespace agw::gateway::test
