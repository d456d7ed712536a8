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
      case CanErrc::kInvalidId:
        return "CAN id out of range (11 bits standard, 29 bits extended)";
      case CanErrc::kInvalidLength:
        return "invalid CAN payload length (classic: 0..8; FD: 0..8, 12, 16, 20, 24, 32, 48, 64)";
      case CanErrc::kRemoteFdFrame:
        return "CAN FD has no remote frames";
      case CanErrc::kFdNotEnabled:
        return "CAN FD frame on a socket opened without CAN FD";
      case CanErrc::kUnexpectedFrameSize:
        return "received a frame of unexpected size (neither CAN_MTU nor CANFD_MTU)";
      case CanErrc::kInvalidInterfaceName:
        return "invalid CAN interface name (empty or longer than 15 characters)";
      case CanErrc::kNotOpen:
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
    case LinkState::kClosed:
      return "closed";
    case LinkState::kUp:
      return "up";
    case LinkState::kDown:
      return "down";
    case LinkState::kAbsent:
      return "absent";
  }
  return "unknown";
}

std::string_view to_string(SendResult r) noexcept {
  switch (r) {
    case SendResult::kSent:
      return "sent";
    case SendResult::kQueueFull:
      return "queue-full";
    case SendResult::kLinkDown:
      return "link-down";
    case SendResult::kInvalidFrame:
      return "invalid-frame";
    case SendResult::kFailed:
      return "failed";
  }
  return "unknown";
}

}  // namespace agw::gateway::can
