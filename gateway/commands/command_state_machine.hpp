// gateway/commands/command_state_machine.hpp — the calibration command state machine on typed
// values (CalCommand → CalResponse). State diagram and the full state × command table:
// gateway/commands/DESIGN.md.
//
// Contract:
//  - handle(): every command gets exactly one Response through the sink — at once, or for SAVE
//    when the write has finished (it runs on the JobRunner). A refused command (NACK) changes
//    nothing: snapshot() before == after. Check order: BAD_ARGUMENT → LOCKED → BUSY →
//    WRONG_STATE.
//  - reject(): the frame layer's NACK (bad length, unknown command, bad argument) with the
//    current states; changes nothing. A byte 0 that is no command code (0, 13..255, also the
//    response-only 240/241) is answered with Command INVALID_COMMAND and the byte in
//    RejectedPayload, so that no answer can be taken for another kind of frame.
//  - poll() (control thread, from the event loop, e.g. every 10 ms and on the wake-up
//    callback): sends the only unasked responses — CALIBRATION_PROGRESS while collecting, at
//    most one per progress_interval unless the point count or 100 % is reached, and the
//    CALIBRATION_RESULT frames when a fit completes (one per figure in ascending ResultIndex,
//    QUALITY always among them; a refused fit's frames carry its NACK, with METHOD, QUALITY
//    REFUSED and REFUSAL_REASON, and the refusal is logged with its reason; then always one
//    END_OF_RESULTS frame with their count) — and takes finished jobs in.
//  - Sampling thread: take_calibration() before each sample, observe() after it. Both are
//    noexcept and do no allocation, lock or I/O. A new calibration (fit, ABORT, LOAD, RESET,
//    SET_ZERO, SET_DIRECTION) reaches the sampling thread at its next take_calibration().
//    observe() takes the time of the sample's processing on the machine's clock (the caller
//    reads it once per batch: no clock read per sample); SET_ZERO / ADD_POINT refuse a position
//    older than config.position_timeout.
//  - Everything else is for the control thread only.
//  - The engine, store, security session, clock and sink must outlive the machine. A job still
//    queued or running when the machine is destroyed uses only the engine or store and a
//    shared mailbox, so the JobRunner must be stopped before the engine and store go (declare
//    the WorkerThread after them).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <expected>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string_view>
#include <variant>

#include "calib/types.hpp"
#include "gateway/commands/calibration_engine.hpp"
#include "gateway/commands/command_types.hpp"
#include "gateway/commands/job_runner.hpp"
#include "gateway/commands/triple_buffer.hpp"
#include "gateway/security/clock.hpp"
#include "gateway/security/security_session.hpp"
#include "gateway/store/calibration_store.hpp"

namespace agw::gateway::commands {

class ResponseSink {
 public:
  virtual ~ResponseSink() = default;
  virtual void send(const Response& response) noexcept = 0;
};

struct CommandMachineConfig {
  /// Minimum spacing of CALIBRATION_PROGRESS frames (bus load at high speed).
  std::chrono::milliseconds progress_interval{50};
  /// SET_ZERO and ADD_POINT use the position of the last processed sample only if it is younger
  /// than this (else NACK_WRONG_STATE): a source that stops delivering samples is never
  /// observed as invalid, its last position just ages. Give it the pipeline's stale time-out.
  std::chrono::milliseconds position_timeout{50};
  /// Log lines (failed LOAD/SAVE with their reason, fit failures). May be empty.
  std::function<void(std::string_view)> log;
  /// Called from the worker thread when a job has finished: poll() has work (e.g. write an
  /// eventfd). May be empty (then the periodic poll() picks it up).
  std::function<void()> wake;
};

/// Everything a command can change, for "nothing changed" checks.
struct MachineSnapshot {
  CalState state = CalState::kIdle;
  calib::Calibration in_effect{};
  std::optional<calib::Calibration> before_start;  ///< what ABORT returns to
  bool before_start_invalid = false;
  CollectionPlan plan{};
  std::uint64_t store_generation = 0;
  bool calibration_invalid = false;
  bool fit_running = false;
  bool save_running = false;
  bool fit_abandoned = false;
  std::uint64_t published_sequence = 0;
  security::SecuritySession::Snapshot security{};
  friend bool operator==(const MachineSnapshot&, const MachineSnapshot&) = default;
};

class CommandStateMachine {
 public:
  /// `initial` is the store's load() at start-up: its calibration is put in effect; a
  /// calibration_invalid() result sets the CalibrationInvalid indication.
  CommandStateMachine(CalibrationEngine& engine, store::CalibrationStore& store,
                      security::SecuritySession& security, JobRunner& jobs, ResponseSink& sink,
                      const security::MonotonicClock& clock, const store::LoadResult& initial,
                      CommandMachineConfig config = {});
  ~CommandStateMachine() = default;
  CommandStateMachine(const CommandStateMachine&) = delete;
  CommandStateMachine& operator=(const CommandStateMachine&) = delete;

