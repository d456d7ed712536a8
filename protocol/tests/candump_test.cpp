// candump format tests: lines as can-utils 2020.11 writes them (fixtures made with log2long and
// asc2log, see data/README.md), round trips through our writer, and malformed lines.
#include "protocol/candump.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

namespace agw::protocol {
namespace {

std::vector<std::string> read_lines(const std::string& relative) {
  const std::string path = std::string(AGW_SOURCE_DIR) + "/protocol/tests/data/" + relative;
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "missing test data " << path;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    lines.push_back(line);
  return lines;
}

CandumpRecord parse_frame(std::string_view line) {
  const auto parsed = parse_candump_line(line);
  EXPECT_TRUE(parsed.has_value()) << line << ": " << (parsed ? "" : format(parsed.error()));
  EXPECT_EQ(parsed ? parsed->kind : CandumpLineKind::kBlank, CandumpLineKind::kFrame) << line;
  return parsed ? parsed->record : CandumpRecord{};
}

CandumpError parse_error(std::string_view line) {
  const auto parsed = parse_candump_line(line);
  EXPECT_FALSE(parsed.has_value()) << "accepted: " << line;
  return parsed ? CandumpError{} : parsed.error();
}

TEST(Candump, LogLine) {
  const CandumpRecord r = parse_frame("(1699999999.123456) vcan0 123#DEADBEEF");
  EXPECT_EQ(r.format, CandumpFormat::kLog);
  ASSERT_TRUE(r.timestamp);
  EXPECT_EQ(r.timestamp->seconds, 1699999999);
  EXPECT_EQ(r.timestamp->microseconds, 123456u);
  EXPECT_EQ(r.interface, "vcan0");
  EXPECT_EQ(r.frame.id, 0x123u);
  EXPECT_FALSE(r.frame.extended);
  ASSERT_EQ(r.frame.len, 4);
  EXPECT_EQ(r.frame.data[0], 0xDE);
  EXPECT_EQ(r.frame.data[3], 0xEF);
}

TEST(Candump, LogVariants) {
  const CandumpRecord ext = parse_frame("(0.000001) can1 1FFFFFFF#0102");
  EXPECT_TRUE(ext.frame.extended);
  EXPECT_EQ(ext.frame.id, 0x1FFFFFFFu);
  EXPECT_EQ(ext.timestamp->microseconds, 1u);
  const CandumpRecord rtr = parse_frame("(1.5) can0 123#R");
  EXPECT_TRUE(rtr.frame.remote);
  EXPECT_EQ(rtr.frame.len, 0);
  EXPECT_EQ(rtr.timestamp->microseconds, 500000u);  // fewer digits are a fraction, not µs
  EXPECT_EQ(parse_frame("(1.0) can0 123#R5").frame.len, 5);
  const CandumpRecord fd = parse_frame("(1.0) can0 123##3" + std::string(24, 'A'));
  EXPECT_TRUE(fd.frame.fd);
  EXPECT_EQ(fd.frame.fd_flags, 3);
  EXPECT_EQ(fd.frame.len, 12);
  const CandumpRecord err = parse_frame("(1.0) can0 20000004#0000080000000000");
  EXPECT_TRUE(err.frame.error);
  EXPECT_EQ(err.frame.id, 4u);  // CAN_ERR_CRTL
  EXPECT_EQ(err.frame.data[2], 0x08);
  // cansend style: no timestamp, no interface, optional '.' separators, lower case.
  const CandumpRecord bare = parse_frame("123#de.ad.be.ef");
  EXPECT_FALSE(bare.timestamp);
  EXPECT_TRUE(bare.interface.empty());
  EXPECT_EQ(bare.frame.len, 4);
  EXPECT_EQ(bare.frame.data[1], 0xAD);
  EXPECT_EQ(parse_frame("(1.0) can0 7FF#\r\n").frame.len, 0);
  const CandumpRecord dir = parse_frame("(1.0) can0 123#11 T");
  ASSERT_TRUE(dir.received);
  EXPECT_FALSE(*dir.received);
}

TEST(Candump, ScreenLines) {
  const CandumpRecord r = parse_frame("  vcan0  123   [4]  DE AD BE EF");
  EXPECT_EQ(r.format, CandumpFormat::kScreen);
  EXPECT_FALSE(r.timestamp);
  EXPECT_EQ(r.interface, "vcan0");
  EXPECT_EQ(r.frame.len, 4);
  EXPECT_EQ(r.frame.data[3], 0xEF);
  const CandumpRecord ts = parse_frame(" (1699999999.123456)  vcan0  12345678   [2]  01 02");
  EXPECT_TRUE(ts.frame.extended);
  EXPECT_EQ(ts.timestamp->seconds, 1699999999);
  const CandumpRecord delta = parse_frame(" (000.100000)  can0  123   [1]  FF");
  EXPECT_EQ(delta.timestamp->microseconds, 100000u);
  const CandumpRecord fd = parse_frame("  vcan0  123  [12]  00 01 02 03 04 05 06 07 08 09 0A 0B");
  EXPECT_TRUE(fd.frame.fd);
  EXPECT_EQ(fd.frame.len, 12);
  EXPECT_TRUE(parse_frame("  vcan0  123  [08]  00 01 02 03 04 05 06 07").frame.fd);
  EXPECT_FALSE(parse_frame("  vcan0  123   [8]  00 01 02 03 04 05 06 07").frame.fd);
  const CandumpRecord rtr = parse_frame("  vcan0  123   [3]  remote request");
  EXPECT_TRUE(rtr.frame.remote);
  EXPECT_EQ(rtr.frame.len, 3);
  // -x: direction and FD flags.
  const CandumpRecord x = parse_frame("  vcan0  RX B -  123  [08]  01 02 03 04 05 06 07 08");
  EXPECT_EQ(x.frame.fd_flags, kFdFlagBrs);
  EXPECT_TRUE(*x.received);
  // -i binary, -S swapped.
  const CandumpRecord bin = parse_frame("  vcan0  123   [2]  10101010 00000001");
  EXPECT_EQ(bin.frame.data[0], 0xAA);
  EXPECT_EQ(bin.frame.data[1], 0x01);
  const CandumpRecord swapped = parse_frame("  vcan0  123   [3]  03`02`01   `...`");
  EXPECT_EQ(swapped.frame.data[0], 0x01);
  EXPECT_EQ(swapped.frame.data[2], 0x03);
  // -a ASCII column (may itself contain quotes), ERRORFRAME.
  EXPECT_EQ(parse_frame("  vcan0  190   [2]  27 41   ''A'").frame.data[0], 0x27);
  EXPECT_TRUE(
      parse_frame("  vcan0  20000004   [8]  00 00 00 00 00 00 00 00   ERRORFRAME").frame.error);
}

TEST(Candump, ScreenDateTimestampIsLocalTime) {
  ::setenv("TZ", "UTC", 1);
  ::tzset();
  const CandumpRecord r = parse_frame(" (2023-11-14 22:13:19.123456)  vcan0  123   [0]  ");
  EXPECT_EQ(r.timestamp->seconds, 1699999999);
  EXPECT_EQ(r.timestamp->microseconds, 123456u);
}

TEST(Candump, OtherLineKinds) {
  EXPECT_EQ(parse_candump_line("")->kind, CandumpLineKind::kBlank);
  EXPECT_EQ(parse_candump_line("   \r\n")->kind, CandumpLineKind::kBlank);
  EXPECT_EQ(parse_candump_line("\tcontroller-problem{rx-error-warning}")->kind,
            CandumpLineKind::kErrorDetails);
  EXPECT_EQ(
      parse_candump_line("DROPCOUNT: dropped 3 CAN frames on 'vcan0' socket (total drops 3)")->kind,
      CandumpLineKind::kDropCount);
}

TEST(Candump, MalformedLinesSayWhereAndWhat) {
  struct Case {
    std::string line;
    CandumpErrc code;
    std::uint32_t column;
  };
  const std::vector<Case> cases = {
      {"(1699999999.123456 vcan0 123#00", CandumpErrc::kBadTimestamp, 19},
      {"(abc) vcan0 123#00", CandumpErrc::kBadTimestamp, 2},
      {"(1.0) vcan0 12#00", CandumpErrc::kBadId, 13},
      {"(1.0) vcan0 1G3#00", CandumpErrc::kBadId, 14},
      {"(1.0) vcan0 800#00", CandumpErrc::kBadId, 13},
      {"(1.0) vcan0 E0000000#00", CandumpErrc::kBadId, 13},
      {"(1.0) vcan0 123#0", CandumpErrc::kBadData, 17},
      {"(1.0) vcan0 123#0011223344556677889", CandumpErrc::kBadLength, 33},
      {"(1.0) vcan0 123#R9", CandumpErrc::kBadRemote, 18},
      {"(1.0) vcan0 123##G00", CandumpErrc::kBadFdFlags, 18},
      {"(1.0) vcan0 123##000010203040506070", CandumpErrc::kBadData, 35},
      {"(1.0) vcan0 123##0000102030405060708", CandumpErrc::kBadLength, 13},  // 9 bytes
      {"(1.0) vcan0 123#00 extra", CandumpErrc::kTrailingCharacters, 20},
      {"  vcan0  123   [9]  00", CandumpErrc::kBadLength, 17},
      {"  vcan0  123   [4]  DE AD", CandumpErrc::kBadData, 26},
      {"  vcan0  123   [2]  DE AD zz", CandumpErrc::kTrailingCharacters, 27},
      {"  vcan0  123  4  DE", CandumpErrc::kBadLength, 15},
      {"  " + std::string(20, 'x') + " 123 [0]", CandumpErrc::kBadInterface, 3},
      {"  123   [4]", CandumpErrc::kBadId, 9},
  };
  for (const Case& c : cases) {
    const CandumpError e = parse_error(c.line);
    EXPECT_EQ(e.code, c.code) << c.line << " → " << format(e);
    EXPECT_EQ(e.column, c.column) << c.line << " → " << format(e);
    EXPECT_FALSE(e.expected.empty()) << c.line;
  }
  const CandumpError long_line = parse_error(std::string(2000, '1'));
  EXPECT_EQ(long_line.code, CandumpErrc::kLineTooLong);
}

TEST(Candump, WriterMatchesCanUtils) {
  // asc2log writes with can-utils' own sprint_canframe: our writer must produce the same frame
  // text (the timestamps and the " R" direction suffix are asc2log's, see data/README.md).
  for (const std::string& line : read_lines("asc2log_output.log")) {
    const CandumpRecord r = parse_frame(line);
    // asc2log marks received frames with " R"; error frames have no direction.
    EXPECT_EQ(r.received.has_value(), !r.frame.error) << line;
    const std::string expected = r.received ? line.substr(0, line.size() - 2) : line;
    EXPECT_EQ(format_candump_log(r), expected);
  }
  // And every line of our input file (written the way candump -L writes) reads back identical.
  for (const std::string& line : read_lines("can_utils_input.log"))
    EXPECT_EQ(format_candump_log(parse_frame(line)), line);
}

TEST(Candump, ScreenFormatOfLog2longMatchesTheLog) {
  const auto log = read_lines("can_utils_input.log");
  const auto screen = read_lines("log2long_output.txt");
  ASSERT_EQ(log.size(), screen.size());
  ASSERT_FALSE(log.empty());
  for (std::size_t i = 0; i < log.size(); ++i) {
    const CandumpRecord a = parse_frame(log[i]);
    const CandumpRecord b = parse_frame(screen[i]);
    EXPECT_EQ(b.format, CandumpFormat::kScreen);
    EXPECT_EQ(a.timestamp, b.timestamp) << screen[i];
    EXPECT_EQ(a.interface, b.interface);
    CanFrame expected = a.frame;
    expected.fd_flags = 0;  // the screen format does not show CAN FD flags (only -x does)
    EXPECT_EQ(b.frame, expected) << screen[i];
  }
}

TEST(Candump, FormatCansend) {
  CanFrame f;
  f.id = 0x1F;
  f.len = 2;
  f.data[0] = 0xAB;
  f.data[1] = 0x01;
  EXPECT_EQ(format_cansend(f), "01F#AB01");
  f.extended = true;
  EXPECT_EQ(format_cansend(f), "0000001F#AB01");
  f.fd = true;
  f.fd_flags = kFdFlagBrs;
  EXPECT_EQ(format_cansend(f), "0000001F##1AB01");
  CandumpRecord r;
  r.frame = f;
  EXPECT_EQ(format_candump_log(r), "(0000000000.000000) any 0000001F##1AB01");
}

}  // namespace
}  // namespace agw::protocol

