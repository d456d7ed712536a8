// candump log/screen line reader and log writer.
#include "protocol/candump.hpp"

#include <fmt/format.h>

#include <ctime>

namespace agw::protocol {
namespace {

constexpr std::uint32_t kErrFlag = 0x20000000u;  // CAN_ERR_FLAG
constexpr std::size_t kMaxInterfaceName = 15;    // IFNAMSIZ - 1

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}
bool is_digit(char c) noexcept {
  return c >= '0' && c <= '9';
}
bool is_space(char c) noexcept {
  return c == ' ' || c == '\t';
}

using Result = std::expected<CandumpLine, CandumpError>;

class LineReader {
 public:
  explicit LineReader(std::string_view s) noexcept : s_(s) {}

  [[nodiscard]] bool at_end() const noexcept { return pos_ >= s_.size(); }
  [[nodiscard]] char peek(std::size_t ahead = 0) const noexcept {
    return pos_ + ahead < s_.size() ? s_[pos_ + ahead] : '\0';
  }
  [[nodiscard]] std::size_t pos() const noexcept { return pos_; }
  void advance(std::size_t n = 1) noexcept { pos_ += n; }
  void skip_spaces() noexcept {
    while (pos_ < s_.size() && is_space(s_[pos_]))
      ++pos_;
  }
  /// The run of non-space characters at the cursor (not consumed).
  [[nodiscard]] std::string_view token() const noexcept {
    std::size_t e = pos_;
    while (e < s_.size() && !is_space(s_[e]))
      ++e;
    return s_.substr(pos_, e - pos_);
  }
  [[nodiscard]] std::string_view rest() const noexcept {
    return pos_ < s_.size() ? s_.substr(pos_) : std::string_view{};
  }
  [[nodiscard]] std::unexpected<CandumpError> fail(CandumpErrc code, std::string_view expected,
                                                   std::size_t at) const noexcept {
    return std::unexpected(CandumpError{code, static_cast<std::uint32_t>(at + 1), expected});
  }
  [[nodiscard]] std::unexpected<CandumpError> fail(CandumpErrc code,
                                                   std::string_view expected) const noexcept {
    return fail(code, expected, pos_);
  }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;
};

// Reads `count` decimal digits (exactly) into value.
bool read_fixed_digits(LineReader& r, int count, int& value) noexcept {
  value = 0;
  for (int i = 0; i < count; ++i) {
    if (!is_digit(r.peek())) return false;
    value = value * 10 + (r.peek() - '0');
    r.advance();
  }
  return true;
}

// `(sec.frac)` or `(YYYY-MM-DD HH:MM:SS.frac)`; the cursor is on '('.
std::expected<CandumpTimestamp, CandumpError> read_timestamp(LineReader& r) noexcept {
  constexpr std::string_view kExpected = "(seconds.microseconds) or (YYYY-MM-DD HH:MM:SS.micro)";
  const std::size_t open = r.pos();
  r.advance();  // '('
  CandumpTimestamp ts;
  std::size_t digits = 0;
  while (is_digit(r.peek(digits)))
    ++digits;
  if (digits == 4 && r.peek(4) == '-') {
    std::tm tm{};
    int year = 0, mon = 0, day = 0, hour = 0, min = 0, sec = 0;
    bool ok = read_fixed_digits(r, 4, year) && r.peek() == '-';
    r.advance();
    ok = ok && read_fixed_digits(r, 2, mon) && r.peek() == '-';
    r.advance();
    ok = ok && read_fixed_digits(r, 2, day) && r.peek() == ' ';
    r.advance();
    ok = ok && read_fixed_digits(r, 2, hour) && r.peek() == ':';
    r.advance();
    ok = ok && read_fixed_digits(r, 2, min) && r.peek() == ':';
    r.advance();
    ok = ok && read_fixed_digits(r, 2, sec);
    if (!ok || mon < 1 || mon > 12 || day < 1 || day > 31 || hour > 23 || min > 59 || sec > 60)
      return r.fail(CandumpErrc::kBadTimestamp, kExpected, open);
    tm.tm_year = year - 1900;
    tm.tm_mon = mon - 1;
    tm.tm_mday = day;
    tm.tm_hour = hour;
    tm.tm_min = min;
    tm.tm_sec = sec;
    tm.tm_isdst = -1;  // candump -t A prints local time
    const std::time_t t = std::mktime(&tm);
    if (t == static_cast<std::time_t>(-1))
      return r.fail(CandumpErrc::kBadTimestamp, kExpected, open);
    ts.seconds = static_cast<std::int64_t>(t);
  } else {
    if (digits == 0 || digits > 18) return r.fail(CandumpErrc::kBadTimestamp, kExpected);
    for (std::size_t i = 0; i < digits; ++i) {
      ts.seconds = ts.seconds * 10 + (r.peek() - '0');
      r.advance();
    }
  }
  if (r.peek() != '.')
    return r.fail(CandumpErrc::kBadTimestamp, "'.' and the fraction of a second");
  r.advance();
  std::size_t frac = 0;
  std::uint32_t micro = 0;
  while (is_digit(r.peek())) {
    if (frac < 6) micro = micro * 10 + static_cast<std::uint32_t>(r.peek() - '0');
    ++frac;
    r.advance();
    if (frac > 9) return r.fail(CandumpErrc::kBadTimestamp, "at most 9 digits of fraction");
  }
  if (frac == 0) return r.fail(CandumpErrc::kBadTimestamp, "digits after '.'");
  for (std::size_t i = frac; i < 6; ++i)
    micro *= 10;
  ts.microseconds = micro;
  if (r.peek() != ')') return r.fail(CandumpErrc::kBadTimestamp, "')' after the timestamp");
  r.advance();
  return ts;
}

// Sets id/extended/error from 3 or 8 hex digits. `at` is the column of the first digit.
std::expected<void, CandumpError> set_id(const LineReader& r, std::string_view digits,
                                         std::size_t at, CanFrame& frame) noexcept {
  constexpr std::string_view kExpected =
      "3 hex digits (standard id) or 8 (extended id, or error frame 2xxxxxxx)";
  if (digits.size() != 3 && digits.size() != 8) return r.fail(CandumpErrc::kBadId, kExpected, at);
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    const int h = hex_value(digits[i]);
    if (h < 0) return r.fail(CandumpErrc::kBadId, "hex digit in the id", at + i);
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  if (digits.size() == 3) {
    if (v > kStandardIdMask) return r.fail(CandumpErrc::kBadId, "standard id 000..7FF", at);
    frame.id = v;
    return {};
  }
  if (v & kErrFlag) {
    if (v & 0xC0000000u)
      return r.fail(CandumpErrc::kBadId, "error frame id 20000000..3FFFFFFF", at);
    frame.error = true;
    frame.id = v & kExtendedIdMask;
    return {};
  }
  if (v > kExtendedIdMask) return r.fail(CandumpErrc::kBadId, "extended id up to 1FFFFFFF", at);
  frame.extended = true;
  frame.id = v;
  return {};
}

// `123#…` at the cursor, up to the next space.
std::expected<CanFrame, CandumpError> read_cansend_frame(LineReader& r) noexcept {
  CanFrame frame;
  const std::string_view tok = r.token();
  const std::size_t start = r.pos();
  const std::size_t hash = tok.find('#');
  if (hash == std::string_view::npos)
    return r.fail(CandumpErrc::kBadSeparator, "'#' after the id", start + tok.size());
  if (auto ok = set_id(r, tok.substr(0, hash), start, frame); !ok)
    return std::unexpected(ok.error());
  r.advance(hash + 1);
  const std::size_t end = start + tok.size();

  if (r.peek() == 'R' || r.peek() == 'r') {
    if (frame.error) return r.fail(CandumpErrc::kBadRemote, "data: error frames are not remote");
    r.advance();
    frame.remote = true;
    if (r.pos() < end) {
      if (!is_digit(r.peek()) || r.peek() > '8' || r.pos() + 1 != end)
        return r.fail(CandumpErrc::kBadRemote, "nothing or one DLC digit 0..8 after 'R'");
      frame.len = static_cast<std::uint8_t>(r.peek() - '0');
      r.advance();
    }
    return frame;
  }

  std::size_t max_len = kClassicMaxLen;
  if (r.peek() == '#') {
    if (frame.error)
      return r.fail(CandumpErrc::kBadFdFlags, "'#' and data: error frames are classic CAN");
    r.advance();
    const int flags = r.pos() < end ? hex_value(r.peek()) : -1;
    if (flags < 0)
      return r.fail(CandumpErrc::kBadFdFlags, "one hex digit of CAN FD flags after '##'");
    r.advance();
    frame.fd = true;
    frame.fd_flags = static_cast<std::uint8_t>(flags);
    max_len = kFdMaxLen;
  }
  std::size_t len = 0;
  while (r.pos() < end) {
    if (r.peek() == '.') {  // optional byte separator (cansend)
      r.advance();
      continue;
    }
    const int hi = hex_value(r.peek());
    const int lo = r.pos() + 1 < end ? hex_value(r.peek(1)) : -1;
    if (hi < 0 || lo < 0) return r.fail(CandumpErrc::kBadData, "two hex digits per data byte");
    if (len == max_len)
      return r.fail(CandumpErrc::kBadLength,
                    frame.fd ? "at most 64 data bytes (CAN FD)" : "at most 8 data bytes");
    frame.data[len++] = static_cast<std::uint8_t>(hi << 4 | lo);
    r.advance(2);
  }
  if (frame.fd && !is_valid_fd_length(static_cast<unsigned>(len)))
    return r.fail(CandumpErrc::kBadLength, "CAN FD length 0..8, 12, 16, 20, 24, 32, 48 or 64",
                  start);
  frame.len = static_cast<std::uint8_t>(len);
  return frame;
}

std::expected<void, CandumpError> expect_end(LineReader& r, std::string_view expected) noexcept {
  r.skip_spaces();
  if (!r.at_end()) return r.fail(CandumpErrc::kTrailingCharacters, expected);
  return {};
}

// One data byte of the screen format: 2 hex digits, or 8 binary digits (candump -i).
bool screen_byte(std::string_view text, std::uint8_t& out) noexcept {
  if (text.size() == 2) {
    const int hi = hex_value(text[0]);
    const int lo = hex_value(text[1]);
    if (hi < 0 || lo < 0) return false;
    out = static_cast<std::uint8_t>(hi << 4 | lo);
    return true;
  }
  if (text.size() == 8) {
    unsigned v = 0;
    for (const char c : text) {
      if (c != '0' && c != '1') return false;
      v = v << 1 | static_cast<unsigned>(c - '0');
    }
    out = static_cast<std::uint8_t>(v);
    return true;
  }
  return false;
}

// After the interface (and -x info): `123   [4]  DE AD BE EF  '....'`.
std::expected<void, CandumpError> read_screen_frame(LineReader& r, CanFrame& frame) noexcept {
  const std::size_t id_at = r.pos();
  if (auto ok = set_id(r, r.token(), id_at, frame); !ok) return ok;
  r.advance(r.token().size());
  r.skip_spaces();
  if (r.peek() != '[') return r.fail(CandumpErrc::kBadLength, "'[' and the data length");
  r.advance();
  const std::size_t len_at = r.pos();
  std::size_t digits = 0;
  unsigned len = 0;
  while (is_digit(r.peek()) && digits < 3) {
    len = len * 10 + static_cast<unsigned>(r.peek() - '0');
    ++digits;
    r.advance();
  }
  if (digits == 0 || digits > 2 || r.peek() != ']')
    return r.fail(CandumpErrc::kBadLength, "[n] (CAN) or [nn] (CAN FD) data length", len_at);
  r.advance();
  frame.fd = digits == 2;  // lib.c prints "[%02d]" for CAN FD, " [%d]" for CAN
  if (frame.fd && (frame.error || !is_valid_fd_length(len)))
    return r.fail(CandumpErrc::kBadLength, "CAN FD length 00..08, 12, 16, 20, 24, 32, 48 or 64",
                  len_at);
  if (!frame.fd && len > kClassicMaxLen)
    return r.fail(CandumpErrc::kBadLength, "CAN data length 0..8", len_at);
  frame.len = static_cast<std::uint8_t>(len);
  r.skip_spaces();

  if (r.rest().starts_with("remote request")) {
    if (frame.fd || frame.error)
      return r.fail(CandumpErrc::kBadRemote, "data bytes: only classic data frames are remote");
    frame.remote = true;
    r.advance(std::string_view("remote request").size());
    return expect_end(r, "end of line after 'remote request'");
  }

  std::size_t got = 0;
  while (got < len) {
    const std::string_view tok = r.token();
    if (tok.empty())
      return r.fail(CandumpErrc::kBadData, "as many data bytes as the length in [] says");
    if (tok.find('`') != std::string_view::npos) {
      // candump -S: all bytes in one token, last byte first, '`' between.
      std::size_t count = 1;
      for (const char c : tok)
        count += c == '`' ? 1 : 0;
      if (got != 0 || count != len)
        return r.fail(CandumpErrc::kBadData, "swapped bytes (-S) as one token of [n] bytes");
      std::size_t b = 0;
      std::size_t i = len;
      while (i > 0) {
        const std::size_t e = tok.find('`', b);
        const std::string_view part = tok.substr(b, e == std::string_view::npos ? e : e - b);
        if (!screen_byte(part, frame.data[--i]))
          return r.fail(CandumpErrc::kBadData, "two hex (or eight binary) digits per byte",
                        r.pos() + b);
        b = e == std::string_view::npos ? tok.size() : e + 1;
      }
      got = len;
      r.advance(tok.size());
      break;
    }
    if (!screen_byte(tok, frame.data[got]))
      return r.fail(CandumpErrc::kBadData, "two hex (or eight binary) digits per byte");
    ++got;
    r.advance(tok.size());
    r.skip_spaces();
  }
  r.skip_spaces();
  const std::string_view rest = r.rest();
  if (rest.empty()) return {};
  if (rest.front() == '\'' || rest.front() == '`') return {};  // -a ASCII column: ignored
  if (rest.starts_with("ERRORFRAME") && frame.error) {
    r.advance(std::string_view("ERRORFRAME").size());
    return expect_end(r, "end of line after ERRORFRAME");
  }
  return r.fail(CandumpErrc::kTrailingCharacters,
                frame.error ? "ERRORFRAME or end of line" : "ASCII column ('…') or end of line");
}

}  // namespace

