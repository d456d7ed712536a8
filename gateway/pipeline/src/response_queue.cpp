// ResponseQueue: see response_queue.hpp.
#include "gateway/pipeline/response_queue.hpp"

namespace agw::gateway::pipeline {

bool ResponseQueue::try_send(const protocol::CanFrame& frame) noexcept {
  switch (tx_->send(frame)) {
    case can::SendResult::kSent:
      ++counters_.sent;
      return true;
    case can::SendResult::kInvalidFrame:
      ++counters_.invalid;
      return true;
    case can::SendResult::kQueueFull:
    case can::SendResult::kLinkDown:
    case can::SendResult::kFailed:
      break;
  }
  return false;
}

void ResponseQueue::send(const commands::Response& response) noexcept {
  ++counters_.responses;
  const protocol::CanFrame frame = codec_->encode(response);
  if (count_ == 0 && try_send(frame)) return;
  ++counters_.deferred;
  if (count_ == kCapacity) {
    // The oldest has waited longest and is the most likely to be stale for the tester.
    head_ = (head_ + 1) % kCapacity;
    --count_;
    ++counters_.overflowed;
  }
  Entry& e = ring_[(head_ + count_) % kCapacity];
  e.frame = frame;
  e.since = clock_->now();
  ++count_;
}

void ResponseQueue::flush() noexcept {
  if (count_ == 0) return;
  const security::MonotonicTime now = clock_->now();
  while (count_ > 0) {
    Entry& e = ring_[head_];
    if (now - e.since > max_age_) {
      ++counters_.expired;
    } else {
      ++counters_.retries;
      if (!try_send(e.frame)) return;
    }
    head_ = (head_ + 1) % kCapacity;
    --count_;
  }
}

}  // namespace agw::gateway::pipeline
