// dbc-tool — decode candump logs, encode frames for cansend, dump message layouts and check DBC
// files (protocol/DESIGN.md, "Using `dbc-tool`"). Exit status: 0 ok; decode 1 = some lines were
// malformed, encode 1 = the values cannot be encoded, check 1 = warnings in strict mode; 2 = the
// DBC (or the log) cannot be read, a DBC error, or a usage error.
#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "protocol/candump.hpp"
#include "protocol/codec.hpp"
#include "protocol/dbc/parser.hpp"
#include "protocol/tools/frame_report.hpp"
#include "protocol/tools/src/e2e_report.hpp"
#include "protocol/tools/stream_io.hpp"

namespace agw::protocol::tools {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitSoft = 1;
constexpr int kExitError = 2;

dbc::Mode mode_of(bool strict) {
  return strict ? dbc::Mode::kStrict : dbc::Mode::kTolerant;
}

// Parses the DBC; errors go to stderr. Warnings are only counted (dbc-tool check shows them).
std::optional<dbc::Database> load(const std::string& path, bool strict) {
  dbc::ParseResult result = dbc::parse_file(path, mode_of(strict));
  for (const dbc::Diagnostic& d : result.diagnostics)
    if (d.severity == dbc::Severity::kError) fmt::print(stderr, "{}\n", dbc::format(d));
  if (!result.ok()) return std::nullopt;
  if (const std::size_t w = result.count(dbc::Severity::kWarning); w > 0)
    fmt::print(stderr, "dbc-tool: {} warning{} in {} (dbc-tool check {} shows them)\n", w,
               w == 1 ? "" : "s", path, path);
  return std::move(*result.database);
}

int run_decode(const std::string& dbc_path, const std::string& log_path, bool json, bool strict,
               bool check_e2e) {
  const auto db = load(dbc_path, strict);
  if (!db) return kExitError;
  const DatabaseCodec codec = DatabaseCodec::build(*db);
  std::optional<E2EReport> e2e;
  if (check_e2e) {
    e2e = E2EReport::build(*db, codec);
    for (const std::string& p : e2e->problems())
      fmt::print(stderr, "{}: warning: {} (its frames are not E2E checked)\n", dbc_path, p);
  }

  const bool from_stdin = log_path.empty() || log_path == "-";
  const std::string log_name = from_stdin ? "<stdin>" : log_path;
  const int fd = from_stdin ? STDIN_FILENO : ::open(log_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    fmt::print(stderr, "{}: error: cannot open the log file: {}\n", log_path, std::strerror(errno));
    return kExitError;
  }
  // Output in blocks, flushed whenever the input has to be waited for: a file decodes at full
  // speed, `candump -L can0 | dbc-tool decode …` stays line by line.
  BufferedOutput out(STDOUT_FILENO);
  LineInput in(fd, &out);
  FrameFormatter formatter(codec);
  auto to_stderr = [&](const std::string& text) {
    out.flush();  // keeps stdout and stderr in order on a terminal
    std::fwrite(text.data(), 1, text.size(), stderr);
  };
  std::size_t line_number = 0;
  std::size_t malformed = 0;
  while (const auto line = in.next()) {
    ++line_number;
    const auto parsed = parse_candump_line(*line);
    if (!parsed) {
      ++malformed;
      to_stderr(fmt::format("{}:{}:{}: error: {}: expected {}\n", log_name, line_number,
                            parsed.error().column, to_string(parsed.error().code),
                            parsed.error().expected));
      continue;
    }
    switch (parsed->kind) {
      case CandumpLineKind::kBlank:
      case CandumpLineKind::kErrorDetails:  // explains the error frame printed before it
        continue;
      case CandumpLineKind::kDropCount:
        to_stderr(fmt::format("{}:{}: note: {}\n", log_name, line_number, *line));
        continue;
      case CandumpLineKind::kFrame:
        break;
    }
    std::string& buffer = out.buffer();
    if (json) {
      formatter.append_json(buffer, parsed->record);
      if (e2e) e2e->annotate_json(parsed->record, buffer);
    } else {
      formatter.append_text(buffer, parsed->record);
      if (e2e) e2e->annotate(parsed->record, buffer);
    }
    buffer += '\n';
    out.commit();
    if (out.failed()) break;  // e.g. the reader of a pipe went away
  }
  out.flush();
  if (!from_stdin) ::close(fd);
  if (in.error() != 0) {
    fmt::print(stderr, "{}: error: cannot read the log: {}\n", log_name, std::strerror(in.error()));
    return kExitError;
  }
  if (out.failed() && out.error() != EPIPE) {
    fmt::print(stderr, "dbc-tool: error: cannot write the output: {}\n",
               std::strerror(out.error()));
    return kExitError;
  }
  if (e2e)
    for (const std::string& line : e2e->summary())
      fmt::print(stderr, "dbc-tool: E2E {}\n", line);
  return malformed ? kExitSoft : kExitOk;
}

std::optional<std::uint32_t> parse_id(std::string_view text) {
  int base = 10;
  if (text.starts_with("0x") || text.starts_with("0X")) {
    text.remove_prefix(2);
    base = 16;
  }
  std::uint32_t v = 0;
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v, base);
  if (ec != std::errc{} || p != text.data() + text.size() || text.empty()) return std::nullopt;
  return v;
}

