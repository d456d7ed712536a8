// SimSource: see sim_source.hpp.
#include "gateway/source/sim/sim_source.hpp"

#include <cmath>
#include <utility>

namespace agw::gateway::source::sim {
namespace {

std::int64_t to_ns(double t_s) noexcept {
  return static_cast<std::int64_t>(std::llround(t_s * 1e9));
}

}  // namespace

SimSource::SimSource(calib::sim::Scenario scenario, SimSourceOptions options)
    : scenario_(std::move(scenario)), options_(options), name_("sim:" + scenario_.name) {}

std::expected<void, SourceError> SimSource::start() {
  auto sim = calib::sim::Simulator::create(scenario_);
  if (!sim) {
    return std::unexpected(SourceError{
        std::make_error_code(std::errc::invalid_argument),
        "scenario '" + scenario_.name + "': " + sim.error().field + ": " + sim.error().message});
  }
  sim_.emplace(std::move(*sim));
  have_epoch_ = false;
  have_pending_ = false;
  return {};
}

void SimSource::stop() noexcept {
  sim_.reset();
}

std::expected<std::size_t, std::error_code> SimSource::read(std::span<calib::Sample> out,
                                                            std::int64_t now_ns) noexcept {
  if (!sim_) return std::unexpected(make_error_code(source::SourceErrc::kNotStarted));
  if (!have_epoch_) {
    epoch_ns_ = now_ns;
    have_epoch_ = true;
  }
  std::size_t n = 0;
  while (n < out.size()) {
    if (!have_pending_) {
      sim_->next(pending_, pending_truth_);
      have_pending_ = true;
    }
    const std::int64_t due_ns = epoch_ns_ + to_ns(pending_.t_s);
    if (due_ns > now_ns) break;
    const std::int64_t lag = now_ns - due_ns;
    if (lag > options_.max_lag.count()) {
      // Stalled: let simulated time pause rather than deliver a burst of old samples.
      epoch_ns_ += lag;
      skipped_ns_ += lag;
      counters_.overruns +=
          static_cast<std::uint64_t>(static_cast<double>(lag) * 1e-9 * scenario_.sample_rate_hz);
    }
    out[n++] = pending_;
    last_truth_ = pending_truth_;
    have_pending_ = false;
  }
  counters_.samples += n;
  return n;
}

std::int64_t SimSource::sample_time_ns(const calib::Sample& s) const noexcept {
  return epoch_ns_ + to_ns(s.t_s);
}

}  // namespace agw::gateway::source::sim
