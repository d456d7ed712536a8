// gateway/pipeline/can_transmitter.hpp — what the pipeline needs from the CAN side: send a frame
// without blocking, and the two link indications of the Diagnostics frame. The daemon uses
// SocketTransmitter (a CanSocket); tests use a recording fake.
#pragma once

#include <cstddef>
#include <span>

#include "gateway/can/can_error.hpp"
#include "gateway/can/can_socket.hpp"
#include "gateway/can/status.hpp"
#include "protocol/can_frame.hpp"

namespace agw::gateway::pipeline {

class CanTransmitter {
 public:
  virtual ~CanTransmitter() = default;
  /// Never blocks, never allocates (CanSocket::send semantics).
  virtual can::SendResult send(const protocol::CanFrame& frame) noexcept = 0;
  /// Sends `frames` in order, results[i] for frames[i] (results.size() ≥ frames.size()), with
  /// as few system calls as the transmitter can (SocketTransmitter: one sendmmsg). Default:
  /// send() for each.
  virtual void send_batch(std::span<const protocol::CanFrame> frames,
                          std::span<can::SendResult> results) noexcept {
    for (std::size_t i = 0; i < frames.size(); ++i)
      results[i] = send(frames[i]);
  }
  /// True if a frame was dropped for a full TX queue since the previous call.
  virtual bool take_tx_overflow() noexcept = 0;
  /// The worst bus error state since the previous call.
  virtual can::CanErrorState take_worst_error_state() noexcept = 0;
};

class SocketTransmitter final : public CanTransmitter {
 public:
  explicit SocketTransmitter(can::CanSocket& socket) noexcept : socket_(&socket) {}
  can::SendResult send(const protocol::CanFrame& frame) noexcept override {
    return can::send_result(socket_->send(frame));
  }
  void send_batch(std::span<const protocol::CanFrame> frames,
                  std::span<can::SendResult> results) noexcept override {
    socket_->send_batch(frames, results);
  }
  bool take_tx_overflow() noexcept override { return socket_->take_tx_overflow(); }
  can::CanErrorState take_worst_error_state() noexcept override {
    return socket_->error_tracker().take_worst_state();
  }

 private:
  can::CanSocket* socket_;
};

}  // namespace agw::gateway::pipeline
