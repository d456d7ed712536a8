// protocol/dbc/diagnostic.hpp — one message of the DBC parser about its input: severity, place and
// what was expected. Printed in the compiler style "file:line:col: error: …" that editors and CI
// logs understand.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "protocol/dbc/model.hpp"

namespace agw::protocol::dbc {

enum class Severity : std::uint8_t {
  kNote,     ///< information (e.g. "strings read as Windows-1252"); never a problem
  kWarning,  ///< accepted, but not what the DBC spec says (tolerant mode, or harmless quirks)
  kError,    ///< rejected: no Database is returned
};

struct Diagnostic {
  Severity severity = Severity::kError;
  std::string file;         ///< as given in ParseOptions::file_name
  SourceLocation location;  ///< 1-based line and column (bytes); {0, 0} when not about a place
  std::string message;      ///< says what was found and what was expected
  friend bool operator==(const Diagnostic&, const Diagnostic&) = default;
};

/// "note", "warning" or "error".
[[nodiscard]] std::string_view to_string(Severity severity) noexcept;

/// "file:line:col: error: message" ("file: error: message" when the location is {0, 0}).
[[nodiscard]] std::string format(const Diagnostic& diagnostic);

}  // namespace agw::protocol::dbc
