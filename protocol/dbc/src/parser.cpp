// DBC parser (first compiling version: the real one follows).
#include "protocol/dbc/parser.hpp"

#include <fstream>
#include <sstream>
#include <system_error>

namespace agw::protocol::dbc {

std::size_t ParseResult::count(Severity severity) const noexcept {
  std::size_t n = 0;
  for (const Diagnostic& d : diagnostics)
    n += d.severity == severity ? 1 : 0;
  return n;
}

ParseResult parse(std::string_view /*text*/, const ParseOptions& options) {
  ParseResult result;
  result.diagnostics.push_back({Severity::kError, options.file_name, {}, "parser not implemented"});
  return result;
}

ParseResult parse_file(const std::filesystem::path& path, ParseOptions options) {
  if (options.file_name.empty() || options.file_name == "<input>")
    options.file_name = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    ParseResult result;
    result.diagnostics.push_back({Severity::kError, options.file_name, {}, "cannot open file"});
    return result;
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return parse(buffer.str(), options);
}

ParseResult parse_file(const std::filesystem::path& path, Mode mode) {
  ParseOptions options;
  options.mode = mode;
  return parse_file(path, options);
}

}  // namespace agw::protocol::dbc
