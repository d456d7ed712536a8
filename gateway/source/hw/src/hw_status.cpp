#include "gateway/source/hw/hw_status.hpp"

#include <string>

namespace agw::gateway::source::hw {
namespace {

class HwCategory final : public std::error_category {
 public:
  [[nodiscard]] const char* name() const noexcept override { return "agw.hw"; }
  [[nodiscard]] std::string message(int ev) const override {
    switch (static_cast<HwErrc>(ev)) {
      case HwErrc::kConfigInvalid:
        return "invalid hw source configuration";
      case HwErrc::kDeviceNotFound:
        return "IIO device not found";
      case HwErrc::kAttributeMissing:
        return "sysfs attribute missing";
      case HwErrc::kAttributeInvalid:
        return "sysfs attribute unparsable";
      case HwErrc::kScanTypeInvalid:
        return "unsupported IIO scan element type";
      case HwErrc::kDeviceNodeMissing:
        return "IIO character device missing";
      case HwErrc::kDeviceLost:
        return "IIO device lost";
      case HwErrc::kDataTimeout:
        return "no data from the IIO device";
      case HwErrc::kGpioUnavailable:
        return "GPIO chip or line unavailable";
      case HwErrc::kPathTooLong:
        return "path too long";
      case HwErrc::kBusy:
        return "TURNS pulse sequence in progress";
    }
    return "unknown hw error";
  }
};

}  // namespace

const std::error_category& hw_category() noexcept {
  static const HwCategory category;
  return category;
}

std::error_code make_error_code(HwErrc e) noexcept {
  return {static_cast<int>(e), hw_category()};
}

std::string_view to_string(TurnsState s) noexcept {
  switch (s) {
    case TurnsState::kDisabled:
      return "disabled";
    case TurnsState::kDriving:
      return "driving";
    case TurnsState::kWaitingCarrier:
      return "waiting-carrier";
    case TurnsState::kValid:
      return "valid";
    case TurnsState::kCarrierLost:
      return "carrier-lost";
  }
  return "?";
}

}  // namespace agw::gateway::source::hw
