#include "gateway/source/hw/edge_timeline.hpp"

namespace agw::gateway::source::hw {

EdgeTimeline::EdgeTimeline(std::size_t capacity) : ring_(capacity < 1 ? 1 : capacity) {}

bool EdgeTimeline::push(const TimedEdge& e, TimedEdge& evicted) noexcept {
  const std::size_t cap = ring_.size();
  bool full = false;
  if (size_ == cap) {
    evicted = ring_[head_];
    head_ = (head_ + 1) % cap;
    --size_;
    full = true;
  }
  // Insert from the back: shift later edges one slot up.
  std::size_t pos = size_;  // logical position
  while (pos > 0 && ring_[(head_ + pos - 1) % cap].t_ns > e.t_ns) {
    ring_[(head_ + pos) % cap] = ring_[(head_ + pos - 1) % cap];
    --pos;
  }
  ring_[(head_ + pos) % cap] = e;
  ++size_;
  return full;
}

}  // namespace agw::gateway::source::hw