  // ---- control thread
  void handle(const Command& command);
  void reject(std::uint8_t raw_command, Result nack);
  void poll();

  [[nodiscard]] CalState state() const noexcept { return state_; }
  [[nodiscard]] security::SecurityState security_state() const noexcept {
    return security_->state();
  }
  [[nodiscard]] const calib::Calibration& in_effect() const noexcept { return in_effect_; }
  [[nodiscard]] MachineSnapshot snapshot() const;

  // ---- any thread (for AngleData Status / Diagnostics)
  [[nodiscard]] CalState published_state() const noexcept { return atomic_state_.load(); }
  [[nodiscard]] bool calibration_invalid() const noexcept { return atomic_invalid_.load(); }

  // ---- sampling thread
  /// The calibration to install before the next sample, or nullptr when unchanged.
  [[nodiscard]] const calib::Calibration* take_calibration() noexcept;
  /// After each processed sample: feeds a running collection and publishes the position
  /// (`valid` = false when the sample gave no usable angle) with the time it was processed
  /// (`at`, on the machine's clock).
  void observe(const calib::Sample& sample, double angle_deg, double measured_deg, bool valid,
               security::MonotonicTime at) noexcept;

 private:
  struct FitDone {
    std::expected<FitOutcome, FitRefusal> outcome;
  };
  struct SaveDone {
    std::expected<std::uint64_t, store::SaveError> outcome;
    calib::Calibration saved;
  };
  using JobResult = std::variant<FitDone, SaveDone>;
  struct PublishedCalibration {
    calib::Calibration calibration{};
    std::uint64_t sequence = 0;
  };
  struct TimedObservation {
    SampleObservation observation{};
    security::MonotonicTime at{};  ///< clock_ when the sampling thread published it
  };

  Response respond(std::uint8_t command, Result result) const;
  Response respond(CommandCode command, Result result) const {
    return respond(static_cast<std::uint8_t>(command), result);
  }
  [[nodiscard]] bool busy() const noexcept;
  /// The common gate: nullopt when the command may run.
  [[nodiscard]] std::optional<Result> gate(bool needs_unlock, bool allowed_while_collecting) const;

  std::optional<Response> on(const StartCalibration& c);
  std::optional<Response> on(const Abort& c);
  std::optional<Response> on(const AddPoint& c);
  std::optional<Response> on(const Finish& c);
  std::optional<Response> on(const Save& c);
  std::optional<Response> on(const Load& c);
  std::optional<Response> on(const ResetDefaults& c);
  std::optional<Response> on(const SetZero& c);
  std::optional<Response> on(const SetDirection& c);
  std::optional<Response> on(const ReadParameter& c);
  std::optional<Response> on(const RequestSeed& c);
  std::optional<Response> on(const SendKey& c);

  void put_in_effect(const calib::Calibration& calibration);
  void set_state(CalState state) noexcept;
  void set_invalid(bool invalid) noexcept;
  void start_fit();
  enum class Job : std::uint8_t { kNone, kFit, kSave };
  void submit(Job kind, std::function<JobResult()> job);
  void finish_job(JobResult&& result);
  /// The CALIBRATION_RESULT frames of a fit, ascending, and END_OF_RESULTS; Result = outcome.
  void send_results(const FitFigures& figures, Result outcome);
  void send_progress(bool force);
  void log(std::string_view line) const;
  /// The latest published position; valid = false when it is older than position_timeout.
  [[nodiscard]] SampleObservation latest_observation();

  CalibrationEngine* engine_;
  store::CalibrationStore* store_;
  security::SecuritySession* security_;
  JobRunner* jobs_;
  ResponseSink* sink_;
  const security::MonotonicClock* clock_;
  CommandMachineConfig config_;

  // control thread state
  CalState state_ = CalState::kIdle;
  calib::Calibration in_effect_{};
  std::optional<calib::Calibration> before_start_;
  bool before_start_invalid_ = false;
  CollectionPlan plan_{};
  std::uint64_t store_generation_ = 0;
  bool calibration_invalid_ = false;
  Job job_ = Job::kNone;  // the one job that may be outstanding
  bool fit_abandoned_ = false;
  std::uint64_t published_sequence_ = 0;
  CollectionProgress last_progress_{};
  security::MonotonicTime last_progress_time_{};

  // sampling ↔ control hand-over (lock-free)
  std::unique_ptr<TripleBuffer<PublishedCalibration>> to_sampling_;
  std::unique_ptr<TripleBuffer<TimedObservation>> from_sampling_;
  std::uint64_t sampling_sequence_ = 0;  // sampling thread: sequence in use
  std::atomic<CalState> atomic_state_{CalState::kIdle};
  std::atomic<bool> atomic_invalid_{false};

  // worker → control mailbox (never touched by the sampling thread); shared with the job so
  // that a job finishing after the machine is gone writes into it harmlessly
  struct Mailbox {
    std::mutex mutex;
    std::optional<JobResult> result;
    std::function<void()> wake;
  };
  std::shared_ptr<Mailbox> mailbox_;
};

}  // namespace agw::gateway::commands
