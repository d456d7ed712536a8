// gateway/can/src/status.cpp — names of the states and error codes in status.hpp.
#include "gateway/can/status.hpp"

#include <string>

namespace agw::gateway::can {
namespace {

class CanCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "agw.can"; }
  std::string message(int code) const override {
    switch (static_cast<CanErrc>(code)) {
      case CanErrc::invalid_id:
        return "CAN id out of range (11 bits standard, 29 bits extended)";
      case CanErrc::invalid_length:
        return "invalid CAN payload length (classic: 0..8; FD: 0..8, 12, 16, 20, 24, 32, 48, 64)";
      case CanErrc::remote_fd_frame:
        return "CAN FD has no remote frames";
      case CanErrc::fd_not_enabled:
        return "CAN FD frame on a socket opened without CAN FD";
      case CanErrc::unexpected_frame_size:
        return "received a frame of unexpected size (neither CAN_MTU nor CANFD_MTU)";
      case CanErrc::invalid_interface_name:
        return "invalid CAN interface name (empty or longer than 15 characters)";
      case CanErrc::not_open:
        return "CAN socket is not open";
    }
    return "unknown agw.can error " + std::to_string(code);
  }
};

}  // namespace

const std::error_category& can_category() noexcept {
  static const CanCategory category;
  return category;
}

std::string_view to_string(LinkState s) noexcept {
  switch (s) {
    case LinkState::closed:
      return "closed";
    case LinkState::up:
      return "up";
    case LinkState::down:
      return "down";
    case LinkState::absent:
      return "absent";
  }
  return "unknown";
}

std::string_view to_string(SendResult r) noexcept {
  switch (r) {
    case SendResult::sent:
      return "sent";
    case SendResult::queue_full:
      return "queue-full";
    case SendResult::link_down:
      return "link-down";
    case SendResult::invalid_frame:
      return "invalid-frame";
    case SendResult::failed:
      return "failed";
  }
  return "unknown";
}

}  // namespace agw::gateway::can
