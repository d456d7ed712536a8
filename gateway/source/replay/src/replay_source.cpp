// ReplaySource: see replay_source.hpp.
#include "gateway/source/replay/replay_source.hpp"

#include <cmath>
#include <utility>

#include "calib/io/samples_csv.hpp"

namespace agw::gateway::source::replay {

ReplaySource::ReplaySource(ReplayOptions options)
    : options_(std::move(options)), name_("replay:" + options_.path) {}

std::expected<void, SourceError> ReplaySource::start() {
  if (!(options_.speed > 0.0) || !std::isfinite(options_.speed)) {
    return std::unexpected(SourceError{std::make_error_code(std::errc::invalid_argument),
                                       "replay speed must be a positive number"});
  }
  auto table = calib::io::read_samples_csv(options_.path);
  if (!table) {
    return std::unexpected(SourceError{
        table.error().code ? table.error().code : std::make_error_code(std::errc::invalid_argument),
        table.error().to_string()});
  }
  samples_ = std::move(table->samples);
  if (options_.loop && samples_.size() < 2) {
    return std::unexpected(
        SourceError{std::make_error_code(std::errc::invalid_argument),
                    options_.path + ": a looped replay needs at least two samples"});
  }
  if (samples_.size() >= 2) {
    const std::size_t n = samples_.size();
    loop_length_s_ =
        samples_[n - 1].t_s - samples_[0].t_s + (samples_[n - 1].t_s - samples_[n - 2].t_s);
  }
  started_ = true;
  have_epoch_ = false;
  next_ = 0;
  loop_ = 0;
  ended_ = false;
  return {};
}

void ReplaySource::stop() noexcept {
  started_ = false;
}

std::int64_t ReplaySource::sample_time_ns(const calib::Sample& s) const noexcept {
  const double since_start_s = (s.t_s - samples_.front().t_s) / options_.speed;
  return epoch_ns_ + static_cast<std::int64_t>(std::llround(since_start_s * 1e9));
}

std::expected<std::size_t, std::error_code> ReplaySource::read(std::span<calib::Sample> out,
                                                               std::int64_t now_ns) noexcept {
  if (!started_) return std::unexpected(make_error_code(source::SourceErrc::kNotStarted));
  if (ended_) {
    if (options_.on_end == ReplayEnd::kStop)
      return std::unexpected(make_error_code(source::SourceErrc::kEndOfStream));
    return std::size_t{0};
  }
  if (!have_epoch_) {
    epoch_ns_ = now_ns;
    have_epoch_ = true;
  }
  const double t0 = samples_.front().t_s;
  std::size_t n = 0;
  while (n < out.size()) {
    if (next_ == samples_.size()) {
      if (!options_.loop) {
        ended_ = true;
        break;
      }
      next_ = 0;
      ++loop_;
      continue;
    }
    calib::Sample s = samples_[next_];
    s.t_s += static_cast<double>(loop_) * loop_length_s_;
    const double since_start_s = (s.t_s - t0) / options_.speed;
    const std::int64_t due_ns =
        epoch_ns_ + static_cast<std::int64_t>(std::llround(since_start_s * 1e9));
    if (due_ns > now_ns) break;
    out[n++] = s;
    ++next_;
  }
  counters_.samples += n;
  if (n == 0 && ended_ && options_.on_end == ReplayEnd::kStop)
    return std::unexpected(make_error_code(source::SourceErrc::kEndOfStream));
  return n;
}

}  // namespace agw::gateway::source::replay