std::expected<CandumpLine, CandumpError> parse_candump_line(std::string_view line) noexcept {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' '))
    line.remove_suffix(1);
  if (line.size() > kMaxCandumpLine)
    return std::unexpected(CandumpError{CandumpErrc::kLineTooLong, kMaxCandumpLine + 1,
                                        "a line of at most 1024 characters"});
  CandumpLine out;
  if (line.find_first_not_of(" \t") == std::string_view::npos) return out;  // kBlank
  if (line.front() == '\t') {
    out.kind = CandumpLineKind::kErrorDetails;
    return out;
  }
  if (line.starts_with("DROPCOUNT:")) {
    out.kind = CandumpLineKind::kDropCount;
    return out;
  }

  LineReader r(line);
  CandumpRecord& rec = out.record;
  r.skip_spaces();
  if (r.peek() == '(') {
    auto ts = read_timestamp(r);
    if (!ts) return std::unexpected(ts.error());
    rec.timestamp = *ts;
    r.skip_spaces();
  }
  if (r.at_end()) return r.fail(CandumpErrc::kBadInterface, "interface name or frame");

  // Either a bare frame (`123#…`) or the interface name.
  if (r.token().find('#') == std::string_view::npos) {
    const std::string_view name = r.token();
    if (name.size() > kMaxInterfaceName)
      return r.fail(CandumpErrc::kBadInterface, "interface name of at most 15 characters");
    for (std::size_t i = 0; i < name.size(); ++i) {
      const auto c = static_cast<unsigned char>(name[i]);
      if (c < 0x21 || c > 0x7E || c == '(' || c == ')' || c == '[' || c == ']')
        return r.fail(CandumpErrc::kBadInterface, "printable interface name", r.pos() + i);
    }
    rec.interface = name;
    r.advance(name.size());
    r.skip_spaces();
    if (r.at_end()) return r.fail(CandumpErrc::kBadId, "CAN id after the interface name");
  }

  if (r.token().find('#') != std::string_view::npos) {
    rec.format = CandumpFormat::kLog;
    auto frame = read_cansend_frame(r);
    if (!frame) return std::unexpected(frame.error());
    rec.frame = *frame;
    r.skip_spaces();
    if (r.token() == "R" || r.token() == "T") {  // direction, as asc2log writes it
      rec.received = r.token() == "R";
      r.advance(1);
    }
    if (auto ok = expect_end(r, "end of line (or direction R/T) after the frame"); !ok)
      return std::unexpected(ok.error());
    out.kind = CandumpLineKind::kFrame;
    return out;
  }

  if (rec.interface.empty())
    return r.fail(CandumpErrc::kBadInterface, "interface name before the CAN id");
  rec.format = CandumpFormat::kScreen;
  if (r.token() == "RX" || r.token() == "TX") {  // candump -x: "RX B E" / "TX - -"
    rec.received = r.token() == "RX";
    r.advance(2);
    r.skip_spaces();
    const char brs = r.peek();
    const char esi = r.peek(2);
    if ((brs != 'B' && brs != '-') || r.peek(1) != ' ' || (esi != 'E' && esi != '-'))
      return r.fail(CandumpErrc::kBadFdFlags, "BRS and ESI flags ('B'/'-' 'E'/'-') after RX/TX");
    rec.frame.fd_flags =
        static_cast<std::uint8_t>((brs == 'B' ? kFdFlagBrs : 0) | (esi == 'E' ? kFdFlagEsi : 0));
    r.advance(3);
    r.skip_spaces();
  }
  if (auto ok = read_screen_frame(r, rec.frame); !ok) return std::unexpected(ok.error());
  if (!rec.frame.fd) rec.frame.fd_flags = 0;
  out.kind = CandumpLineKind::kFrame;
  return out;
}