const MessageCodec* find_message(const DatabaseCodec& codec, const std::string& name) {
  if (const MessageCodec* m = codec.find(name)) return m;
  if (const auto id = parse_id(name)) {
    if (const MessageCodec* m =
            codec.find(*id & kExtendedIdMask, (*id & 0x80000000u) || *id > kStandardIdMask))
      return m;
    if (const MessageCodec* m = codec.find(*id, true)) return m;
  }
  return nullptr;
}

int run_encode(const std::string& dbc_path, const std::string& message_name,
               const std::vector<std::string>& assignments, bool clamp, bool defaults, bool strict,
               std::optional<int> e2e_counter) {
  const auto db = load(dbc_path, strict);
  if (!db) return kExitError;
  const DatabaseCodec codec = DatabaseCodec::build(*db);
  const MessageCodec* m = find_message(codec, message_name);
  if (!m) {
    fmt::print(stderr, "dbc-tool: no message '{}' in {}\n", message_name, dbc_path);
    return kExitError;
  }
  std::vector<SignalValue> values;
  for (const std::string& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) {
      fmt::print(stderr, "dbc-tool: '{}': expected SIGNAL=VALUE\n", a);
      return kExitError;
    }
    const std::string name = a.substr(0, eq);
    const std::string text = a.substr(eq + 1);
    const auto h = m->find_signal(name);
    if (!h) {
      std::string known;
      for (const dbc::Signal& s : m->message().signals)
        known += (known.empty() ? "" : ", ") + std::string(display_name(s));
      fmt::print(stderr, "dbc-tool: no signal '{}' in {} (signals: {})\n", name,
                 display_name(m->message()), known);
      return kExitSoft;
    }
    double physical = 0.0;
    if (const auto raw = m->find_choice(*h, text)) {
      physical = m->to_physical(*h, *raw);  // choice names are raw values
    } else {
      const char* b = text.data();
      const char* e = b + text.size();
      std::uint64_t hex = 0;
      if (text.starts_with("0x") || text.starts_with("0X")) {
        const auto [p, ec] = std::from_chars(b + 2, e, hex, 16);
        if (ec != std::errc{} || p != e)
          physical = std::nan("");
        else
          physical = static_cast<double>(hex);
      } else {
        const auto [p, ec] = std::from_chars(b, e, physical);
        if (ec != std::errc{} || p != e || text.empty()) physical = std::nan("");
      }
      if (std::isnan(physical) && text != "nan" && text != "NaN") {
        std::string names;
        for (const dbc::ValueDescription& c : m->signal(*h).choices)
          names += (names.empty() ? "" : ", ") + c.text;
        fmt::print(stderr, "dbc-tool: {}: '{}' is neither a number nor a choice{}{}\n", name, text,
                   names.empty() ? "" : " (choices: ", names.empty() ? "" : names + ")");
        return kExitSoft;
      }
    }
    values.push_back({*h, physical});
  }
  std::optional<E2EEncoding> e2e;
  if (e2e_counter) {  // the protection writes the E2E signals: encode them as 0 first
    auto prepared = e2e_encoding(*db, *m, values);
    if (!prepared) {
      fmt::print(stderr, "dbc-tool: {}\n", prepared.error());
      return kExitError;
    }
    for (const SignalHandle h : prepared->written)
      values.push_back({h, 0.0});
    e2e = std::move(*prepared);
  }
  std::vector<std::uint8_t> payload(m->message().size);
  const EncodeOptions options{.range = clamp ? RangePolicy::kClamp : RangePolicy::kStrict,
                              .use_start_values = defaults};
  const auto report = m->encode(values, payload, options);
  if (!report) {
    fmt::print(stderr, "dbc-tool: {}: {}\n", display_name(m->message()),
               m->describe(report.error()));
    if (report.error().code == CodecErrc::kMissingSignal)
      fmt::print(stderr, "dbc-tool: give every signal of the frame, or --defaults\n");
    if (report.error().code == CodecErrc::kOutOfRange)
      fmt::print(stderr, "dbc-tool: --clamp writes the nearest limit instead\n");
    return kExitSoft;
  }
  for (const SignalHandle h : report->clamped)
    fmt::print(stderr, "dbc-tool: note: {} clamped to {}\n", display_name(m->signal(h)),
               m->decode_physical(h, payload).value_or(0.0));
  for (const SignalHandle h : report->defaulted)
    fmt::print(stderr, "dbc-tool: note: {} = {} (start value)\n", display_name(m->signal(h)),
               m->decode_physical(h, payload).value_or(0.0));
  if (e2e) {
    if (const auto done =
            e2e_p11_protect(e2e->config, static_cast<std::uint8_t>(*e2e_counter), payload);
        !done) {
      fmt::print(stderr, "dbc-tool: {}: E2E P11: {}\n", display_name(m->message()),
                 to_string(done.error()));
      return kExitError;
    }
  }
  CanFrame frame;
  frame.id = m->message().id;
  frame.extended = m->message().extended;
  frame.fd = is_fd_message(m->message(), *db);
  frame.len = static_cast<std::uint8_t>(payload.size());
  std::copy(payload.begin(), payload.end(), frame.data.begin());
  fmt::print("{}\n", format_cansend(frame));
  return kExitOk;
}

