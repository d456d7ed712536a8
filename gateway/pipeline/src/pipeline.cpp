// Pipeline: see pipeline.hpp.
#include "gateway/pipeline/pipeline.hpp"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <optional>
#include <span>

namespace agw::gateway::pipeline {
Pipeline::Pipeline(const PipelineConfig& config, CyclicFrameEncoder& frames,
                   source::SampleSource& source, CanTransmitter& tx,
                   commands::CommandStateMachine* machine, const calib::Calibration& initial,
                   ResponseQueue* responses, FrameTimingRecorder* timing) noexcept
    : config_(config),
      frames_(&frames),
      source_(&source),
      tx_(&tx),
      machine_(machine),
      responses_(responses),
      timing_(timing),
      processor_(initial, config.processor) {
  if (config_.max_samples_per_tick == 0) config_.max_samples_per_tick = 1;
}

void Pipeline::process(const calib::Sample& s) noexcept {
  if (machine_ != nullptr) {
    if (const calib::Calibration* c = machine_->take_calibration()) {
      processor_.set_calibration(*c);
      ++counters_.calibration_swaps;
    }
  }
  last_ = processor_.process(s);
  have_output_ = true;
  if (machine_ != nullptr)
    machine_->observe(s, last_.angle_deg, processor_.measured_deg(), last_.valid,
                      security::MonotonicTime(std::chrono::nanoseconds(tick_now_ns_)));
  angle_flags_ |= last_.flags;
  diag_flags_ |= last_.flags;
  if (!last_.valid) ++counters_.invalid_samples;
  last_sample_mono_ns_ = source_->sample_time_ns(s);
  last_sample_t_s_ = s.t_s;
  ++counters_.samples;
}

std::optional<std::int64_t> Pipeline::due(std::int64_t& next_ns, std::int64_t period_ns,
                                          std::int64_t due_ns, std::uint32_t& skipped) noexcept {
  // Half a tick of slack: a frame whose period is not a multiple of the tick leaves on the
  // tick nearest its deadline.
  const std::int64_t slack = config_.tick_period.count() / 2;
  skipped = 0;
  if (due_ns + slack < next_ns) return std::nullopt;
  // Deadlines next, next + P, … up to due + slack have come: one frame serves the latest.
  const std::int64_t behind = (due_ns + slack - next_ns) / period_ns;
  if (behind > 0) {
    ++counters_.late_frames;
    counters_.skipped_deadlines += static_cast<std::uint64_t>(behind);
    skipped = static_cast<std::uint32_t>(std::min<std::int64_t>(behind, UINT32_MAX));
  }
  const std::int64_t served = next_ns + behind * period_ns;
  next_ns = served + period_ns;
  return served;
}

TickOutcome Pipeline::tick(const TickTime& time) noexcept {
  const std::int64_t now_ns = time.due_ns;
  ++counters_.ticks;
  tick_now_ns_ = now_ns;  // the processing time of this tick's samples (CLOCK_MONOTONIC)
  if (!started_) {
    started_ = true;
    last_arrival_ns_ = now_ns;
    next_angle_ns_ = time.due_ns;
    next_diag_ns_ = time.due_ns;
  }

  // ---- samples
  std::size_t taken = 0;
  while (!ended_ && taken < config_.max_samples_per_tick) {
    const std::size_t want = std::min(kReadChunk, config_.max_samples_per_tick - taken);
    const auto r = source_->read(std::span<calib::Sample>(buffer_.data(), want), now_ns);
    if (!r) {
      if (r.error() == make_error_code(source::SourceErrc::kEndOfStream)) {
        ended_ = true;
      } else {
        ++counters_.source_errors;
        last_error_ = r.error();
      }
      break;
    }
    for (std::size_t i = 0; i < *r; ++i)
      process(buffer_[i]);
    taken += *r;
    if (*r < want) break;
  }
  if (taken > 0) last_arrival_ns_ = now_ns;
  if (taken >= config_.max_samples_per_tick) ++counters_.backlog_ticks;

  const bool stale_now = now_ns - last_arrival_ns_ > config_.stale_timeout.count();
  if (stale_now && !stale_) ++counters_.stale_periods;
  stale_ = stale_now;
  diag_stale_ = diag_stale_ || stale_now;

  // ---- frames: pending responses first (they were refused earlier), then the cyclic ones,
  // all that are due in one batch (AngleData first: its latency is the one that matters).
  if (responses_ != nullptr) responses_->flush();
  std::uint32_t skipped = 0, diag_skipped = 0;
  const auto angle_deadline =
      due(next_angle_ns_, frames_->angle_data_period().count(), time.due_ns, skipped);
  const auto diag_deadline =
      due(next_diag_ns_, frames_->diagnostics_period().count(), time.due_ns, diag_skipped);
  std::size_t n = 0;
  if (angle_deadline) {
    encode_angle_data();
    ++n;
  }
  if (diag_deadline) {
    encode_diagnostics_into(out_[n]);
    ++n;
  }
  if (n > 0) {
    FrameTiming t;
    const bool record = angle_deadline && timing_ != nullptr;
    if (record) {
      t.sequence = counters_.angle_frames;
      t.alive = angle_alive_;
      t.skipped = skipped;
      t.sample_mono_ns = have_output_ && !stale_ ? last_sample_mono_ns_ : 0;
      t.sample_t_s = have_output_ && !stale_ ? last_sample_t_s_ : 0.0;
      t.deadline_mono_ns = *angle_deadline;
      t.tick_due_mono_ns = time.due_ns;
      t.wake_mono_ns = time.wake_ns;
      // Not before the wake-up: a counter reading below it is the cycle clock's calibration
      // error (after a long stall of the process, up to about a millisecond), not a time.
      t.send_mono_ns = std::max(timing_->now_ns(), time.wake_ns);
    }
    tx_->send_batch(std::span<const protocol::CanFrame>(out_.data(), n),
                    std::span<can::SendResult>(results_.data(), n));
    ++counters_.send_calls;
    for (std::size_t i = 0; i < n; ++i)
      if (results_[i] != can::SendResult::kSent) ++counters_.frames_not_sent;
    if (record) {
      t.result = static_cast<std::uint8_t>(results_[0]);
      timing_->record(t);
    }
    if (angle_deadline) ++counters_.angle_frames;
    if (diag_deadline) ++counters_.diagnostics_frames;
  }

  if (ended_) return TickOutcome::kEndOfStream;
  return TickOutcome::kRunning;
}

void Pipeline::encode_angle_data() noexcept {
  StatusInputs in;
  in.stale = stale_;
  in.have_sample = have_output_;
  in.valid = last_.valid;
  in.flags = angle_flags_;
  in.not_calibrated = (last_.flags & calib::health::kNotCalibrated) != 0;
  if (machine_ != nullptr) {
    const commands::CalState cs = machine_->published_state();
    in.calibrating = cs == commands::CalState::kCollecting || cs == commands::CalState::kFitting;
  }
  last_status_ = decide_status(in);

  AngleDataValues v;
  v.status = last_status_;
  v.security_disabled = config_.security_disabled;
  v.angle_valid = last_status_ != AngleStatus::kFault;
  v.angle_deg = last_.angle_deg;
  v.turns = last_.turns;
  v.velocity_dps = last_.velocity_dps;
  angle_alive_ = frames_->encode(v, out_[0]);
  angle_flags_ = 0;
}

void Pipeline::encode_diagnostics_into(protocol::CanFrame& out) noexcept {
  DiagnosticsValues v;
  v.health = diag_flags_;
  v.sensor_stale = diag_stale_;
  v.calibration_invalid = machine_ != nullptr && machine_->calibration_invalid();
  v.tx_overflow = tx_->take_tx_overflow();
  v.can_state = tx_->take_worst_error_state();
  if (have_output_) {
    v.radius_percent = last_.radius * 100.0;
    v.offset_drift_sin_mv = last_.offset_drift_sin_v * 1000.0;
    v.offset_drift_cos_mv = last_.offset_drift_cos_v * 1000.0;
  }
  frames_->encode(v, out);
  diag_flags_ = 0;
  diag_stale_ = stale_;
}

}  // namespace agw::gateway::pipeline
