// gateway/pipeline/response_queue.hpp — the CommandStateMachine's ResponseSink: encodes each
// Response into a CalResponse frame and sends it; a frame the kernel refuses for a full TX
// queue or a down link (CanSocket drops those by policy) waits in a small fixed queue and is
// retried, in order, on every flush() (the daemon flushes on each sample tick). No response is
// lost silently: one that cannot go out within max_age, or that finds the queue full, is
// dropped and counted (the daemon logs the counters).
//
// Order is kept: while frames are pending, new responses queue behind them. No allocation.
// Single thread (the event loop's).
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>

#include "gateway/commands/command_frames.hpp"
#include "gateway/commands/command_state_machine.hpp"
#include "gateway/pipeline/can_transmitter.hpp"
#include "gateway/security/clock.hpp"

namespace agw::gateway::pipeline {

struct ResponseQueueCounters {
  std::uint64_t responses = 0;   ///< responses handed to send()
  std::uint64_t sent = 0;        ///< frames accepted by the kernel (at once or on a retry)
  std::uint64_t deferred = 0;    ///< responses that had to wait (queue full / link down)
  std::uint64_t retries = 0;     ///< send attempts from flush()
  std::uint64_t expired = 0;     ///< dropped after max_age without success
  std::uint64_t overflowed = 0;  ///< dropped because kCapacity were already waiting
  std::uint64_t invalid = 0;     ///< frames the socket refused as inexpressible (a bug)
};

class ResponseQueue final : public commands::ResponseSink {
 public:
  static constexpr std::size_t kCapacity = 16;

  ResponseQueue(const commands::CommandFrameCodec& codec, CanTransmitter& tx,
                const security::MonotonicClock& clock,
                std::chrono::milliseconds max_age = std::chrono::milliseconds(1000)) noexcept
      : codec_(&codec), tx_(&tx), clock_(&clock), max_age_(max_age) {}

  void send(const commands::Response& response) noexcept override;
  /// Retries the waiting frames in order until one is refused again.
  void flush() noexcept;

  [[nodiscard]] std::size_t pending() const noexcept { return count_; }
  [[nodiscard]] const ResponseQueueCounters& counters() const noexcept { return counters_; }

 private:
  struct Entry {
    protocol::CanFrame frame{};
    security::MonotonicTime since{};
  };
  /// true: the frame is gone (sent or dropped for good); false: retry later.
  bool try_send(const protocol::CanFrame& frame) noexcept;

  const commands::CommandFrameCodec* codec_;
  CanTransmitter* tx_;
  const security::MonotonicClock* clock_;
  std::chrono::milliseconds max_age_;
  std::array<Entry, kCapacity> ring_{};
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  ResponseQueueCounters counters_{};
};

}  // namespace agw::gateway::pipeline