int run_dump(const std::string& dbc_path, const std::string& message_name, bool strict) {
  const auto db = load(dbc_path, strict);
  if (!db) return kExitError;
  const DatabaseCodec codec = DatabaseCodec::build(*db);
  if (!message_name.empty()) {
    const MessageCodec* m = find_message(codec, message_name);
    if (!m) {
      fmt::print(stderr, "dbc-tool: no message '{}' in {}\n", message_name, dbc_path);
      return kExitError;
    }
    fmt::print("{}", dump_message(*m, *db));
    return kExitOk;
  }
  bool first = true;
  for (const MessageCodec& m : codec.messages()) {
    fmt::print("{}{}", first ? "" : "\n" + std::string(72, '-') + "\n\n", dump_message(m, *db));
    first = false;
  }
  for (const auto& b : codec.broken())
    fmt::print("\n{}: cannot be decoded: {}\n", display_name(b.message), to_string(b.error.code));
  return kExitOk;
}

int run_check(const std::string& dbc_path, bool strict) {
  const dbc::ParseResult result = dbc::parse_file(dbc_path, mode_of(strict));
  std::size_t errors = result.count(dbc::Severity::kError);
  const std::size_t warnings = result.count(dbc::Severity::kWarning);
  for (const dbc::Diagnostic& d : result.diagnostics)
    fmt::print("{}\n", dbc::format(d));
  if (result.ok()) {
    // Layouts the parser accepts but the codec cannot decode (e.g. a switch that is missing).
    const DatabaseCodec codec = DatabaseCodec::build(*result.database);
    for (const auto& b : codec.broken()) {
      ++errors;
      std::string what(to_string(b.error.code));
      dbc::SourceLocation where = b.message.location;
      if (b.error.signal < b.message.signals.size()) {
        what = fmt::format("signal '{}': {}", b.message.signals[b.error.signal].name, what);
        where = b.message.signals[b.error.signal].location;
      }
      fmt::print("{}:{}:{}: error: message '{}': {}\n", dbc_path, where.line, where.column,
                 b.message.name, what);
    }
  }
  fmt::print(stderr, "{}: {} error{}, {} warning{} ({} mode)\n", dbc_path, errors,
             errors == 1 ? "" : "s", warnings, warnings == 1 ? "" : "s",
             strict ? "strict" : "tolerant");
  if (errors) return kExitError;
  if (strict && warnings) return kExitSoft;
  return kExitOk;
}

}  // namespace
}  // namespace agw::protocol::tools

