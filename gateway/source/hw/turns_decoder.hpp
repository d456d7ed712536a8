// gateway/source/hw/turns_decoder.hpp — reads the TMAG6181 turn counter from the PWM on its
// TURNS pin, given the pin's edges with timestamps.
//
// Datasheet facts (SLYS048, §6.3.6): 11-bit up/down counter, one count per 90°, incremented for
// clockwise rotation; PWM carrier 2.5 kHz typical; count 0 ↔ 50 % duty. The slope of duty
// versus count (datasheet Figure 6-14) is not in the facts we have, so it is configuration:
//
//   duty = high_time / period = duty_at_zero + duty_per_count · count,   count ∈ [−1024, 1023]
//
// Default duty_per_count = 0.4/1024 (10 % … 89.96 % over the 11-bit range) — an assumption to
// check against Figure 6-14 on the bench. At 2.5 kHz one count is then 156 ns of high time;
// Linux GPIO edge timestamps jitter by microseconds, so a single period cannot resolve a count
// and the decoder averages the duty over `average_periods` periods.
//
// Contract:
//  - on_edge() takes the edges of the TURNS line in time order (logical levels: "high" is the
//    released, pulled-up state). Pulses shorter than min_pulse_ns (a spike, both of its edges)
//    are removed. Two edges of the same direction in a row mean an edge was lost: the period in
//    progress is discarded.
//  - A period (rising → falling → rising) counts when its length is within period_tolerance of
//    1/carrier_hz and its duty maps into the 11-bit range; the count is the rounded mean count
//    of the last `average_periods` periods (a full window: average + confirm periods after a
//    cold start, 4 ms with the defaults), ignored when it is further than max_fraction from an
//    integer, and published once `confirm_periods` consecutive periods agree.
//  - count(): the published count (TI's sign: + clockwise) or nullopt while none is confirmed or
//    when no valid period ended within lost_after_periods carrier periods (lost carrier: line
//    stuck, counter disabled, sensor asleep). Recovery needs a fresh confirmation.
//  - advance_to(t) must be called with t ≥ the last edge before count() is read for time t.
//  - No allocation, no I/O.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <system_error>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {

struct TurnsPwmConfig {
  double carrier_hz = 2500.0;
  double period_tolerance = 0.25;  ///< accepted period: (1 ± tol)/carrier_hz (RC oscillator)
  double duty_at_zero = 0.5;
  double duty_per_count = 0.4 / 1024.0;  ///< ASSUMPTION, see file comment; may be negative
  std::int64_t min_pulse_ns = 2000;      ///< shorter pulses are glitches
  unsigned average_periods = 8;          ///< 1 … kMaxAveragePeriods
  unsigned confirm_periods = 2;          ///< ≥ 1
  unsigned lost_after_periods = 5;       ///< ≥ 2
  double max_fraction = 0.35;            ///< 0 < f < 0.5
};

class TurnsPwmDecoder {
 public:
  static constexpr unsigned kMaxAveragePeriods = 64;
  static constexpr std::int32_t kMinCount = -1024;
  static constexpr std::int32_t kMaxCount = 1023;

  struct Stats {
    std::uint64_t periods = 0;         ///< valid periods measured
    std::uint64_t glitches = 0;        ///< spikes removed
    std::uint64_t bad_periods = 0;     ///< periods outside tolerance / duty out of range
    std::uint64_t ambiguous = 0;       ///< mean duty between two counts
    std::uint64_t edges_lost = 0;      ///< same-direction edges in a row
    std::uint64_t carrier_losses = 0;  ///< valid → lost transitions
  };

  /// Empty string when `c` is usable; else which field is wrong.
  [[nodiscard]] static std::string validate(const TurnsPwmConfig& c);

  explicit TurnsPwmDecoder(const TurnsPwmConfig& c = {}) noexcept;

  /// Forgets the carrier (after the gateway drove the line itself); state → kWaitingCarrier.
  void reset() noexcept;
  void on_edge(std::int64_t t_ns, bool rising) noexcept;
  void advance_to(std::int64_t t_ns) noexcept;

  [[nodiscard]] std::optional<std::int32_t> count() const noexcept {
    return published_ ? std::optional<std::int32_t>(count_) : std::nullopt;
  }
  [[nodiscard]] TurnsState state() const noexcept;
  [[nodiscard]] const Stats& stats() const noexcept { return stats_; }
  /// Nominal carrier period in ns.
  [[nodiscard]] std::int64_t period_ns() const noexcept { return nominal_ns_; }

 private:
  void commit(std::int64_t t_ns, bool rising) noexcept;
  void period_done(std::int64_t period_ns, std::int64_t high_ns, std::int64_t end_ns) noexcept;
  void lose() noexcept;

  TurnsPwmConfig cfg_;
  std::int64_t nominal_ns_;
  std::int64_t lost_ns_;

  // glitch filter: the newest edge waits until it is older than min_pulse
  bool has_pending_ = false;
  std::int64_t pending_t_ = 0;
  bool pending_rising_ = false;

  // committed edge stream
  bool level_known_ = false;
  bool level_ = false;
  bool have_rise_ = false, have_fall_ = false;
  std::int64_t rise_t_ = 0, fall_t_ = 0;
  std::int64_t last_edge_t_ = 0;
  bool any_edge_ = false;

  // averaging window of duties
  std::array<double, kMaxAveragePeriods> duty_{};
  unsigned duty_n_ = 0, duty_head_ = 0;

  // confirmation
  std::int32_t candidate_ = 0;
  unsigned run_ = 0;
  bool published_ = false;
  std::int32_t count_ = 0;
  std::int64_t last_good_t_ = 0;
  bool lost_ = false;

  Stats stats_{};
};

}  // namespace agw::gateway::source::hw
