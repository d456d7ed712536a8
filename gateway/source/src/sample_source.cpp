// The "agw.source" error category (sample_source.hpp).
#include "gateway/source/sample_source.hpp"

#include <string>

namespace agw::gateway::source {
namespace {

class SourceCategory final : public std::error_category {
 public:
  [[nodiscard]] const char* name() const noexcept override { return "agw.source"; }
  [[nodiscard]] std::string message(int ev) const override {
    switch (static_cast<SourceErrc>(ev)) {
      case SourceErrc::kEndOfStream:
        return "end of the sample stream";
      case SourceErrc::kNotStarted:
        return "source not started";
    }
    return "unknown source error " + std::to_string(ev);
  }
};

}  // namespace

const std::error_category& source_category() noexcept {
  static const SourceCategory category;
  return category;
}

}  // namespace agw::gateway::source
