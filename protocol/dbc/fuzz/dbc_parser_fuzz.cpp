// libFuzzer target for the DBC parser (built with -DAGW_BUILD_FUZZERS=ON and clang++).
// Besides "no crash, no sanitizer report, no hang", it checks the parser's contracts:
//  * a result has a database exactly when it has no error;
//  * every diagnostic names the file;
//  * strict success round-trips: parse(write(db)) succeeds and gives the same model;
//  * tolerant success writes a file that parses again in tolerant mode.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "protocol/dbc/parser.hpp"
#include "protocol/dbc/writer.hpp"

namespace {

using agw::protocol::dbc::Mode;
using agw::protocol::dbc::ParseOptions;
using agw::protocol::dbc::ParseResult;
using agw::protocol::dbc::Severity;

[[noreturn]] void fail(const char* what, const ParseResult& result) {
  std::fprintf(stderr, "contract violated: %s\n", what);
  for (const auto& d : result.diagnostics) {
    std::fprintf(stderr, "  %s\n", agw::protocol::dbc::format(d).c_str());
  }
  std::abort();
}

void check(const ParseResult& result) {
  if (result.ok() != (result.count(Severity::kError) == 0)) fail("ok() != no errors", result);
  for (const auto& d : result.diagnostics) {
    if (d.file != "fuzz.dbc") fail("diagnostic without the file name", result);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (const Mode mode : {Mode::kStrict, Mode::kTolerant}) {
    const ParseOptions options{mode, "fuzz.dbc", {std::size_t{1} << 20, 64}};
    const ParseResult result = agw::protocol::dbc::parse(text, options);
    check(result);
    if (!result.ok()) continue;
    const std::string written = agw::protocol::dbc::write(*result.database);
    const ParseResult again = agw::protocol::dbc::parse(written, options);
    check(again);
    if (!again.ok()) fail("the written file does not parse again", again);
    if (mode == Mode::kStrict && !same_content(*result.database, *again.database)) {
      std::fprintf(stderr, "%s\n", written.c_str());
      fail("strict parse -> write -> parse changed the model", again);
    }
  }
  return 0;
}