namespace agw::protocol {
namespace {

// Real captures from vcan0 (data/capture_candump.sh): candump -L, and candump's screen output
// without options, with -t a -a, -t d -x and -S -i, all of the same frames.
TEST(CandumpRealCapture, LogLinesRoundTripByteForByte) {
  const auto log = read_lines("angle_gateway_candump.log");
  ASSERT_EQ(log.size(), 17u);
  for (const std::string& line : log)
    EXPECT_EQ(format_candump_log(parse_frame(line)), line);
  const CandumpRecord fd = parse_frame(log.back());
  EXPECT_TRUE(fd.frame.fd);
  EXPECT_EQ(fd.frame.fd_flags, 0x5);  // BRS as sent, plus CANFD_FDF (0x04) set by the kernel
  EXPECT_EQ(fd.frame.len, 12);
}

TEST(CandumpRealCapture, ScreenFormatsGiveTheSameFrames) {
  const auto log = read_lines("angle_gateway_candump.log");
  for (const char* name : {"angle_gateway_screen.txt", "angle_gateway_screen_ta.txt",
                           "angle_gateway_screen_tdx.txt", "angle_gateway_screen_si.txt"}) {
    SCOPED_TRACE(name);
    const auto screen = read_lines(name);
    ASSERT_EQ(screen.size(), log.size());
    for (std::size_t i = 0; i < log.size(); ++i) {
      const CandumpRecord a = parse_frame(log[i]);
      const CandumpRecord b = parse_frame(screen[i]);
      EXPECT_EQ(b.format, CandumpFormat::kScreen);
      EXPECT_EQ(b.interface, "vcan0");
      CanFrame expected = a.frame;
      // Only -x shows CAN FD flags, and only BRS/ESI.
      expected.fd_flags = b.received ? (a.frame.fd_flags & (kFdFlagBrs | kFdFlagEsi)) : 0;
      EXPECT_EQ(b.frame, expected) << screen[i];
      if (std::string_view(name) == "angle_gateway_screen_ta.txt") {
        EXPECT_EQ(b.timestamp, a.timestamp) << screen[i];
      }
      if (std::string_view(name) == "angle_gateway_screen_tdx.txt") {
        ASSERT_TRUE(b.received.has_value());
        EXPECT_FALSE(*b.received);  // cansend on the same host: candump -x says TX
      }
    }
  }
}

}  // namespace
}  // namespace agw::protocol
