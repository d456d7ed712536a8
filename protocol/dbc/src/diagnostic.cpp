// Formatting of parser diagnostics.
#include "protocol/dbc/diagnostic.hpp"

#include <fmt/format.h>

namespace agw::protocol::dbc {

std::string_view to_string(Severity severity) noexcept {
  switch (severity) {
    case Severity::kNote:
      return "note";
    case Severity::kWarning:
      return "warning";
    case Severity::kError:
      return "error";
  }
  return "error";
}

std::string format(const Diagnostic& diagnostic) {
  if (diagnostic.location.line == 0) {
    return fmt::format("{}: {}: {}", diagnostic.file, to_string(diagnostic.severity),
                       diagnostic.message);
  }
  return fmt::format("{}:{}:{}: {}: {}", diagnostic.file, diagnostic.location.line,
                     diagnostic.location.column, to_string(diagnostic.severity),
                     diagnostic.message);
}

}  // namespace agw::protocol::dbc