int main(int argc, char** argv) {
  using namespace agw::protocol;
  using namespace agw::protocol::tools;
  std::ios::sync_with_stdio(false);
  CLI::App app{"dbc-tool — decode candump logs, encode frames, dump and check DBC files"};
  app.require_subcommand(1);

  std::string dbc_path;
  std::string log_path;
  std::string message;
  std::vector<std::string> assignments;
  bool json = false;
  bool strict = false;
  bool clamp = false;
  bool defaults = false;
  bool check_e2e = false;
  std::optional<int> e2e_counter;

  auto* decode = app.add_subcommand(
      "decode",
      "Decode candump lines (-L/-l log or screen format) from LOG or stdin, one line "
      "per frame; streams (use in `candump -L can0 | dbc-tool decode DBC`)");
  decode->add_option("DBC", dbc_path, "DBC file")->required();
  decode->add_option("LOG", log_path, "candump log file (default: stdin, also '-')");
  decode->add_flag("--json", json, "one JSON object per frame and line");
  decode->add_flag("--strict", strict, "parse the DBC in strict mode (default: tolerant)");
  decode->add_flag("--e2e", check_e2e,
                   "check every frame of an E2E-protected message (AUTOSAR E2E Profile 11, one "
                   "receiver per message and interface) and print its check state; counts on "
                   "stderr at the end");

  auto* encode = app.add_subcommand(
      "encode",
      "Encode one frame and print it as ID#DATA for cansend; values are physical "
      "numbers or choice names; every signal of the frame is required unless --defaults");
  encode->add_option("DBC", dbc_path, "DBC file")->required();
  encode->add_option("MESSAGE", message, "message name or id (decimal or 0x…)")->required();
  encode->add_option("SIGNAL=VALUE", assignments, "signal values");
  encode->add_flag("--clamp", clamp,
                   "clamp out-of-range values (noted on stderr) instead of failing");
  encode->add_flag("--defaults", defaults,
                   "missing signals take their GenSigStartValue (raw), or 0 without one");
  encode->add_flag("--strict", strict, "parse the DBC in strict mode (default: tolerant)");
  encode
      ->add_option("--e2e", e2e_counter,
                   "protect the frame with AUTOSAR E2E Profile 11 and this counter (0..14): "
                   "fills Crc and AliveCounter (leave them out)")
      ->check(CLI::Range(0, 14));

  auto* dump = app.add_subcommand("dump", "Print the bit layout of every message, or of MESSAGE");
  dump->add_option("DBC", dbc_path, "DBC file")->required();
  dump->add_option("MESSAGE", message, "message name or id");
  dump->add_flag("--strict", strict, "parse the DBC in strict mode (default: tolerant)");

  auto* check = app.add_subcommand(
      "check",
      "Print diagnostics as file:line:col; exit 0 clean, 1 warnings in strict mode, 2 errors");
  check->add_option("DBC", dbc_path, "DBC file")->required();
  check->add_flag("--strict", strict, "strict mode: spec and layout checks, quirks are errors");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (decode->parsed()) return run_decode(dbc_path, log_path, json, strict, check_e2e);
  if (encode->parsed())
    return run_encode(dbc_path, message, assignments, clamp, defaults, strict, e2e_counter);
  if (dump->parsed()) return run_dump(dbc_path, message, strict);
  return run_check(dbc_path, strict);
}
