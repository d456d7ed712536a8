// gateway/pipeline/can_transmitter.hpp — what the pipeline needs from the CAN side: send a frame
// without blocking, and the two link indications of the Diagnostics frame. The daemon uses
// SocketTransmitter (a CanSocket); tests use a recording fake.
#pragma once

#include "gateway/can/can_error.hpp"
#include "gateway/can/can_socket.hpp"
#include "gateway/can/status.hpp"
#include "protocol/can_frame.hpp"

namespace agw::gateway {

class CanTransmitter {
 public:
  virtual ~CanTransmitter() = default;
  /// Never blocks, never allocates (CanSocket::send semantics).
  virtual can::SendResult send(const protocol::CanFrame& frame) noexcept = 0;
  /// True if a frame was dropped for a full TX queue since the previous call.
  virtual bool take_tx_overflow() noexcept = 0;
  /// The worst bus error state since the previous call.
  virtual can::CanErrorState take_worst_error_state() noexcept = 0;
};

class SocketTransmitter final : public CanTransmitter {
 public:
  explicit SocketTransmitter(can::CanSocket& socket) noexcept : socket_(&socket) {}
  can::SendResult send(const protocol::CanFrame& frame) noexcept override {
    return socket_->send(frame);
  }
  bool take_tx_overflow() noexcept override { return socket_->take_tx_overflow(); }
  can::CanErrorState take_worst_error_state() noexcept override {
    return socket_->error_tracker().take_worst_state();
  }

 private:
  can::CanSocket* socket_;
};

}  // namespace agw::gateway
