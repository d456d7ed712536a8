// calib/io/src/error.cpp — the io error category and the "file:line:col: message" form.
#include "calib/io/error.hpp"

#include <fmt/format.h>

namespace agw::calib::io {
namespace {

class IoCategory final : public std::error_category {
 public:
  [[nodiscard]] const char* name() const noexcept override { return "agw.calib.io"; }
  [[nodiscard]] std::string message(int value) const override {
    switch (static_cast<IoErrc>(value)) {
      case IoErrc::kOk:
        return "ok";
      case IoErrc::kEmptyFile:
        return "empty file";
      case IoErrc::kMissingColumn:
        return "missing column";
      case IoErrc::kDuplicateColumn:
        return "duplicate column";
      case IoErrc::kFieldCount:
        return "wrong number of fields";
      case IoErrc::kNotANumber:
        return "not a number";
      case IoErrc::kNotFinite:
        return "not a finite number";
      case IoErrc::kTimeNotIncreasing:
        return "time not strictly increasing";
      case IoErrc::kNotABit:
        return "not 0 or 1";
      case IoErrc::kBadQuadrantCount:
        return "bad quadrant count";
      case IoErrc::kSyntax:
        return "syntax error";
      case IoErrc::kUnknownKey:
        return "unknown key";
      case IoErrc::kMissingKey:
        return "missing key";
      case IoErrc::kWrongType:
        return "wrong type";
      case IoErrc::kOutOfRange:
        return "out of range";
      case IoErrc::kInvalidValue:
        return "invalid value";
      case IoErrc::kUnknownScenario:
        return "unknown scenario";
      case IoErrc::kUnsupportedFormat:
        return "unsupported format";
    }
    return "unknown io error";
  }
};

}  // namespace

const std::error_category& io_category() noexcept {
  static const IoCategory category;
  return category;
}

std::string IoError::to_string() const {
  if (line == 0) return fmt::format("{}: {}", file, message);
  if (column == 0) return fmt::format("{}:{}: {}", file, line, message);
  return fmt::format("{}:{}:{}: {}", file, line, column, message);
}

}  // namespace agw::calib::io
