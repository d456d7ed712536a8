// dbc-tool as a user runs it — the binary, on the corpus and on
// dbc/angle_gateway.dbc: decode of a real `candump -L` capture (data/capture_candump.sh) and of
// candump's screen formats, encode → decode round trips, dump, check exit codes, streaming.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "protocol/codec.hpp"
#include "protocol/dbc/parser.hpp"
#include "protocol/tests/p11_reference.hpp"
#include "protocol/tests/shared_corpus.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kTool = DBC_TOOL_PATH;
const fs::path kSource = AGW_SOURCE_DIR;
const fs::path kData = kSource / "protocol/tests/data";
const fs::path kGatewayDbc = kSource / "dbc/angle_gateway.dbc";
const fs::path kCorpus = fs::path(AGW_SHARED_DIR) / "dbc-corpus";

struct ToolRun {
  int status = -1;
  std::string out;
  std::string err;
  [[nodiscard]] std::vector<std::string> lines() const {
    std::vector<std::string> v;
    std::istringstream s(out);
    for (std::string l; std::getline(s, l);)
      v.push_back(l);
    return v;
  }
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (const char c : s)
    q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs dbc-tool with the arguments, feeding `input` on stdin.
ToolRun run(const std::vector<std::string>& args, const std::string& input = "") {
  const fs::path dir = fs::temp_directory_path() / ("dbc_tool_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  { std::ofstream(dir / "in", std::ios::binary) << input; }
  std::string cmd = quote(kTool);
  for (const std::string& a : args)
    cmd += " " + quote(a);
  cmd += " <" + quote((dir / "in").string()) + " >" + quote((dir / "out").string()) + " 2>" +
         quote((dir / "err").string());
  ToolRun r;
  const int rc = std::system(cmd.c_str());
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = slurp(dir / "out");
  r.err = slurp(dir / "err");
  fs::remove_all(dir);
  return r;
}

std::string fmt_id(std::uint32_t id, bool extended) {
  char buf[16];
  std::snprintf(buf, sizeof buf, extended ? "%08X" : "%03X", id);
  return buf;
}

json parse_json_line(const std::string& line) {
  json j = json::parse(line, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << "not JSON: " << line;
  return j;
}

TEST(DbcTool, BinaryExists) {
  ASSERT_TRUE(fs::exists(kTool)) << kTool;
}

TEST(DbcTool, DecodesARealCandumpLog) {
  const ToolRun r =
      run({"decode", kGatewayDbc.string(), (kData / "angle_gateway_candump.log").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto lines = r.lines();
  ASSERT_EQ(lines.size(), 17u) << r.out;
  // Values as data/capture_candump.sh asked dbc-tool encode for them, seen on vcan0 by candump.
  EXPECT_EQ(lines[1],
            "(1797075446.391480) vcan0 190#5AB13930FDFFD2FF :: AngleData(Crc: 90, AliveCounter: 1, "
            "Status: 'DEGRADED', SecurityDisabled: 'DISABLED', Angle: 123.45 deg, Turns: -3 turn, "
            "Velocity: -90.5 deg/s)");
  EXPECT_NE(lines[2].find("Status: 'FAULT', SecurityDisabled: 'SECURED', Angle: 'SNA', Turns: "
                          "8191 turn, Velocity: 65535.0 deg/s)"),
            std::string::npos)
      << lines[2];
  EXPECT_NE(lines[3].find("Diagnostics(Crc: 1, AliveCounter: 2, RadiusOutOfRange: 1"),
            std::string::npos);
  EXPECT_NE(lines[3].find("CanErrorState: 'ERROR_PASSIVE', Radius: 99.8 %, OffsetDriftSin: -12.3 "
                          "mV, OffsetDriftCos: 4.5 mV)"),
            std::string::npos)
      << lines[3];
  EXPECT_NE(lines[4].find(":: CalCommand(Command: 'START_CALIBRATION', Method: "
                          "'HARMONIC_CONSTANT_SPEED', Revolutions: 5 rev, HarmonicOrders: 0)"),
            std::string::npos)
      << lines[4];
  EXPECT_NE(lines[6].find("CalCommand(Command: 'SEND_KEY', Key: 3735928559)"), std::string::npos);
  EXPECT_NE(lines[7].find("CalCommand(Command: 'ABORT')"), std::string::npos) << lines[7];
  EXPECT_NE(lines[9].find("ParameterIndex: 'BETA_DEG', ParameterValue: -0.75)"), std::string::npos)
      << lines[9];
  // What cannot be decoded is said, not dropped.
  EXPECT_NE(lines[11].find(":: CalCommand(Command: 99) [Command = 99 selects no signals] "
                           "[1 bytes, the DBC says 8]"),
            std::string::npos)
      << lines[11];
  EXPECT_NE(lines[12].find("123#DEADBEEF :: unknown frame id 0x123"), std::string::npos);
  EXPECT_NE(lines[13].find("6F0#R :: CalCommand: remote request"), std::string::npos);
  EXPECT_NE(lines[15].find("12345678#0102030405 :: unknown frame id 0x12345678 (extended)"),
            std::string::npos);
  EXPECT_NE(lines[16].find("[12 bytes, the DBC says 8]"), std::string::npos) << lines[16];
}

json decode_json(const fs::path& log) {
  const ToolRun r = run({"decode", "--json", kGatewayDbc.string(), log.string()});
  EXPECT_EQ(r.status, 0) << log << ": " << r.err;
  json all = json::array();
  for (const std::string& l : r.lines())
    all.push_back(parse_json_line(l));
  return all;
}

TEST(DbcTool, JsonDecodeOfTheRealLog) {
  const json all = decode_json(kData / "angle_gateway_candump.log");
  ASSERT_EQ(all.size(), 17u);
  const json& a = all[1];
  EXPECT_EQ(a["name"], "AngleData");
  EXPECT_EQ(a["id"], 0x190);
  EXPECT_EQ(a["interface"], "vcan0");
  EXPECT_DOUBLE_EQ(a["time"].get<double>(), 1797075446.391480);
  EXPECT_EQ(a["signals"]["Angle"], 123.45);
  EXPECT_EQ(a["signals"]["Turns"], -3.0);
  EXPECT_EQ(a["signals"]["Velocity"], -90.5);
  EXPECT_EQ(a["signals"]["Status"], 3.0);  // the number; the name is under "choices"
  EXPECT_EQ(a["choices"]["Status"], "DEGRADED");
  EXPECT_EQ(all[12]["error"], "unknown frame id");
  EXPECT_EQ(all[13]["remote"], true);
  EXPECT_TRUE(all[16]["fd"].get<bool>());
}

TEST(DbcTool, ScreenFormatsDecodeLikeTheLog) {
  // The same capture as printed by candump without options, with -t a -a, -t d -x and -S -i.
  const json log = decode_json(kData / "angle_gateway_candump.log");
  for (const char* name : {"angle_gateway_screen.txt", "angle_gateway_screen_ta.txt",
                           "angle_gateway_screen_tdx.txt", "angle_gateway_screen_si.txt"}) {
    SCOPED_TRACE(name);
    const json screen = decode_json(kData / name);
    ASSERT_EQ(screen.size(), log.size());
    for (std::size_t i = 0; i < log.size(); ++i) {
      EXPECT_EQ(screen[i]["id"], log[i]["id"]) << i;
      EXPECT_EQ(screen[i]["data"], log[i]["data"]) << i;
      EXPECT_EQ(screen[i]["name"], log[i]["name"]) << i;
      EXPECT_EQ(screen[i].value("signals", json()), log[i].value("signals", json())) << i;
    }
  }
}

TEST(DbcTool, EncodeMatchesTheBusAndRoundTrips) {
  // The frame candump saw on vcan0 for these values (data/angle_gateway_candump.log line 2).
  const ToolRun e = run({"encode", kGatewayDbc.string(), "AngleData", "Crc=0x5A", "AliveCounter=1",
                         "Status=DEGRADED", "SecurityDisabled=DISABLED", "Angle=123.45", "Turns=-3",
                         "Velocity=-90.5"});
  ASSERT_EQ(e.status, 0) << e.err;
  EXPECT_EQ(e.out, "190#5AB13930FDFFD2FF\n");

  struct Case {
    std::vector<std::string> args;
    std::map<std::string, double> expect;
  };
  const std::vector<Case> cases = {
      {{"CalCommand", "Command=START_CALIBRATION", "Method=MULTIPOINT", "Revolutions=7",
        "HarmonicOrders=0x00FF"},
       {{"Command", 1}, {"Method", 2}, {"Revolutions", 7}, {"HarmonicOrders", 255}}},
      {{"CalCommand", "Command=ADD_POINT", "ReferenceAngle=359.99"},
       {{"Command", 3}, {"ReferenceAngle", 359.99}}},
      {{"1784", "Command=CALIBRATION_RESULT", "Result=ACK", "CalState=FITTED",
        "SecurityState=DISABLED", "ResultIndex=RMS_ANGLE_RESIDUAL_DEG", "ResultValue=0.0625"},
       {{"Command", 241}, {"ResultIndex", 8}, {"ResultValue", 0.0625}, {"SecurityState", 3}}},
      {{"Diagnostics", "Crc=0", "AliveCounter=14", "RadiusOutOfRange=0", "OffsetDrift=1",
        "HallMismatch=0", "Saturated=1", "SensorStale=0", "CalibrationInvalid=0", "TxOverflow=1",
        "DiagnosticBand=0", "SignalStuck=1", "CanErrorState=BUS_OFF", "Radius=204.6",
        "OffsetDriftSin=-1638.3", "OffsetDriftCos=1638.3"},
       {{"AliveCounter", 14},
        {"CanErrorState", 3},
        {"Radius", 204.6},
        {"OffsetDriftSin", -1638.3},
        {"OffsetDriftCos", 1638.3},
        {"TxOverflow", 1}}},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"encode", kGatewayDbc.string()};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const ToolRun enc = run(args);
    ASSERT_EQ(enc.status, 0) << c.args[0] << ": " << enc.err;
    const ToolRun dec = run({"decode", "--json", kGatewayDbc.string()}, enc.out);
    ASSERT_EQ(dec.status, 0) << dec.err;
    const json j = parse_json_line(dec.lines().at(0));
    for (const auto& [name, value] : c.expect)
      EXPECT_NEAR(j["signals"][name].get<double>(), value, 1e-9) << c.args[0] << " " << name;
    EXPECT_EQ(j["signals"].size(), c.args.size() - 1) << "every given signal comes back";
  }
}

TEST(DbcTool, EncodeRefusals) {
  const std::string dbc = kGatewayDbc.string();
  ToolRun r = run({"encode", dbc, "CalCommand", "Command=START_CALIBRATION", "Method=ELLIPSE"});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("Revolutions"), std::string::npos) << r.err;
  r = run(
      {"encode", dbc, "CalCommand", "Command=START_CALIBRATION", "Method=ELLIPSE", "--defaults"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "6F0#0100000000000000\n");
  r = run({"encode", dbc, "CalCommand", "Command=ADD_POINT", "ReferenceAngle=400"});
  EXPECT_EQ(r.status, 1);
  r = run({"encode", dbc, "CalCommand", "Command=ADD_POINT", "ReferenceAngle=400", "--clamp"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "6F0#039F8C0000000000\n");  // 35999 = 0x8C9F, Intel
  EXPECT_NE(r.err.find("clamped"), std::string::npos);
  r = run({"encode", dbc, "CalCommand", "Command=ABORT", "Method=ELLIPSE"});  // not in ABORT
  EXPECT_EQ(r.status, 1);
  r = run({"encode", dbc, "CalCommand", "Command=NO_SUCH_COMMAND"});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("START_CALIBRATION"), std::string::npos) << "lists the choices: " << r.err;
  r = run({"encode", dbc, "CalCommand", "Bogus=1"});
  EXPECT_EQ(r.status, 1);
  r = run({"encode", dbc, "NoSuchMessage", "A=1"});
  EXPECT_EQ(r.status, 2);
}

TEST(DbcTool, DumpShowsTheLayout) {
  ToolRun r = run({"dump", kGatewayDbc.string(), "AngleData"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(
      r.out.find("AngleData: id 0x190 (400), standard, 8 bytes, sender AngleGateway, cycle 10 ms"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("Byte  0 |<A | A | A | A | A | A | A | Ax|"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Byte  1 |<Dx|<C | C | Cx|<B | B | B | Bx|"), std::string::npos) << r.out;
  for (const char* s : {"Crc", "AliveCounter", "Status", "SecurityDisabled", "Angle", "Turns",
                        "Velocity", "NOT_CALIBRATED"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  r = run({"dump", kGatewayDbc.string()});
  ASSERT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("Layout when Command = 12"), std::string::npos);
  // Motorola: the worked example of can-facts.md (Temperature 0|12@0-: bits 0, 15..8, 23..21).
  AGW_SKIP_WITHOUT_SHARED_DIR();
  r = run({"dump", (kCorpus / "cantools/motohawk.dbc").string(), "ExampleMessage"});
  ASSERT_EQ(r.status, 0) << r.err;
  // Keys follow the file order: A Temperature, B AverageRadius, C Enable.
  EXPECT_NE(r.out.find("Byte  0 |<Cx|<B | B | B | B | B | Bx|<A |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Byte  1 | A | A | A | A | A | A | A | A |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Byte  2 | A | A | Ax|   |   |   |   |   |"), std::string::npos) << r.out;
  EXPECT_EQ(run({"dump", kGatewayDbc.string(), "Nope"}).status, 2);
}

TEST(DbcTool, CheckExitCodes) {
  ToolRun r = run({"check", "--strict", kGatewayDbc.string()});
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_EQ(r.out, "") << "the gateway's DBC has no diagnostics in strict mode";
  AGW_SKIP_WITHOUT_SHARED_DIR();
  const std::string c = (kCorpus / "cantools").string();
  // Ids out of range: cantools cannot load it; strict mode rejects it with file:line:col.
  r = run({"check", "--strict", c + "/issue_199.dbc"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("issue_199.dbc:45:5: error:"), std::string::npos) << r.out;
  EXPECT_EQ(run({"check", c + "/issue_199.dbc"}).status, 0);  // tolerant: warnings only
  // Warnings that strict mode keeps as warnings → 1; tolerant → 0.
  r = run({"check", "--strict", c + "/bus_comment_bare.dbc"});
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find(": warning: "), std::string::npos);
  EXPECT_EQ(run({"check", c + "/bus_comment_bare.dbc"}).status, 0);
  // A broken file.
  const fs::path bad = fs::temp_directory_path() / "dbc_tool_test_bad.dbc";
  {
    std::ofstream(bad)
        << "VERSION \"\"\nBS_:\nBU_: A\nBO_ 1 M: 8 A\n SG_ S : 0|8@2+ (1,0) [0|0] \"\" A\n";
  }
  r = run({"check", bad.string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find(bad.string() + ":5:"), std::string::npos) << r.out;
  fs::remove(bad);
  EXPECT_EQ(run({"check", "/nonexistent.dbc"}).status, 2);
  EXPECT_EQ(run({}).status, 2);  // usage
  EXPECT_EQ(run({"--help"}).status, 0);
}

TEST(DbcTool, MalformedLinesAreReportedAndTheRestDecoded) {
  const ToolRun r = run({"decode", kGatewayDbc.string()},
                        "6F0#0200000000000000\n6F0#02000\n\n6F0#0200000000000000\n");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.lines().size(), 2u);
  EXPECT_NE(r.err.find("<stdin>:2:9: error: bad data"), std::string::npos) << r.err;
}

// cantools-expected via the tool: every frame as `ID#DATA` on stdin, --json out, compared like
// codec_corpus_test (exact for integer results, 1e-9 relative otherwise, same frames refused).
TEST(DbcTool, CorpusDecodeEqualsCantools) {
  AGW_SKIP_WITHOUT_SHARED_DIR();
  const fs::path dir = kCorpus / "cantools-expected";
  ASSERT_TRUE(fs::is_directory(dir)) << "the shared DBC corpus is missing: " << dir;
  int files = 0;
  int compared = 0;
  int shared_bits = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::ifstream in(entry.path());
    const json expected = json::parse(in);
    const std::string file = expected["file"];
    SCOPED_TRACE(file);
    std::string input;
    std::vector<const json*> frames;
    for (const json& m : expected["messages"]) {
      // variable_dlc.dbc has a 10-byte message: no CAN frame has 10 bytes, so it cannot be
      // written in candump format (codec_corpus_test decodes it directly).
      const unsigned length = m["length"];
      if (length > 8 && length != 12 && length != 16 && length != 20 && length != 24 &&
          length != 32 && length != 48 && length != 64)
        continue;
      for (const json& f : m["frames"]) {
        const std::uint32_t id = m["id"];
        const std::string data = f["data"];
        input += fmt_id(id, m["extended"]) + (data.size() > 16 ? "##0" : "#") + data + "\n";
        frames.push_back(&f);
      }
    }
    const ToolRun r = run({"decode", "--json", (kCorpus / "cantools" / file).string()}, input);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto lines = r.lines();
    ASSERT_EQ(lines.size(), frames.size());
    ++files;
    // cantools cannot unpack a frame whose decoded signals of one byte order share bits
    // (issue_63.dbc); the tool decodes each of them from its own bits. The rule, from the DBC:
    const auto model = agw::protocol::dbc::parse_file(kCorpus / "cantools" / file,
                                                      agw::protocol::dbc::Mode::kTolerant);
    ASSERT_TRUE(model.ok());
    const auto db = agw::protocol::DatabaseCodec::build(*model.database);
    auto cantools_cannot_unpack = [&](const json& line) {
      const auto* codec = db.find(line["id"].get<std::uint32_t>(), line["extended"].get<bool>());
      if (!codec || !line.contains("signals")) return false;
      std::vector<std::pair<bool, std::vector<std::uint32_t>>> decoded;  // (Motorola, bits)
      for (const auto& [name, value] : line["signals"].items()) {
        const auto h = codec->find_signal(name);
        if (!h) return false;
        decoded.emplace_back(
            codec->signal(*h).byte_order == agw::protocol::dbc::ByteOrder::kBigEndian,
            codec->signal_bits(*h));
      }
      for (std::size_t a = 0; a < decoded.size(); ++a)
        for (std::size_t b = a + 1; b < decoded.size(); ++b)
          if (decoded[a].first == decoded[b].first)
            for (const std::uint32_t bit : decoded[b].second)
              if (std::find(decoded[a].second.begin(), decoded[a].second.end(), bit) !=
                  decoded[a].second.end())
                return true;
      return false;
    };
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const json ours = parse_json_line(lines[i]);
      const json& theirs = *frames[i];
      // cantools refuses what the tool decodes with a note: a mux value that selects nothing,
      // or signals beyond the payload (the tool shows the rest; cantools needs allow_truncated).
      bool refused = ours.contains("error");
      if (ours.contains("notes"))
        for (const json& n : ours["notes"]) {
          const std::string note = n;
          refused = refused || note.find("selects no signals") != std::string::npos ||
                    note.starts_with("beyond the");
        }
      if (!refused && theirs.contains("error") && cantools_cannot_unpack(ours)) {
        // Every signal of the message is there, each from its own bits.
        EXPECT_EQ(
            ours["signals"].size(),
            db.find(ours["id"].get<std::uint32_t>(), ours["extended"].get<bool>())->signal_count());
        ++shared_bits;
        continue;
      }
      ASSERT_EQ(refused, theirs.contains("error")) << lines[i];
      if (refused) continue;
      ASSERT_FALSE(cantools_cannot_unpack(ours)) << lines[i];
      ASSERT_EQ(ours["signals"].size(), theirs["signals"].size()) << lines[i];
      for (const auto& [name, value] : theirs["signals"].items()) {
        ASSERT_TRUE(ours["signals"].contains(name)) << name << " in " << lines[i];
        const json& mine = ours["signals"][name];
        ++compared;
        if (value.is_string()) {
          EXPECT_EQ(ours["non_finite"][name], value) << name;
          continue;
        }
        const double a = mine.get<double>();
        const double b = value.get<double>();
        // 1e-9 relative: the JSON round trip of both sides prints shortest exact doubles.
        EXPECT_LE(std::abs(a - b), 1e-9 * std::max(std::abs(a), std::abs(b))) << name;
      }
    }
  }
  EXPECT_GE(files, 80);
  EXPECT_GT(compared, 10000);
  EXPECT_EQ(shared_bits, 20);  // the 20 frames of issue_63.dbc
}

TEST(DbcTool, DecodeStreamsLineByLine) {
  // A candump pipe never ends: each frame must come out before the next one goes in, although
  // the tool writes its output in blocks (it flushes whenever it has to wait for input).
  for (const bool json_output : {false, true}) {
    SCOPED_TRACE(json_output ? "--json" : "text");
    int to_tool[2];
    int from_tool[2];
    ASSERT_EQ(::pipe(to_tool), 0);
    ASSERT_EQ(::pipe(from_tool), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::dup2(to_tool[0], 0);
      ::dup2(from_tool[1], 1);
      ::close(to_tool[1]);
      ::close(from_tool[0]);
      if (json_output)
        ::execl(kTool.c_str(), kTool.c_str(), "decode", "--json", kGatewayDbc.c_str(),
                static_cast<char*>(nullptr));
      else
        ::execl(kTool.c_str(), kTool.c_str(), "decode", kGatewayDbc.c_str(),
                static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(to_tool[0]);
    ::close(from_tool[1]);
    auto read_line = [&](int timeout_ms) {
      std::string line;
      pollfd p{from_tool[0], POLLIN, 0};
      char c = 0;
      while (line.find('\n') == std::string::npos && ::poll(&p, 1, timeout_ms) == 1 &&
             ::read(from_tool[0], &c, 1) == 1)
        line += c;
      return line;
    };
    for (int i = 0; i < 3; ++i) {
      const std::string frame =
          "(1.000000) vcan0 6F0#0" + std::to_string(i + 2) + "00000000000000\n";
      // One line, then wait: the decoded line must come out before any more input.
      ASSERT_EQ(::write(to_tool[1], frame.data(), frame.size()),
                static_cast<ssize_t>(frame.size()));
      // 10 s: generous for a loaded machine; a tool that waits for EOF never answers at all.
      const std::string out = read_line(10000);
      EXPECT_NE(out.find(json_output ? "\"name\":\"CalCommand\"" : "CalCommand(Command: "),
                std::string::npos)
          << "frame " << i << ": '" << out << "'";
    }
    ::close(to_tool[1]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ::close(from_tool[0]);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
}

TEST(DbcTool, OverlappingSignalsAreDecodedAndCheckWarns) {
  // Signals that share bits (a bug in the file): decoded each from its own bits, as cantools
  // does; `check` names every overlap (a warning in tolerant mode, an error in strict mode).
  const std::string dbc = (kData / "overlapping_signals.dbc").string();
  ToolRun r = run({"check", dbc});
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_NE(r.out.find(dbc + ":14:2: warning: signal 'MaxRes' overlaps signal 'HtrRes' in "
                             "message 'HeaterStatus'"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(dbc + ":17:2: warning: signal 'ModeLow' overlaps signal 'Mode'"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(run({"check", "--strict", dbc}).status, 2);
  // Byte 0 0xA5: Mode (Motorola bits 7..4) = 0xA, ModeLow (Intel bits 4..5) = 2, State = 5;
  // bytes 4..6 11 22 33: MaxRes = 0x2211 · 250, HtrRes = 0x3322 · 0.1 (byte 5 in both).
  r = run({"decode", dbc}, "18FC8BFE#A500000011223300\n");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out,
            "18FC8BFE#A500000011223300 :: HeaterStatus(HtrRes: 1309.0 ohm, MaxRes: 2180250 "
            "kohm, Temp: -273.00000 degC, Mode: 10, ModeLow: 2, State: 5)\n");
}

TEST(DbcTool, LowerCaseMultiplexorAndIndependentSignals) {
  // `SG_ Mode m : …` is read as the multiplexor `M` (tolerant, with a warning).
  const std::string mux = (kSource / "protocol/dbc/tests/data/lower_case_multiplexor.dbc").string();
  ToolRun r = run({"check", mux});
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find(mux + ":15:11: warning: multiplexor indicator 'm'"), std::string::npos)
      << r.out;
  r = run({"decode", mux}, "200#4734120000000000\n200#0734120000000000\n");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.lines().at(0),
            "200#4734120000000000 :: ModeFrame(Counter: 7, Mode: 'TORQUE', Torque: 2330.0 Nm, "
            "Status: 0)");
  EXPECT_EQ(r.lines().at(1),
            "200#0734120000000000 :: ModeFrame(Counter: 7, Mode: 'SPEED', Speed: 466.0 km/h)");
  // VECTOR__INDEPENDENT_SIG_MSG (here written with id 1073741824) is no message of the bus.
  const std::string independent =
      (kSource / "protocol/dbc/tests/data/independent_signals_without_bit31.dbc").string();
  r = run({"check", "--strict", independent});
  EXPECT_EQ(r.status, 0) << r.out;
  r = run({"dump", independent});
  EXPECT_EQ(r.out.find("VECTOR__INDEPENDENT_SIG_MSG"), std::string::npos) << r.out;
  r = run({"decode", independent}, "00000000#00\n100#1027\n");
  ASSERT_EQ(r.status, 0);
  EXPECT_EQ(r.lines().at(0), "00000000#00 :: unknown frame id 0x0 (extended)");
  EXPECT_EQ(r.lines().at(1), "100#1027 :: Engine(Rpm: 2500.00 rpm) [2 bytes, the DBC says 8]");
}

// ---- AUTOSAR E2E Profile 11: encode --e2e, decode --e2e -----------------------------------

std::vector<std::uint8_t> frame_bytes(const std::string& cansend) {
  std::vector<std::uint8_t> b;
  const std::string hex = cansend.substr(cansend.find('#') + 1);
  for (std::size_t i = 0; i + 1 < hex.size() && hex[i] != '\n'; i += 2)
    b.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  return b;
}

/// `encode --e2e COUNTER` of an AngleData frame with the README's values.
ToolRun encode_angle(int counter) {
  return run({"encode", kGatewayDbc.string(), "AngleData", "--e2e", std::to_string(counter),
              "Status=NOT_CALIBRATED", "SecurityDisabled=SECURED", "Angle=311.21", "Turns=0",
              "Velocity=173.5"});
}

TEST(DbcToolE2E, EncodeFillsCrcAndCounter) {
  // The known answer: these values with counter 11 and data id 0x0A10 carry the P11 CRC 0xFA.
  const ToolRun r = encode_angle(11);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "190#FA1B917900C05600\n");
  for (int counter = 0; counter <= 14; ++counter) {
    const ToolRun e = encode_angle(counter);
    ASSERT_EQ(e.status, 0) << e.err;
    const std::vector<std::uint8_t> f = frame_bytes(e.out);
    ASSERT_EQ(f.size(), 8u);
    EXPECT_EQ(f[1] & 0x0F, counter);
    EXPECT_EQ(f[0], agw::protocol::reference::p11_crc(0x0A10, false, f)) << e.out;
  }
}

TEST(DbcToolE2E, EncodeRefusals) {
  const std::string dbc = kGatewayDbc.string();
  // The protection writes Crc and AliveCounter: giving them is a usage error.
  ToolRun r = run({"encode", dbc, "AngleData", "--e2e", "1", "Crc=0", "--defaults"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--e2e writes Crc"), std::string::npos) << r.err;
  r = run({"encode", dbc, "AngleData", "--e2e", "1", "AliveCounter=1", "--defaults"});
  EXPECT_EQ(r.status, 2);
  r = run({"encode", dbc, "CalCommand", "--e2e", "1", "Command=ABORT"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("not E2E protected"), std::string::npos) << r.err;
  r = run({"encode", dbc, "AngleData", "--e2e", "15", "--defaults"});
  EXPECT_EQ(r.status, 2);  // the counter runs 0..14
  r = run({"encode", dbc, "AngleData", "--e2e", "0", "--defaults"});
  EXPECT_EQ(r.status, 0) << r.err;
}

TEST(DbcToolE2E, DecodePrintsTheCheckStateOfEveryFrame) {
  std::vector<std::string> f(15);
  for (int c = 0; c <= 14; ++c)
    f[static_cast<std::size_t>(c)] = encode_angle(c).out.substr(0, 20);  // "190#…" (16 hex)
  std::string corrupt = f[9];
  corrupt[18] = corrupt[18] == '0' ? '1' : '0';  // a flipped bit in byte 7
  const ToolRun diagnostics =
      run({"encode", kGatewayDbc.string(), "Diagnostics", "--e2e", "0", "--defaults"});
  ASSERT_EQ(diagnostics.status, 0) << diagnostics.err;
  const std::string log = "(1.00) vcan0 " + f[0] + "\n" +         // OK (after the initial 14)
                          "(1.01) vcan0 " + f[1] + "\n" +         // OK
                          "(1.02) vcan0 " + f[1] + "\n" +         // REPEATED
                          "(1.03) vcan0 " + f[3] + "\n" +         // OKSOMELOST (2 lost)
                          "(1.04) vcan0 " + f[7] + "\n" +         // WRONGSEQUENCE (delta 4 > 2)
                          "(1.05) vcan0 " + corrupt + "\n" +      // ERROR: CRC
                          "(1.06) vcan0 190#051B9179\n" +         // ERROR: length
                          "(1.07) vcan0 " + f[8] + "\n" +         // OK (7 → 8)
                          "(1.08) vcan1 " + f[3] + "\n" +         // another bus: own receiver
                          "(1.09) vcan0 " + diagnostics.out +     // another message: own receiver
                          "(1.10) vcan0 6F8#0A00000C02000000\n";  // not protected: no verdict
  const ToolRun r = run({"decode", "--e2e", kGatewayDbc.string()}, log);
  ASSERT_EQ(r.status, 0) << r.err;
  const auto lines = r.lines();
  ASSERT_EQ(lines.size(), 11u) << r.out;
  const std::vector<std::string> endings = {
      " :: E2E P11 OK (counter 0)",
      " :: E2E P11 OK (counter 1)",
      " :: E2E P11 REPEATED (counter 1)",
      " :: E2E P11 OKSOMELOST (counter 3, 1 lost)",
      " :: E2E P11 WRONGSEQUENCE (counter 7, delta 4 > MaxDeltaCounter 2)",
      " :: E2E P11 ERROR wrong CRC",
      " :: E2E P11 ERROR wrong length (4 bytes, expected 8)",
      " :: E2E P11 OK (counter 8)",
      " :: E2E P11 WRONGSEQUENCE (counter 3, delta 4 > MaxDeltaCounter 2)",
      " :: E2E P11 OK (counter 0)",
  };
  for (std::size_t i = 0; i < endings.size(); ++i)
    EXPECT_NE(lines[i].find(endings[i]), std::string::npos) << lines[i] << "\nwant " << endings[i];
  EXPECT_NE(lines[5].find("expected 0x"), std::string::npos) << lines[5];
  EXPECT_EQ(lines[10].find("E2E"), std::string::npos) << lines[10];
  EXPECT_NE(r.err.find("vcan0 AngleData: 8 frames: 3 OK, 1 OKSOMELOST (1 lost), 1 REPEATED, 1 "
                       "WRONGSEQUENCE, 2 ERROR (1 wrong CRC, 1 wrong length"),
            std::string::npos)
      << r.err;
  // Without --e2e nothing is checked.
  const ToolRun plain = run({"decode", kGatewayDbc.string()}, log);
  EXPECT_EQ(plain.out.find("E2E"), std::string::npos);
  // JSON: an "e2e" object.
  const ToolRun j = run({"decode", "--e2e", "--json", kGatewayDbc.string()}, log);
  ASSERT_EQ(j.status, 0) << j.err;
  const auto jl = j.lines();
  ASSERT_EQ(jl.size(), 11u);
  EXPECT_EQ(parse_json_line(jl[3])["e2e"],
            json::parse(R"({"profile": "P11", "status": "OKSOMELOST", "counter": 3, "delta": 2})"));
  const json crc = parse_json_line(jl[5])["e2e"];
  EXPECT_EQ(crc["status"], "ERROR");
  EXPECT_EQ(crc["error"], "wrong CRC");
  EXPECT_NE(crc["crc"], crc["expected_crc"]);
  EXPECT_FALSE(parse_json_line(jl[10]).contains("e2e"));
}

}  // namespace
