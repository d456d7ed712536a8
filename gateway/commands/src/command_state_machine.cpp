// CommandStateMachine: see the header for the contract and DESIGN.md for the table.
#include "gateway/commands/command_state_machine.hpp"

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "gateway/commands/parameters.hpp"

namespace agw::gateway::commands {
namespace {

double wrap360(double deg) noexcept {
  double w = std::fmod(deg, 360.0);
  if (w < 0.0) w += 360.0;
  if (w >= 360.0) w = 0.0;  // fmod of values just below 0 can round up to 360
  return w;
}

bool is_angle(double deg) noexcept {
  return std::isfinite(deg) && deg >= 0.0 && deg < 360.0;
}

Result fit_nack(FitFailure f) noexcept {
  switch (f) {
    case FitFailure::kInsufficientData:
      return Result::kNackFitInsufficientData;
    case FitFailure::kPointSpacing:
      return Result::kNackPointSpacing;
    case FitFailure::kFitFailed:
      break;
  }
  return Result::kNackFitFailed;
}

}  // namespace

CommandStateMachine::CommandStateMachine(CalibrationEngine& engine, store::CalibrationStore& store,
                                         security::SecuritySession& security, JobRunner& jobs,
                                         ResponseSink& sink, const security::MonotonicClock& clock,
                                         const store::LoadResult& initial,
                                         CommandMachineConfig config)
    : engine_(&engine),
      store_(&store),
      security_(&security),
      jobs_(&jobs),
      sink_(&sink),
      clock_(&clock),
      config_(std::move(config)),
      to_sampling_(std::make_unique<TripleBuffer<PublishedCalibration>>()),
      from_sampling_(std::make_unique<TripleBuffer<TimedObservation>>()),
      mailbox_(std::make_shared<Mailbox>()) {
  mailbox_->wake = config_.wake;
  store_generation_ = initial.status == store::LoadStatus::kLoaded ? initial.stored.generation : 0;
  set_invalid(initial.calibration_invalid());
  put_in_effect(initial.status == store::LoadStatus::kLoaded ? initial.stored.calibration
                                                             : calib::Calibration{});
}

// ---- helpers -------------------------------------------------------------------------------

Response CommandStateMachine::respond(std::uint8_t command, Result result) const {
  Response r;
  r.command = command;
  r.result = result;
  r.cal_state = state_;
  r.security_state = security_->state();
  return r;
}

bool CommandStateMachine::busy() const noexcept {
  return state_ == CalState::kFitting || job_ != Job::kNone;
}

std::optional<Result> CommandStateMachine::gate(bool needs_unlock,
                                                bool allowed_while_collecting) const {
  if (needs_unlock && !security_->allows_changes()) return Result::kNackLocked;
  if (busy()) return Result::kNackBusy;
  if (!allowed_while_collecting && state_ == CalState::kCollecting) return Result::kNackWrongState;
  return std::nullopt;
}

void CommandStateMachine::set_state(CalState state) noexcept {
  state_ = state;
  atomic_state_.store(state);
}

void CommandStateMachine::set_invalid(bool invalid) noexcept {
  calibration_invalid_ = invalid;
  atomic_invalid_.store(invalid);
}

void CommandStateMachine::put_in_effect(const calib::Calibration& calibration) {
  in_effect_ = calibration;
  PublishedCalibration& slot = to_sampling_->back();
  slot.calibration = calibration;
  slot.sequence = ++published_sequence_;
  to_sampling_->publish();
}

void CommandStateMachine::log(std::string_view line) const {
  if (config_.log) config_.log(line);
}

SampleObservation CommandStateMachine::latest_observation() {
  from_sampling_->refresh();
  const TimedObservation& latest = from_sampling_->front();
  SampleObservation o = latest.observation;
  if (clock_->now() - latest.at > config_.position_timeout) o.valid = false;  // sensor silent
  return o;
}

MachineSnapshot CommandStateMachine::snapshot() const {
  MachineSnapshot s;
  s.state = state_;
  s.in_effect = in_effect_;
  s.before_start = before_start_;
  s.before_start_invalid = before_start_invalid_;
  s.plan = plan_;
  s.store_generation = store_generation_;
  s.calibration_invalid = calibration_invalid_;
  s.fit_running = job_ == Job::kFit;
  s.save_running = job_ == Job::kSave;
  s.fit_abandoned = fit_abandoned_;
  s.published_sequence = published_sequence_;
  s.security = security_->snapshot();
  return s;
}

// ---- sampling thread -----------------------------------------------------------------------

const calib::Calibration* CommandStateMachine::take_calibration() noexcept {
  if (!to_sampling_->refresh()) return nullptr;
  sampling_sequence_ = to_sampling_->front().sequence;
  return &to_sampling_->front().calibration;
}

void CommandStateMachine::observe(const calib::Sample& sample, double angle_deg,
                                  double measured_deg, bool valid,
                                  security::MonotonicTime at) noexcept {
  engine_->feed(sample);
  TimedObservation& slot = from_sampling_->back();
  slot.observation = {angle_deg, measured_deg, valid, sampling_sequence_};
  slot.at = at;
  from_sampling_->publish();
}

// ---- commands --------------------------------------------------------------------------------

void CommandStateMachine::reject(std::uint8_t raw_command, Result nack) {
  if (is_command_code(raw_command)) {
    sink_->send(respond(raw_command, nack));
    return;
  }
  // Not a command code (also 240/241, which only the gateway sends): a fixed answer, so that the
  // Command value of every response tells what it is; the refused byte travels in the payload.
  Response r = respond(CommandCode::kInvalidCommand, nack);
  r.payload = RejectedPayload{raw_command};
  sink_->send(r);
}

void CommandStateMachine::handle(const Command& command) {
  const std::optional<Response> r = std::visit([this](const auto& c) { return on(c); }, command);
  if (!r) return;  // deferred: the job sends the response
  if (r->result == Result::kAck) {
    security_->note_activity();
    Response acked = *r;
    acked.security_state = security_->state();
    sink_->send(acked);
    return;
  }
  sink_->send(*r);
}

std::optional<Response> CommandStateMachine::on(const StartCalibration& c) {
  const auto code = StartCalibration::kCode;
  const bool method_ok = c.method == Method::kEllipse ||
                         c.method == Method::kHarmonicConstantSpeed ||
                         c.method == Method::kMultipoint;
  if (!method_ok) return respond(code, Result::kNackBadArgument);
  const unsigned min_revolutions =
      c.method == Method::kHarmonicConstantSpeed ? kMinSelfCalibrationRevolutions : kMinRevolutions;
  if (c.method != Method::kMultipoint &&
      (c.revolutions < min_revolutions || c.revolutions > kMaxRevolutions))
    return respond(code, Result::kNackBadArgument);
  if (auto refused = gate(true, false)) return respond(code, *refused);

  plan_ = CollectionPlan{c.method, c.method == Method::kMultipoint ? 0u : c.revolutions,
                         c.harmonic_orders == 0 ? kDefaultHarmonicMask : c.harmonic_orders};
  before_start_ = in_effect_;
  before_start_invalid_ = calibration_invalid_;
  last_progress_ = {};
  last_progress_time_ = clock_->now();
  engine_->begin(plan_, in_effect_);
  set_state(CalState::kCollecting);
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const Abort&) {
  const auto code = Abort::kCode;
  // ABORT needs no unlock: it only ever returns to a calibration that was in effect before.
  if (job_ == Job::kSave) return respond(code, Result::kNackBusy);
  switch (state_) {
    case CalState::kIdle:
    case CalState::kSaved:
      break;  // nothing to abort: ACK, no change
    case CalState::kCollecting:
      engine_->stop();
      before_start_.reset();
      set_state(CalState::kIdle);
      break;
    case CalState::kFitting:
      fit_abandoned_ = true;  // the result is dropped when it arrives
      before_start_.reset();
      set_state(CalState::kIdle);
      break;
    case CalState::kFitted:
      if (before_start_) {
        put_in_effect(*before_start_);
        set_invalid(before_start_invalid_);
      }
      before_start_.reset();
      set_state(CalState::kIdle);
      break;
  }
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const AddPoint& c) {
  const auto code = AddPoint::kCode;
  if (!is_angle(c.reference_deg)) return respond(code, Result::kNackBadArgument);
  if (auto refused = gate(true, true)) return respond(code, *refused);
  if (state_ != CalState::kCollecting || plan_.method != Method::kMultipoint)
    return respond(code, Result::kNackWrongState);
  const SampleObservation at = latest_observation();
  if (!at.valid) return respond(code, Result::kNackNoValidPosition);  // no position to take
  if (at.calibration_sequence != published_sequence_) return respond(code, Result::kNackBusy);
  if (auto added = engine_->add_point(c.reference_deg, at); !added) {
    return respond(code, added.error() == PointError::kDuplicate ? Result::kNackPointSpacing
                                                                 : Result::kNackBadArgument);
  }
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const Finish&) {
  const auto code = Finish::kCode;
  if (auto refused = gate(true, true)) return respond(code, *refused);
  if (state_ != CalState::kCollecting) return respond(code, Result::kNackWrongState);
  send_progress(true);  // the final counts (a point added since the last poll()) before FITTING
  start_fit();
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const Save&) {
  const auto code = Save::kCode;
  if (auto refused = gate(true, false)) return respond(code, *refused);
  const calib::Calibration to_save = in_effect_;
  store::CalibrationStore* store = store_;
  submit(Job::kSave, [store, to_save]() -> JobResult {
    return SaveDone{store->save(to_save), to_save};
  });
  return std::nullopt;  // the response follows when the write is done
}

std::optional<Response> CommandStateMachine::on(const Load&) {
  const auto code = Load::kCode;
  if (auto refused = gate(true, false)) return respond(code, *refused);
  // Synchronous: a read of a small file. Refused results change nothing.
  const store::LoadResult loaded = store_->load();
  switch (loaded.status) {
    case store::LoadStatus::kLoaded:
      break;
    case store::LoadStatus::kMissing:
      log(fmt::format("LOAD refused: {}", loaded.message));
      return respond(code, Result::kNackNoStoredCalibration);
    default:
      log(fmt::format("LOAD refused: {}", loaded.message));
      return respond(code, Result::kNackStorageError);
  }
  put_in_effect(loaded.stored.calibration);
  store_generation_ = loaded.stored.generation;
  set_invalid(false);
  before_start_.reset();
  set_state(CalState::kSaved);
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const ResetDefaults&) {
  const auto code = ResetDefaults::kCode;
  if (auto refused = gate(true, false)) return respond(code, *refused);
  put_in_effect(calib::Calibration{});
  before_start_.reset();
  set_state(CalState::kIdle);
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const SetZero& c) {
  const auto code = SetZero::kCode;
  if (!is_angle(c.zero_angle_deg)) return respond(code, Result::kNackBadArgument);
  if (auto refused = gate(true, false)) return respond(code, *refused);
  const SampleObservation at = latest_observation();
  if (!at.valid) return respond(code, Result::kNackNoValidPosition);  // no position to set
  if (at.calibration_sequence != published_sequence_) return respond(code, Result::kNackBusy);
  // angle = wrap(d·θ − zero): the current position reads Z with zero' = angle + zero − Z.
  calib::Calibration next = in_effect_;
  next.zero_offset_deg = wrap360(at.angle_deg + in_effect_.zero_offset_deg - c.zero_angle_deg);
  if (next != in_effect_) {
    put_in_effect(next);
    if (state_ == CalState::kSaved) set_state(CalState::kIdle);
  }
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const SetDirection& c) {
  const auto code = SetDirection::kCode;
  if (c.direction != Direction::kCcw && c.direction != Direction::kCw)
    return respond(code, Result::kNackBadArgument);
  if (auto refused = gate(true, false)) return respond(code, *refused);
  calib::Calibration next = in_effect_;
  next.direction = c.direction == Direction::kCw ? std::int8_t{-1} : std::int8_t{1};
  if (next != in_effect_) {
    put_in_effect(next);
    if (state_ == CalState::kSaved) set_state(CalState::kIdle);
  }
  return respond(code, Result::kAck);
}

std::optional<Response> CommandStateMachine::on(const ReadParameter& c) {
  Response r = respond(ReadParameter::kCode, Result::kAck);
  const auto value = read_parameter(in_effect_, c.index, store_generation_);
  if (!value) r.result = value.error();
  r.payload = ParameterPayload{c.index, value.value_or(std::uint32_t{0})};
  return r;
}

std::optional<Response> CommandStateMachine::on(const RequestSeed&) {
  const auto seed = security_->request_seed();
  Response r = respond(RequestSeed::kCode, Result::kAck);
  if (!seed) {
    r.result = seed.error() == security::SecurityRefusal::kLockedOut ? Result::kNackLockedOut
                                                                     : Result::kNackBusy;
  }
  r.payload = SeedPayload{seed.value_or(0)};
  return r;
}

std::optional<Response> CommandStateMachine::on(const SendKey& c) {
  const auto sent = security_->send_key(c.key);
  if (sent) return respond(SendKey::kCode, Result::kAck);
  switch (sent.error()) {
    case security::SecurityRefusal::kLockedOut:
      return respond(SendKey::kCode, Result::kNackLockedOut);
    case security::SecurityRefusal::kWrongKey:
      return respond(SendKey::kCode, Result::kNackWrongKey);
    case security::SecurityRefusal::kNoSeed:
    case security::SecurityRefusal::kRandomError:
      break;
  }
  return respond(SendKey::kCode, Result::kNackWrongState);
}

// ---- jobs and unasked frames -------------------------------------------------------------

void CommandStateMachine::submit(Job kind, std::function<JobResult()> job) {
  job_ = kind;
  jobs_->submit([mailbox = mailbox_, job = std::move(job)] {
    JobResult result = job();
    {
      std::lock_guard lock(mailbox->mutex);
      mailbox->result = std::move(result);
    }
    if (mailbox->wake) mailbox->wake();
  });
}

void CommandStateMachine::start_fit() {
  engine_->stop();
  set_state(CalState::kFitting);
  CalibrationEngine* engine = engine_;
  submit(Job::kFit, [engine]() -> JobResult { return FitDone{engine->fit()}; });
}

void CommandStateMachine::send_progress(bool force) {
  const CollectionProgress p = engine_->progress();
  const security::MonotonicTime now = clock_->now();
  const bool changed = p.percent != last_progress_.percent || p.points != last_progress_.points;
  if (!changed) return;
  const bool due = force || p.points != last_progress_.points || p.percent >= 100 ||
                   now - last_progress_time_ >= config_.progress_interval;
  if (!due) return;
  Response r = respond(CommandCode::kCalibrationProgress, Result::kAck);
  r.payload = ProgressPayload{p.percent, p.revolutions,
                              static_cast<std::uint8_t>(p.points > 255 ? 255 : p.points)};
  sink_->send(r);
  last_progress_ = p;
  last_progress_time_ = now;
}

void CommandStateMachine::poll() {
  std::optional<JobResult> done;
  {
    std::lock_guard lock(mailbox_->mutex);
    done.swap(mailbox_->result);
  }
  if (done) finish_job(std::move(*done));

  if (state_ == CalState::kCollecting) {
    send_progress(false);
    if (engine_->progress().complete) {
      send_progress(true);
      start_fit();
    }
  }
}

void CommandStateMachine::send_results(const FitFigures& figures, Result outcome) {
  std::uint8_t sent = 0;
  for (unsigned i = 0; i < kResultIndexCount; ++i) {
    const auto index = static_cast<ResultIndex>(i);
    if (!figures.has(index)) continue;
    Response r = respond(CommandCode::kCalibrationResult, outcome);
    r.payload = ResultPayload{index, figures.values[i]};
    sink_->send(r);
    ++sent;
  }
  Response end = respond(CommandCode::kCalibrationResult, outcome);
  end.payload = ResultsEndPayload{sent};
  sink_->send(end);
}

void CommandStateMachine::finish_job(JobResult&& result) {
  job_ = Job::kNone;
  if (auto* fit = std::get_if<FitDone>(&result)) {
    if (fit_abandoned_) {  // ABORTed while fitting: already answered
      fit_abandoned_ = false;
      return;
    }
    if (!fit->outcome) {
      const FitRefusal& refusal = fit->outcome.error();
      const Result nack = fit_nack(refusal.failure);
      log(fmt::format("calibration fit refused ({}): {}", to_string(nack),
                      refusal.text.empty() ? std::string_view("no reason given") : refusal.text));
      before_start_.reset();
      set_state(CalState::kIdle);  // the calibration before START stayed in effect
      FitFigures figures = refusal.figures;
      figures.set(ResultIndex::kMethod, static_cast<double>(plan_.method));
      figures.set(ResultIndex::kQuality, static_cast<double>(FitQuality::kRefused));
      if (refusal.reason != 0) figures.set(ResultIndex::kRefusalReason, refusal.reason);
      send_results(figures, nack);
      return;
    }
    put_in_effect(fit->outcome->calibration);
    set_invalid(false);
    set_state(CalState::kFitted);
    FitFigures figures = fit->outcome->figures;
    if (!figures.has(ResultIndex::kQuality))
      figures.set(ResultIndex::kQuality, static_cast<double>(FitQuality::kGood));
    send_results(figures, Result::kAck);
    return;
  }
  auto& save = std::get<SaveDone>(result);
  if (!save.outcome) {
    log(fmt::format("SAVE failed: {}", save.outcome.error().message));
    sink_->send(respond(Save::kCode, Result::kNackStorageError));
    return;
  }
  store_generation_ = *save.outcome;
  set_invalid(false);
  // SAVED means "the calibration in effect is the stored one"; it is (nothing can change the
  // calibration while the save runs: those commands get NACK_BUSY).
  before_start_.reset();
  set_state(CalState::kSaved);
  security_->note_activity();
  sink_->send(respond(Save::kCode, Result::kAck));
}

}  // namespace agw::gateway::commands