std::string format(const CandumpError& error) {
  return fmt::format("column {}: {}: expected {}", error.column, to_string(error.code),
                     error.expected);
}

void append_cansend(std::string& out, const CanFrame& frame) {
  constexpr char kHex[] = "0123456789ABCDEF";
  auto hex = [&](std::uint32_t v, int digits) {
    for (int d = digits - 1; d >= 0; --d)
      out += kHex[(v >> (4 * d)) & 0xF];
  };
  if (frame.error)
    hex((frame.id & kExtendedIdMask) | kErrFlag, 8);
  else if (frame.extended)
    hex(frame.id & kExtendedIdMask, 8);
  else
    hex(frame.id & kStandardIdMask, 3);
  out += '#';
  if (frame.remote && !frame.fd) {
    out += 'R';
    if (frame.len > 0 && frame.len <= kClassicMaxLen) out += static_cast<char>('0' + frame.len);
    return;
  }
  std::size_t len = frame.len;
  if (frame.fd) {
    out += '#';
    out += kHex[frame.fd_flags & 0xF];
    len = std::min<std::size_t>(len, kFdMaxLen);
  } else {
    len = std::min<std::size_t>(len, kClassicMaxLen);
  }
  for (std::size_t i = 0; i < len; ++i) {
    out += kHex[frame.data[i] >> 4];
    out += kHex[frame.data[i] & 0xF];
  }
}

std::string format_cansend(const CanFrame& frame) {
  std::string s;
  append_cansend(s, frame);
  return s;
}

std::string format_candump_log(const CandumpRecord& record) {
  const CandumpTimestamp ts = record.timestamp.value_or(CandumpTimestamp{});
  return fmt::format("({:010}.{:06}) {} {}", ts.seconds, ts.microseconds % 1000000,
                     record.interface.empty() ? std::string_view("any") : record.interface,
                     format_cansend(record.frame));
}

}  // namespace agw::protocol
