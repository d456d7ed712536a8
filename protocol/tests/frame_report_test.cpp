// dbc-tool's decode output, white box: the allocation-free FrameFormatter writes, byte for byte,
// what the straightforward formatting writes (fmt strings and nlohmann-json objects, kept here
// as the oracle — it is what dbc-tool printed before), on the gateway's real capture and on
// every frame of the shared corpus, plus remote, error, unknown, short, long and undecodable
// frames; a line allocates nothing; and the line input / buffered output of stream_io.
#include "protocol/tools/frame_report.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/tests/counting_new.hpp"
#include "protocol/candump.hpp"
#include "protocol/codec.hpp"
#include "protocol/dbc/parser.hpp"
#include "protocol/tests/shared_corpus.hpp"
#include "protocol/tools/stream_io.hpp"

namespace agw::protocol::tools {
namespace {

namespace fs = std::filesystem;

// ---- the oracle: the formatting of a line with fmt and nlohmann-json ------------------------

std::string number(double v) {
  return fmt::format("{}", v);
}

int decimals(double v) {
  const std::string s = number(v);
  if (s.find_first_of("eEn") != std::string::npos) return -1;
  const auto dot = s.find('.');
  const int d = dot == std::string::npos ? 0 : static_cast<int>(s.size() - dot - 1);
  return d > 12 ? -1 : d;
}

std::string physical_text(const dbc::Signal& s, double v) {
  if (s.value_type != dbc::ValueType::kInteger || !std::isfinite(v)) return number(v);
  const int f = decimals(s.factor);
  const int o = decimals(s.offset);
  if (f < 0 || o < 0) return number(v);
  std::string t = fmt::format("{:.{}f}", v, std::max(f, o));
  if (t.front() == '-' && t.find_first_not_of("-0.") == std::string::npos) t.erase(0, 1);
  return t;
}

std::string prefix(const CandumpRecord& r) {
  std::string s;
  if (r.timestamp)
    s += fmt::format("({:010}.{:06}) ", r.timestamp->seconds, r.timestamp->microseconds);
  if (!r.interface.empty()) s += fmt::format("{} ", r.interface);
  return s + format_cansend(r.frame);
}

std::vector<std::string> notes(const MessageCodec& codec, const DecodedFrame& decoded,
                               std::size_t payload_size) {
  std::vector<std::string> n;
  for (const UnusedMuxValue& u : decoded.unused_mux_values) {
    if (codec.choice_text(u.switch_signal, static_cast<std::uint64_t>(u.value))) continue;
    n.push_back(fmt::format("{} = {} selects no signals",
                            display_name(codec.signal(u.switch_signal)), u.value));
  }
  if (!decoded.truncated.empty()) {
    std::string names;
    for (const SignalHandle h : decoded.truncated)
      names += (names.empty() ? "" : ", ") + std::string(display_name(codec.signal(h)));
    n.push_back(fmt::format("beyond the {}-byte payload: {}", payload_size, names));
  } else if (decoded.length_mismatch) {
    n.push_back(fmt::format("{} bytes, the DBC says {}", payload_size, codec.message().size));
  }
  return n;
}

std::string oracle_text(const CandumpRecord& record, const DatabaseCodec& db) {
  const CanFrame& frame = record.frame;
  std::string out = prefix(record) + " :: ";
  if (frame.error) return out + fmt::format("error frame (class 0x{:X})", frame.id);
  if (frame.remote) {
    if (const MessageCodec* c = db.find(frame.id, frame.extended))
      return out + fmt::format("{}: remote request", display_name(c->message()));
    return out + fmt::format("remote request for unknown id 0x{:X}", frame.id);
  }
  const auto found = db.for_frame(frame);
  if (!found) {
    if (const auto* b = db.find_broken(frame.id, frame.extended))
      return out + fmt::format("{}: cannot decode: {}", display_name(b->message),
                               to_string(b->error.code));
    return out +
           fmt::format("unknown frame id 0x{:X}{}", frame.id, frame.extended ? " (extended)" : "");
  }
  const MessageCodec& codec = **found;
  const std::string_view name = display_name(codec.message());
  const auto decoded = codec.decode(frame.payload(), {.allow_truncated = true});
  if (!decoded)
    return out + fmt::format("{}: cannot decode: {}", name, codec.describe(decoded.error()));
  out += fmt::format("{}(", name);
  bool first = true;
  for (const DecodedSignal& s : decoded->signals) {
    out += first ? "" : ", ";
    first = false;
    out += fmt::format("{}: ", display_name(*s.signal));
    if (s.choice)
      out += fmt::format("'{}'", *s.choice);
    else
      out += physical_text(*s.signal, s.physical) +
             (s.signal->unit.empty() ? "" : " " + s.signal->unit);
  }
  out += ")";
  for (const std::string& note : notes(codec, *decoded, frame.payload().size()))
    out += fmt::format(" [{}]", note);
  return out;
}

std::string oracle_json(const CandumpRecord& record, const DatabaseCodec& db) {
  using json = nlohmann::ordered_json;
  const CanFrame& frame = record.frame;
  json j;
  j["time"] = record.timestamp ? json(static_cast<double>(record.timestamp->seconds) +
                                      record.timestamp->microseconds * 1e-6)
                               : json(nullptr);
  j["interface"] = record.interface.empty() ? json(nullptr) : json(std::string(record.interface));
  j["id"] = frame.id;
  j["extended"] = frame.extended;
  if (frame.fd) j["fd"] = true;
  std::string hex;
  for (const std::uint8_t b : frame.payload())
    hex += fmt::format("{:02X}", b);
  j["data"] = hex;
  j["name"] = nullptr;
  if (frame.error) {
    j["error"] = "error frame";
    return j.dump();
  }
  if (frame.remote) {
    j["remote"] = true;
    if (const MessageCodec* c = db.find(frame.id, frame.extended))
      j["name"] = std::string(display_name(c->message()));
    else
      j["error"] = "remote request for unknown id";
    return j.dump();
  }
  const auto found = db.for_frame(frame);
  if (!found) {
    if (const auto* b = db.find_broken(frame.id, frame.extended)) {
      j["name"] = std::string(display_name(b->message));
      j["error"] = fmt::format("cannot decode: {}", to_string(b->error.code));
    } else {
      j["error"] = "unknown frame id";
    }
    return j.dump();
  }
  const MessageCodec& codec = **found;
  j["name"] = std::string(display_name(codec.message()));
  const auto decoded = codec.decode(frame.payload(), {.allow_truncated = true});
  if (!decoded) {
    j["error"] = fmt::format("cannot decode: {}", codec.describe(decoded.error()));
    return j.dump();
  }
  json signals = json::object();
  json choices = json::object();
  json non_finite = json::object();
  for (const DecodedSignal& s : decoded->signals) {
    const std::string n(display_name(*s.signal));
    if (std::isfinite(s.physical)) {
      signals[n] = s.physical;
    } else {
      signals[n] = nullptr;
      non_finite[n] = std::isnan(s.physical) ? "nan" : (s.physical < 0 ? "-inf" : "inf");
    }
    if (s.choice) choices[n] = *s.choice;
  }
  j["signals"] = std::move(signals);
  if (!choices.empty()) j["choices"] = std::move(choices);
  if (!non_finite.empty()) j["non_finite"] = std::move(non_finite);
  const auto n = notes(codec, *decoded, frame.payload().size());
  if (!n.empty()) j["notes"] = n;
  return j.dump();
}

// ---- inputs ------------------------------------------------------------------------------------

dbc::Database parse(const fs::path& file, dbc::Mode mode) {
  auto r = dbc::parse_file(file, mode);
  EXPECT_TRUE(r.ok()) << file;
  return r.ok() ? std::move(*r.database) : dbc::Database{};
}

/// Records owning their interface text (CandumpRecord::interface is a view).
struct Log {
  std::vector<std::string> lines;
  std::vector<CandumpRecord> records;
  void add(std::string line) { lines.push_back(std::move(line)); }
  void parse_all() {
    records.clear();
    for (const std::string& l : lines) {
      const auto p = parse_candump_line(l);
      ASSERT_TRUE(p.has_value()) << l;
      if (p->kind == CandumpLineKind::kFrame) records.push_back(p->record);
    }
  }
};

/// Frames of every message of `db`: random payloads of the DBC length, shorter, longer, remote,
/// FD, without timestamp or interface, with choice values and NaN floats.
Log frames_of(const DatabaseCodec& db, std::mt19937& rng, int per_message) {
  Log log;
  auto hex = [&](std::size_t n) {
    std::string s;
    for (std::size_t i = 0; i < n; ++i)
      s += fmt::format("{:02X}", rng() % 4 == 0 ? 0xFF : rng() % 256);
    return s;
  };
  auto id = [](const dbc::Message& m) {
    return m.extended ? fmt::format("{:08X}", m.id) : fmt::format("{:03X}", m.id);
  };
  for (const MessageCodec& c : db.messages()) {
    const dbc::Message& m = c.message();
    const bool fd = m.size > 8;
    if (fd && !is_valid_fd_length(m.size)) continue;  // not writable in candump format
    for (int k = 0; k < per_message; ++k) {
      std::size_t len = m.size;
      if (k % 5 == 1) len = rng() % (m.size + 1);
      if (k % 7 == 2 && !fd && m.size < 8) len = m.size + 1;
      const std::string ts = fmt::format("({}.{:06}) ", 1700000000 + k, rng() % 1000000);
      const std::string sep = fd ? "##" + std::to_string(rng() % 4) : "#";
      if (fd && !is_valid_fd_length(len)) len = m.size;
      switch (k % 4) {
        case 0:
          log.add(ts + "vcan0 " + id(m) + sep + hex(len));
          break;
        case 1:
          log.add(id(m) + sep + hex(len));
          break;
        case 2:
          log.add(ts + "can\"\\1 " + id(m) + sep + hex(len));  // characters JSON escapes
          break;
        default:
          log.add(ts + "vcan0 " + id(m) + (fd ? sep + hex(len) : "#R"));
      }
    }
  }
  log.add("(1700000000.000001) vcan0 20000004#0000000000000000");  // error frame
  log.add("(1700000000.000002) vcan0 7FE#R3");                     // remote, unknown id
  log.add("1FFFFFFE#0102");                                        // unknown extended
  return log;
}

void expect_same_as_oracle(const DatabaseCodec& db, Log& log, const std::string& what) {
  log.parse_all();
  FrameFormatter formatter(db);
  std::string text;
  std::string json;
  for (std::size_t i = 0; i < log.records.size(); ++i) {
    const CandumpRecord& r = log.records[i];
    text.clear();
    formatter.append_text(text, r);
    ASSERT_EQ(text, oracle_text(r, db)) << what << " record " << i;
    json.clear();
    formatter.append_json(json, r);
    ASSERT_EQ(json, oracle_json(r, db)) << what << " record " << i;
  }
}

const fs::path kSource = AGW_SOURCE_DIR;
const fs::path kCorpus = fs::path(AGW_SHARED_DIR) / "dbc-corpus";

TEST(FrameFormatter, WritesWhatTheOracleWritesOnTheGatewaysCapture) {
  const dbc::Database db = parse(kSource / "dbc/angle_gateway.dbc", dbc::Mode::kStrict);
  const DatabaseCodec codec = DatabaseCodec::build(db);
  Log log;
  std::ifstream in(kSource / "protocol/tests/data/angle_gateway_candump.log");
  for (std::string l; std::getline(in, l);)
    log.add(l);
  ASSERT_GE(log.lines.size(), 17u);
  expect_same_as_oracle(codec, log, "capture");
  std::mt19937 rng(1);
  Log random = frames_of(codec, rng, 200);
  expect_same_as_oracle(codec, random, "random");
}

TEST(FrameFormatter, WritesWhatTheOracleWritesOnTheCorpus) {
  AGW_SKIP_WITHOUT_SHARED_DIR();
  std::mt19937 rng(2);
  int files = 0;
  for (const auto& entry : fs::directory_iterator(kCorpus / "cantools")) {
    if (entry.path().extension() != ".dbc") continue;
    auto r = dbc::parse_file(entry.path(), dbc::Mode::kTolerant);
    if (!r.ok()) continue;
    const DatabaseCodec codec = DatabaseCodec::build(*r.database);
    Log log = frames_of(codec, rng, 12);
    expect_same_as_oracle(codec, log, entry.path().filename().string());
    ++files;
  }
  EXPECT_GE(files, 80);
}

TEST(FrameFormatter, DuplicateNamesBrokenMessagesAndOddValues) {
  // Two signals with one name (tolerant mode keeps both): JSON keeps one key, as before.
  // A message the codec cannot build, float signals (NaN, inf), factors without a plain
  // decimal form, a negative value that rounds to zero, long names.
  const std::string text =
      "BO_ 256 Twins: 8 X\n"
      " SG_ A : 0|8@1+ (0.5,0) [0|0] \"u\" X\n"
      " SG_ A : 8|8@1- (1,0) [0|0] \"\" X\n"
      " SG_ F : 32|32@1- (1,0) [0|0] \"\" X\n"
      "BO_ 257 Broken: 8 X\n"
      " SG_ S m1 : 0|8@1+ (1,0) [0|0] \"\" X\n"
      "BO_ 258 Odd: 8 X\n"
      " SG_ Tiny : 0|16@1- (1e-7,0) [0|0] \"\" X\n"
      " SG_ Neg : 16|8@1- (0.001,0) [0|0] \"\" X\n"
      " SG_ Third : 24|8@1+ (0.333333333333333,1) [0|0] \"\" X\n"
      "BA_DEF_ SG_ \"SystemSignalLongSymbol\" STRING ;\n"
      "BA_ \"SystemSignalLongSymbol\" SG_ 258 Third \"A \\\"quoted\\\" long name\";\n"
      "SIG_VALTYPE_ 256 F : 1;\n";
  const auto r = dbc::parse(text, {dbc::Mode::kTolerant, "t.dbc", {}});
  ASSERT_TRUE(r.ok());
  const DatabaseCodec codec = DatabaseCodec::build(*r.database);
  ASSERT_EQ(codec.broken().size(), 1u);
  Log log;
  for (const char* data : {"0102030400007FC0", "FF800000000080FF", "000000000000807F",
                           "000000000000C07F", "0000FF0000000000", "FFFFFF0000000000"}) {
    log.add(std::string("100#") + data);
    log.add(std::string("101#") + data);
    log.add(std::string("102#") + data);
  }
  expect_same_as_oracle(codec, log, "odd");
}

TEST(FrameFormatter, ALineAllocatesNothing) {
  const dbc::Database db = parse(kSource / "dbc/angle_gateway.dbc", dbc::Mode::kStrict);
  const DatabaseCodec codec = DatabaseCodec::build(db);
  std::mt19937 rng(3);
  Log log = frames_of(codec, rng, 300);
  log.parse_all();
  FrameFormatter formatter(codec);
  std::string out;
  // Warm-up: the buffer grows to the longest line once.
  for (const CandumpRecord& r : log.records) {
    out.clear();
    formatter.append_text(out, r);
    out.clear();
    formatter.append_json(out, r);
  }
  const std::uint64_t before = agw::test::new_calls();
  std::size_t bytes = 0;
  for (int round = 0; round < 3; ++round) {
    for (const CandumpRecord& r : log.records) {
      out.clear();
      formatter.append_text(out, r);
      bytes += out.size();
      out.clear();
      formatter.append_json(out, r);
      bytes += out.size();
    }
  }
  EXPECT_EQ(agw::test::new_calls() - before, 0u);
  EXPECT_GT(bytes, 100000u);
}

// ---- stream_io -------------------------------------------------------------------------------

TEST(LineInput, LinesOfAnyShapeFromAPipe) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  const std::string overlong(300, 'x');
  std::thread writer([&] {
    const std::string parts[] = {"first\n", "sec", "ond\r\n\n", overlong + "\n", "after\nlast"};
    for (const std::string& s : parts) {
      EXPECT_EQ(::write(p[1], s.data(), s.size()), static_cast<ssize_t>(s.size()));
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ::close(p[1]);
  });
  LineInput in(p[0], nullptr, 16, 100);
  std::vector<std::string> lines;
  while (const auto l = in.next())
    lines.emplace_back(*l);
  writer.join();
  ::close(p[0]);
  EXPECT_EQ(in.error(), 0);
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0], "first");
  EXPECT_EQ(lines[1], "second\r");  // the candump reader drops the CR
  EXPECT_EQ(lines[2], "");
  EXPECT_EQ(lines[3], std::string(101, 'x'));  // cut to max_line + 1: "too long" to a reader
  EXPECT_EQ(lines[4], "after");
  EXPECT_EQ(lines[5], "last");  // no line break at the end
}

