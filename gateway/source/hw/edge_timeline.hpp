// gateway/source/hw/edge_timeline.hpp — GPIO edges of several lines (Q0, Q1, TURNS) in one time
// order, so that a sample taken at t sees the latch states and the TURNS decoder as they were
// at t, not as they are when the sample is read.
//
// Contract:
//  - Fixed capacity, allocated in the constructor; push()/pop_until() do not allocate.
//  - push() keeps the queue sorted by time (stable for equal times). Each line's edges arrive in
//    order, lines interleave arbitrarily, so insertion from the back is short.
//  - When full, push() hands back the oldest edge (`evicted`) for the caller to apply early.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace agw::gateway::source::hw {

enum class LineRole : std::uint8_t { kQ0 = 0, kQ1 = 1, kTurns = 2 };

struct TimedEdge {
  std::int64_t t_ns = 0;
  LineRole role = LineRole::kQ0;
  bool rising = false;
};

class EdgeTimeline {
 public:
  explicit EdgeTimeline(std::size_t capacity = 1024);

  /// Inserts `e`. Returns true when the queue was full and `evicted` holds the oldest edge.
  bool push(const TimedEdge& e, TimedEdge& evicted) noexcept;

  /// Calls fn(const TimedEdge&) for every queued edge with t_ns ≤ t, oldest first, and removes
  /// them.
  template <typename Fn>
  void pop_until(std::int64_t t, Fn&& fn) noexcept {
    while (size_ > 0 && ring_[head_].t_ns <= t) {
      const TimedEdge e = ring_[head_];
      head_ = (head_ + 1) % ring_.size();
      --size_;
      fn(e);
    }
  }

  void clear() noexcept { head_ = size_ = 0; }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return ring_.size(); }

 private:
  std::vector<TimedEdge> ring_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace agw::gateway::source::hw
