// Pipeline: see pipeline.hpp.
#include "gateway/pipeline/pipeline.hpp"

#include <time.h>

#include <algorithm>

namespace agw::gateway {
namespace {

std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

Pipeline::Pipeline(const PipelineConfig& config, CyclicFrameEncoder& frames, SampleSource& source,
                   CanTransmitter& tx, CommandStateMachine* machine,
                   const calib::Calibration& initial, ResponseQueue* responses,
                   FrameTimingRecorder* timing) noexcept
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
                      MonotonicTime(std::chrono::nanoseconds(tick_now_ns_)));
  angle_flags_ |= last_.flags;
  diag_flags_ |= last_.flags;
  if (!last_.valid) ++counters_.invalid_samples;
  last_sample_mono_ns_ = source_->sample_time_ns(s);
  last_sample_t_s_ = s.t_s;
  ++counters_.samples;
}

bool Pipeline::due(std::int64_t& next_ns, std::int64_t period_ns, std::int64_t now_ns) noexcept {
  const std::int64_t slack = config_.tick_period.count() / 2;
  if (now_ns + slack < next_ns) return false;
  next_ns += period_ns;
  if (next_ns + slack <= now_ns) {  // more than a period behind: one frame, new grid
    ++counters_.late_frames;
    next_ns = now_ns + period_ns;
  }
  return true;
}

TickOutcome Pipeline::tick(std::int64_t now_ns) noexcept {
  ++counters_.ticks;
  tick_now_ns_ = now_ns;  // the processing time of this tick's samples (CLOCK_MONOTONIC)
  if (!started_) {
    started_ = true;
    last_arrival_ns_ = now_ns;
    next_angle_ns_ = now_ns;
    next_diag_ns_ = now_ns;
  }

  // ---- samples
  std::size_t taken = 0;
  while (!ended_ && taken < config_.max_samples_per_tick) {
    const std::size_t want = std::min(kReadChunk, config_.max_samples_per_tick - taken);
    const auto r = source_->read(std::span<calib::Sample>(buffer_.data(), want), now_ns);
    if (!r) {
      if (r.error() == make_error_code(SourceErrc::kEndOfStream)) {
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

  // ---- frames: pending responses first (they were refused earlier), then the cyclic ones
  if (responses_ != nullptr) responses_->flush();
  if (due(next_angle_ns_, frames_->angle_data_period().count(), now_ns)) send_angle_data(now_ns);
  if (due(next_diag_ns_, frames_->diagnostics_period().count(), now_ns)) send_diagnostics();

  if (ended_) return TickOutcome::kEndOfStream;
  return TickOutcome::kRunning;
}

void Pipeline::send_angle_data(std::int64_t now_ns) noexcept {
  StatusInputs in;
  in.stale = stale_;
  in.have_sample = have_output_;
  in.valid = last_.valid;
  in.flags = angle_flags_;
  in.not_calibrated = (last_.flags & calib::health::kNotCalibrated) != 0;
  if (machine_ != nullptr) {
    const CalState cs = machine_->published_state();
    in.calibrating = cs == CalState::kCollecting || cs == CalState::kFitting;
  }
  last_status_ = decide_status(in);

  AngleDataValues v;
  v.status = last_status_;
  v.security_disabled = config_.security_disabled;
  v.angle_valid = last_status_ != AngleStatus::kFault;
  v.angle_deg = last_.angle_deg;
  v.turns = last_.turns;
  v.velocity_dps = last_.velocity_dps;
  const std::uint8_t alive = frames_->encode(v, frame_);
  angle_flags_ = 0;

  FrameTiming t;
  if (timing_ != nullptr) {
    t.sequence = counters_.angle_frames;
    t.alive = alive;
    t.sample_mono_ns = have_output_ && !stale_ ? last_sample_mono_ns_ : 0;
    t.sample_t_s = have_output_ && !stale_ ? last_sample_t_s_ : 0.0;
    t.send_mono_ns = clock_ns(CLOCK_MONOTONIC);
    t.send_real_ns = clock_ns(CLOCK_REALTIME);
  }
  (void)now_ns;
  const can::SendResult r = tx_->send(frame_);
  if (r != can::SendResult::sent) ++counters_.frames_not_sent;
  if (timing_ != nullptr) {
    t.result = static_cast<std::uint8_t>(r);
    timing_->record(t);
  }
  ++counters_.angle_frames;
}

void Pipeline::send_diagnostics() noexcept {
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
  frames_->encode(v, frame_);
  diag_flags_ = 0;
  diag_stale_ = stale_;
  if (tx_->send(frame_) != can::SendResult::sent) ++counters_.frames_not_sent;
  ++counters_.diagnostics_frames;
}

}  // namespace agw::gateway