TEST(LineInput, FlushesTheOutputBeforeItWaits) {
  // The pipe case of dbc-tool decode: a line in, its output out, before the next line exists.
  int in_pipe[2];
  int out_pipe[2];
  ASSERT_EQ(::pipe(in_pipe), 0);
  ASSERT_EQ(::pipe(out_pipe), 0);
  BufferedOutput out(out_pipe[1]);
  LineInput in(in_pipe[0], &out);
  ASSERT_EQ(::fcntl(out_pipe[0], F_SETFL, O_NONBLOCK), 0);
  auto written = [&] {
    char buf[256];
    const ssize_t n = ::read(out_pipe[0], buf, sizeof buf);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
  };
  for (int i = 0; i < 3; ++i) {
    const std::string line = "line " + std::to_string(i) + "\n";
    ASSERT_EQ(::write(in_pipe[1], line.data(), line.size()), static_cast<ssize_t>(line.size()));
    const auto l = in.next();  // reads (the output of the line before went out first)
    ASSERT_TRUE(l.has_value());
    EXPECT_EQ(written(), i == 0 ? "" : "out line " + std::to_string(i - 1) + "\n");
    out.buffer() += "out ";
    out.buffer() += *l;
    out.buffer() += '\n';
    out.commit();  // far below the capacity: stays buffered until the next read
    EXPECT_EQ(written(), "");
  }
  ::close(in_pipe[1]);
  EXPECT_FALSE(in.next().has_value());  // waits for input: flushes first
  EXPECT_EQ(written(), "out line 2\n");
  ::close(in_pipe[0]);
  ::close(out_pipe[0]);
  ::close(out_pipe[1]);
}

TEST(BufferedOutput, WritesWhenFullAndReportsWriteErrors) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  {
    BufferedOutput out(p[1], 10);
    out.buffer() += "0123456789abc";
    out.commit();  // over the capacity: written
    char buf[32];
    ASSERT_EQ(::read(p[0], buf, sizeof buf), 13);
    out.buffer() += "tail";
  }  // the destructor flushes
  char buf[32];
  ASSERT_EQ(::read(p[0], buf, sizeof buf), 4);
  ::close(p[0]);
  ::close(p[1]);
  BufferedOutput closed(p[1]);  // a closed descriptor: EBADF
  closed.buffer() += "x";
  EXPECT_FALSE(closed.flush());
  EXPECT_TRUE(closed.failed());
  EXPECT_EQ(closed.error(), EBADF);
}

}  // namespace
}  // namespace agw::protocol::tools
