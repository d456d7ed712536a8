#include "gateway/source/hw/gpio_inputs.hpp"

#include <fmt/format.h>

#include <cstring>
#include <utility>

namespace agw::gateway::source::hw {
namespace {

constexpr std::size_t kEdgeScratch = 64;

}  // namespace

void GpioInputs::reset(std::size_t edge_queue_capacity) {
  scratch_.assign(kEdgeScratch, LineEdge{});
  timeline_ = EdgeTimeline(edge_queue_capacity);
}

std::expected<void, SourceError> GpioInputs::open(GpioChip& chip, const HwSourceConfig& cfg) {
  const std::array<const GpioLineConfig*, 2> q = {&cfg.q0, &cfg.q1};
  for (std::size_t i = 0; i < 2; ++i) {
    if (!q[i]->used()) continue;
    const LineRequest req = q[i]->request();
    std::expected<bool, std::error_code> v;
    if (cfg.latch_mode == LatchMode::kEdges) {
      auto line = chip.request_edges(req);
      if (!line) return std::unexpected(std::move(line.error()));
      edges_[i] = std::move(*line);
      v = edges_[i]->value();
    } else {
      auto line = chip.request_input(req);
      if (!line) return std::unexpected(std::move(line.error()));
      levels_[i] = std::move(*line);
      v = levels_[i]->value();
    }
    if (!v) {
      return std::unexpected(
          SourceError{make_error_code(HwErrc::kGpioUnavailable),
                      fmt::format("reading Q{} (GPIO line {} of {}) failed: {}", i, req.offset,
                                  chip.name(), std::strerror(v.error().value()))});
    }
    state_[i] = *v;
  }
  return {};
}

void GpioInputs::close() noexcept {
  for (auto& q : edges_)
    q.reset();
  for (auto& q : levels_)
    q.reset();
}

void GpioInputs::watch(PollSet& poll) const noexcept {
  for (const auto& q : edges_) {
    if (q) poll.add(q->fd());
  }
}

void GpioInputs::gpio_error() noexcept {
  ++counters_.gpio_errors;
  flags_ |= hw_flag::kGpioError;
}

void GpioInputs::apply(const TimedEdge& e, TurnsChannel& turns) noexcept {
  if (e.role == LineRole::kTurns) {
    turns.on_edge(e.t_ns, e.rising);
    return;
  }
  const auto i = static_cast<std::size_t>(e.role);
  if (state_[i] == e.rising) {
    ++counters_.edges_lost;
    flags_ |= hw_flag::kEdgesLost;
  }
  state_[i] = e.rising;
}

void GpioInputs::drain(TurnsChannel& turns, bool adc_lost, bool has_last,
                       std::int64_t last_t_ns) noexcept {
  const std::array<std::pair<EdgeEventSource*, LineRole>, 3> src = {
      {{edges_[0].get(), LineRole::kQ0},
       {edges_[1].get(), LineRole::kQ1},
       {turns.edges(), LineRole::kTurns}}};
  for (const auto& [line, role] : src) {
    if (line == nullptr) continue;
    for (;;) {
      auto n = line->read_events(scratch_);
      if (!n) {
        gpio_error();
        break;
      }
      for (std::size_t k = 0; k < *n; ++k) {
        ++counters_.edges;
        const TimedEdge e{scratch_[k].t_ns, role, scratch_[k].rising};
        if (adc_lost || (turns.watching_carrier() && role == LineRole::kTurns)) {
          apply(e, turns);  // no samples to merge with (ADC gone), or watching the carrier
        } else if (has_last && e.t_ns <= last_t_ns) {
          ++counters_.late_edges;
          flags_ |= hw_flag::kLateEdge;
          apply(e, turns);
        } else {
          TimedEdge evicted{};
          if (timeline_.push(e, evicted)) {
            ++counters_.edge_queue_overflows;
            apply(evicted, turns);
          }
        }
      }
      if (*n < scratch_.size()) break;
    }
  }
}

void GpioInputs::read_levels() noexcept {
  for (std::size_t i = 0; i < 2; ++i) {
    if (!levels_[i]) continue;
    auto v = levels_[i]->value();
    if (!v) {
      gpio_error();
      continue;
    }
    state_[i] = *v;
  }
}

void GpioInputs::add_counters(HwCounters& c) const noexcept {
  c.edges += counters_.edges;
  c.edges_lost += counters_.edges_lost;
  c.late_edges += counters_.late_edges;
  c.edge_queue_overflows += counters_.edge_queue_overflows;
  c.gpio_errors += counters_.gpio_errors;
}

std::uint32_t GpioInputs::take_flags() noexcept {
  return std::exchange(flags_, 0u);
}

}  // namespace agw::gateway::source::hw
