// DBC parser: the phases over one text. Input checks and the encoding (here), then phase 1, syntax
// (statement_parser.hpp over lexer.hpp), phase 2, resolution of the statements that refer to
// messages, signals, nodes and environment variables (resolve.cpp), and phase 3, the layout
// checks (layout_check.cpp); every phase reports to one DiagnosticSink.
#include "protocol/dbc/parser.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <system_error>
#include <utility>

#include "protocol/dbc/src/diagnostic_sink.hpp"
#include "protocol/dbc/src/layout_check.hpp"
#include "protocol/dbc/src/statement_parser.hpp"
#include "protocol/dbc/src/statements.hpp"
#include "protocol/dbc/src/text_encoding.hpp"

#include "common/text_file.hpp"

namespace agw::protocol::dbc {

std::size_t ParseResult::count(Severity severity) const noexcept {
  return static_cast<std::size_t>(
      std::count_if(diagnostics.begin(), diagnostics.end(),
                    [severity](const Diagnostic& d) { return d.severity == severity; }));
}

ParseResult parse(std::string_view text, const ParseOptions& options) {
  if (text.size() > options.limits.max_input_bytes) {
    ParseResult result;
    result.diagnostics.push_back(
        {Severity::kError,
         options.file_name,
         {},
         fmt::format("input of {} bytes is larger than the limit of {} bytes", text.size(),
                     options.limits.max_input_bytes)});
    return result;
  }
  detail::DiagnosticSink sink(options);
  std::size_t bom = 0;
  if (text.starts_with("\xEF\xBB\xBF")) {
    bom = 3;
    sink.warning({1, 1}, "UTF-8 byte order mark at the start of the file (ignored)");
  }
  // Decide the encoding of the strings once for the whole file.
  const std::string_view body = text.substr(bom);
  const std::size_t invalid = detail::find_invalid_utf8(body);
  const bool cp1252 = invalid < body.size();
  if (cp1252) {
    const std::size_t line_start = body.rfind('\n', invalid == 0 ? 0 : invalid - 1);
    const auto line = static_cast<std::uint32_t>(
        1 + std::count(body.begin(), body.begin() + static_cast<std::ptrdiff_t>(invalid), '\n'));
    const std::size_t column =
        line_start == std::string_view::npos || invalid == 0 ? invalid + 1 : invalid - line_start;
    sink.note(SourceLocation{line, static_cast<std::uint32_t>(column + (line == 1 ? bom : 0))},
              fmt::format("byte 0x{:02X} is not valid UTF-8: strings of this file are read as "
                          "Windows-1252 and converted to UTF-8",
                          static_cast<unsigned char>(body[invalid])));
  }
  Database database;
  detail::Statements statements;
  detail::StatementParser(body, cp1252, sink, database, statements).parse_all();
  if (!sink.stopped()) {
    detail::resolve_statements(database, statements, sink);
    detail::check_layout(database, sink);
  }
  ParseResult result;
  const bool failed = sink.errors() > 0;
  result.diagnostics = sink.take();
  if (!failed) result.database = std::move(database);
  return result;
}

ParseResult parse_file(const std::filesystem::path& path, ParseOptions options) {
  if (options.file_name.empty() || options.file_name == "<input>") {
    options.file_name = path.string();
  }
  // The one whole-file read of the tree (common/text_file.hpp): "cannot open: <reason>",
  // "cannot read: <reason>", or the size limit, refused before the file is read.
  auto text = common::read_text_file(path, options.limits.max_input_bytes);
  if (!text) {
    ParseResult result;
    result.diagnostics.push_back(
        {Severity::kError, options.file_name, {}, std::move(text.error().message)});
    return result;
  }
  return parse(*text, options);
}

ParseResult parse_file(const std::filesystem::path& path, Mode mode) {
  ParseOptions options;
  options.mode = mode;
  options.file_name.clear();
  return parse_file(path, options);
}

}  // namespace agw::protocol::dbc
