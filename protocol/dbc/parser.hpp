// protocol/dbc/parser.hpp — DBC text → Database, with diagnostics.
//
// Contract:
//  * Never crashes, hangs or allocates without bound, whatever the input: the work and memory are
//    linear in the input size, the input size and the number of diagnostics are capped
//    (ParseLimits), and there is no recursion.
//  * `database` is present if and only if there is no diagnostic of severity kError.
//  * Every diagnostic carries file:line:col and says what was expected; they come in file order.
//  * Strict mode: the DBC spec plus layout checks (overlapping signals within a multiplexer group,
//    signals outside the frame, duplicate message ids/names and signal names, ids out of range,
//    references to unknown messages/signals). Tolerant mode accepts the real-world quirks listed
//    in protocol/dbc/DESIGN.md, each as a warning.
//  * Every signal in a returned Database has 1..64 bits and lies within 64 bytes (both modes), and
//    a float32/float64 signal has 32/64 bits, so a codec may index a 64-byte buffer unchecked.
//  * Input: UTF-8 (BOM accepted with a warning), LF or CRLF. A file that is not valid UTF-8 has its
//    strings (comments, units, value texts) read as Windows-1252 and converted to UTF-8, with a
//    note. The model always holds UTF-8 and LF line breaks.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "protocol/dbc/diagnostic.hpp"
#include "protocol/dbc/model.hpp"

namespace agw::protocol::dbc {

enum class Mode : std::uint8_t {
  kStrict,    ///< spec + layout checks; every quirk is an error
  kTolerant,  ///< real-world quirks accepted as warnings
};

struct ParseLimits {
  std::size_t max_input_bytes = std::size_t{64} << 20;  ///< larger input: one error, no parse
  std::size_t max_diagnostics = 200;  ///< more errors: parsing stops; more warnings: suppressed
};

struct ParseOptions {
  Mode mode = Mode::kStrict;
  std::string file_name = "<input>";  ///< used in diagnostics only
  ParseLimits limits{};
};

struct ParseResult {
  std::optional<Database> database;  ///< present iff no error
  std::vector<Diagnostic> diagnostics;

  [[nodiscard]] bool ok() const noexcept { return database.has_value(); }
  [[nodiscard]] std::size_t count(Severity severity) const noexcept;
};

/// Parses DBC text.
[[nodiscard]] ParseResult parse(std::string_view text, const ParseOptions& options);

/// Reads and parses a file; a read error is reported as an error diagnostic (file name, location
/// {0, 0}). `options.file_name` is replaced by `path` when empty or "<input>".
[[nodiscard]] ParseResult parse_file(const std::filesystem::path& path, ParseOptions options);
[[nodiscard]] ParseResult parse_file(const std::filesystem::path& path, Mode mode);

}  // namespace agw::protocol::dbc
