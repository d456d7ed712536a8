// The object statements of phase 1: VERSION, NS_, BS_, BU_, BO_, SG_, VAL_TABLE_ and EV_ build the
// objects of the Database directly (see statement_parser.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <system_error>

#include "protocol/dbc/src/statement_parser.hpp"

namespace agw::protocol::dbc::detail {
namespace {

constexpr std::uint32_t kExtendedFlag = 0x80000000u;
constexpr std::string_view kIndependentSignalsName = "VECTOR__INDEPENDENT_SIG_MSG";
constexpr std::uint32_t kMaxStandardId = 0x7FFu;
constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFFu;
constexpr std::uint32_t kMaxMessageSize = 64;
constexpr std::string_view kNoNode = "Vector__XXX";

}  // namespace

bool StatementParser::parse_version() {
  auto version = lex_.expect_string("the version string after VERSION");
  if (!version) return false;
  database_.version = std::move(*version);
  return true;
}

bool StatementParser::parse_new_symbols() {
  if (!lex_.expect_char(':', "after NS_")) return false;
  while (true) {
    lex_.skip_space();
    if (lex_.eof() || !is_word_char(lex_.peek())) return true;
    const std::string_view word = lex_.word_here();
    const Keyword keyword = keyword_of(word);
    if (keyword == Keyword::kBs || keyword == Keyword::kBu || keyword == Keyword::kBo ||
        keyword == Keyword::kVersion || keyword == Keyword::kNs) {
      return true;
    }
    if (lex_.at_line_start()) {
      // Not indented: a symbol only if it stands alone on its line.
      const Lexer::Mark m = lex_.mark();
      lex_.read_word();
      lex_.skip_blanks();
      const bool alone = lex_.at_line_end();
      lex_.restore(m);
      if (!alone) return true;
    }
    database_.new_symbols.emplace_back(lex_.read_word());
  }
}

bool StatementParser::parse_bit_timing() {
  if (!lex_.expect_char(':', "after BS_")) return false;
  lex_.skip_blanks();
  if (!is_digit(lex_.peek()) || lex_.eof()) return true;
  const auto baudrate = lex_.expect_uint("the baud rate", UINT32_MAX);
  if (!baudrate) return false;
  database_.baudrate = static_cast<std::uint32_t>(*baudrate);
  lex_.skip_blanks();
  if (lex_.peek() != ':' || lex_.eof()) return true;
  lex_.advance();
  const auto btr1 = lex_.expect_uint("BTR1 after 'baudrate :'", UINT32_MAX);
  if (!btr1 || !lex_.expect_char(',', "between BTR1 and BTR2")) return false;
  const auto btr2 = lex_.expect_uint("BTR2", UINT32_MAX);
  if (!btr2) return false;
  database_.btr1 = static_cast<std::uint32_t>(*btr1);
  database_.btr2 = static_cast<std::uint32_t>(*btr2);
  return true;
}

bool StatementParser::parse_nodes() {
  if (!lex_.expect_char(':', "after BU_")) return false;
  while (true) {
    lex_.skip_space();
    if (lex_.eof() || !is_word_char(lex_.peek()) || lex_.keyword_here()) return true;
    const SourceLocation at = lex_.here();
    auto name = lex_.expect_name("a node name");
    if (!name) return false;
    if (!defined_names_.insert("BU_ " + *name).second) {
      sink_.quirk(at, fmt::format("node '{}' is listed twice in BU_", *name));
      continue;
    }
    database_.nodes.push_back(Node{std::move(*name), {}, {}});
  }
}

/// The id of a BO_ line; sets `id`/`extended`, or reports why it is out of range. Tolerant
/// mode reads an id that does not fit as the extended id of its low 29 bits.
bool StatementParser::message_id_from_raw(std::uint32_t raw, SourceLocation at, Message& message) {
  const std::uint32_t id = raw & ~kExtendedFlag;
  message.id = id;
  message.extended = (raw & kExtendedFlag) != 0;
  if (message.extended && id <= kMaxExtendedId) return true;
  if (!message.extended && id <= kMaxStandardId) return true;
  message.id = id & kMaxExtendedId;
  message.extended = true;
  if (id <= kMaxExtendedId) {
    sink_.quirk(at, fmt::format("message id {} (0x{:X}) is out of range for a standard frame "
                                "(at most 0x7FF) and bit 31 (extended) is not set; expected {} "
                                "for an extended frame",
                                raw, raw, raw | kExtendedFlag));
  } else {
    sink_.quirk(at, fmt::format("message id {} (0x{:X}) is out of range: an extended id has at "
                                "most 29 bits (written with bit 31: at most 2684354559, "
                                "0x9FFFFFFF){}",
                                raw, raw,
                                sink_.mode() == Mode::kTolerant
                                    ? fmt::format("; read as extended id 0x{:X}", message.id)
                                    : std::string()));
  }
  return sink_.mode() == Mode::kTolerant;
}

bool StatementParser::parse_message(SourceLocation at) {
  lex_.skip_space();
  const SourceLocation id_at = lex_.here();
  const auto raw = lex_.expect_uint("a message id after BO_", UINT32_MAX);
  if (!raw) return false;
  auto name = lex_.expect_name("a message name");
  if (!name) return false;
  if (!lex_.expect_char(':', "after the message name")) return false;
  lex_.skip_space();
  const SourceLocation size_at = lex_.here();
  const auto size = lex_.expect_uint("the message size in bytes", UINT32_MAX);
  if (!size) return false;
  if (*size > kMaxMessageSize) {
    sink_.error(size_at, fmt::format("message size {} is larger than 64 bytes (the CAN FD "
                                     "maximum)",
                                     *size));
    return false;
  }
  Message message;
  message.name = std::move(*name);
  message.size = static_cast<std::uint32_t>(*size);
  message.location = at;
  lex_.skip_blanks();
  if (!lex_.at_line_end() && is_word_char(lex_.peek())) {
    auto transmitter = lex_.expect_name("the transmitter");
    if (!transmitter) return false;
    message.transmitter = std::move(*transmitter);
  } else {
    sink_.quirk(lex_.here(), fmt::format("expected the transmitter of message '{}' (a node name "
                                         "or Vector__XXX), found {}",
                                         message.name, lex_.found()));
    message.transmitter = std::string(kNoNode);
  }
  lex_.skip_blanks();
  if (!lex_.at_line_end()) {
    lex_.error_expected("the end of the line after the transmitter");
    return false;
  }
  const auto raw_id = static_cast<std::uint32_t>(*raw);
  if (message.name == kIndependentSignalsName) {
    // CANdb++'s container of signals that belong to no frame (see model.hpp). Known by its
    // name, as cantools and CANdb++ know it: its id (3221225472, or 1073741824 without bit 31
    // in some exports) is no frame id and is kept as written.
    if (database_.independent_signals) {
      sink_.error(
          at, fmt::format("second pseudo-message {} (the first is at line {})",
                          kIndependentSignalsName, database_.independent_signals->location.line));
      return false;
    }
    message.id = raw_id & ~kExtendedFlag;
    message.extended = (raw_id & kExtendedFlag) != 0;
    database_.independent_signals = std::move(message);
    current_message_ = &*database_.independent_signals;
    return true;
  }
  if (!message_id_from_raw(raw_id, id_at, message)) return false;
  database_.messages.push_back(std::move(message));
  current_message_ = &database_.messages.back();
  return true;
}

bool StatementParser::parse_signal(SourceLocation at) {
  if (skip_signals_) return false;  // the BO_ line failed: already reported
  if (current_message_ == nullptr) {
    sink_.error(at, "SG_ outside a message (expected a BO_ line before the signals)");
    skip_signals_ = true;
    return false;
  }
  Signal signal;
  signal.location = at;
  auto name = lex_.expect_name("a signal name after SG_");
  if (!name) return false;
  signal.name = std::move(*name);
  lex_.skip_space();
  if (is_word_char(lex_.peek()) && !lex_.eof()) {
    const SourceLocation mux_at = lex_.here();
    const std::string_view mux = lex_.read_word();
    if (mux == "m") {
      // Some exporters write the multiplexor in lower case; nothing else can be meant.
      sink_.quirk(mux_at,
                  fmt::format("multiplexor indicator 'm' of signal '{}' is lower "
                              "case (expected 'M'){}",
                              signal.name, sink_.mode() == Mode::kTolerant ? "; read as 'M'" : ""));
      signal.mux_role = MuxRole::kMultiplexor;
    } else if (!parse_mux_indicator(mux, signal)) {
      sink_.error(mux_at, fmt::format("expected a multiplexer indicator (M, mN or mNM) or ':' "
                                      "after the signal name, found '{}'",
                                      mux));
      return false;
    }
  }
  if (!lex_.expect_char(':', "after the signal name")) return false;
  const auto start = lex_.expect_uint("the start bit", UINT32_MAX);
  if (!start) return false;
  if (!lex_.expect_char('|', "after start bit")) return false;
  const auto length = lex_.expect_uint("the signal length in bits", UINT32_MAX);
  if (!length) return false;
  if (!lex_.expect_char('@', "after the signal length")) return false;
  const char order = lex_.peek();
  if (lex_.eof() || (order != '0' && order != '1')) {
    lex_.error_expected("byte order 0 (Motorola) or 1 (Intel) after '@'");
    return false;
  }
  lex_.advance();
  const char sign = lex_.peek();
  if (lex_.eof() || (sign != '+' && sign != '-')) {
    lex_.error_expected("'+' (unsigned) or '-' (signed) after the byte order");
    return false;
  }
  lex_.advance();
  signal.start_bit = static_cast<std::uint32_t>(*start);
  signal.length = static_cast<std::uint32_t>(*length);
  signal.byte_order = order == '1' ? ByteOrder::kLittleEndian : ByteOrder::kBigEndian;
  signal.is_signed = sign == '-';
  if (!lex_.expect_char('(', "before the factor")) return false;
  const auto factor = lex_.expect_double("the factor");
  if (!factor || !lex_.expect_char(',', "between factor and offset")) return false;
  const auto offset = lex_.expect_double("the offset");
  if (!offset || !lex_.expect_char(')', "after the offset")) return false;
  auto range = parse_range_and_unit();
  if (!range) return false;
  signal.factor = *factor;
  signal.offset = *offset;
  signal.minimum = range->minimum;
  signal.maximum = range->maximum;
  signal.unit = std::move(range->unit);
  // Receivers: the rest of the line, separated by ',' or blanks.
  while (true) {
    lex_.skip_blanks();
    if (lex_.at_line_end()) break;
    if (lex_.peek() == ',') {
      lex_.advance();
      continue;
    }
    if (!is_word_char(lex_.peek())) {
      lex_.error_expected("a receiver name, ',' or the end of the line");
      return false;
    }
    auto receiver = lex_.expect_name("a receiver name");
    if (!receiver) return false;
    signal.receivers.push_back(std::move(*receiver));
  }
  if (signal.receivers.empty()) {
    sink_.quirk(lex_.here(), fmt::format("expected the receivers of signal '{}' (node names or "
                                         "Vector__XXX), found the end of the line",
                                         signal.name));
    signal.receivers.emplace_back(kNoNode);
  }
  current_message_->signals.push_back(std::move(signal));
  return true;
}

bool StatementParser::parse_mux_indicator(std::string_view mux, Signal& signal) {
  if (mux == "M") {
    signal.mux_role = MuxRole::kMultiplexor;
    return true;
  }
  if (mux.size() < 2 || mux.front() != 'm') return false;
  std::string_view digits = mux.substr(1);
  bool also_switch = false;
  if (digits.back() == 'M') {
    also_switch = true;
    digits.remove_suffix(1);
  }
  if (digits.empty() || !std::all_of(digits.begin(), digits.end(), is_digit)) return false;
  std::uint64_t value = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  (void)ptr;
  if (ec != std::errc{}) return false;
  signal.mux_role = also_switch ? MuxRole::kMultiplexedMultiplexor : MuxRole::kMultiplexed;
  signal.mux_value = value;
  return true;
}

std::optional<std::string> StatementParser::expect_unique_name(std::string_view keyword,
                                                               std::string_view what,
                                                               std::string_view kind) {
  lex_.skip_space();
  const SourceLocation at = lex_.here();
  auto name = lex_.expect_name(what);
  if (name && !defined_names_.insert(fmt::format("{} {}", keyword, *name)).second)
    sink_.quirk(at, fmt::format("second {} named '{}'", kind, *name));
  return name;
}

bool StatementParser::parse_value_table() {
  return terminated("VAL_TABLE_", database_.value_tables, [&](ValueTable& table) {
    auto name =
        expect_unique_name("VAL_TABLE_", "a value table name after VAL_TABLE_", "value table");
    if (!name) return false;
    table.name = std::move(*name);
    return parse_value_descriptions(table.entries);
  });
}

bool StatementParser::parse_environment_variable() {
  return terminated("EV_", database_.environment_variables, [&](EnvironmentVariable& ev) {
    auto name =
        expect_unique_name("EV_", "an environment variable name after EV_", "environment variable");
    if (!name) return false;
    ev.name = std::move(*name);
    if (!lex_.expect_char(':', "after the environment variable name")) return false;
    const auto type = lex_.expect_uint("the type 0 (integer), 1 (float) or 2 (string)", 2);
    if (!type) return false;
    ev.type = static_cast<std::uint32_t>(*type);
    auto range = parse_range_and_unit();
    if (!range) return false;
    const auto initial = lex_.expect_double("the initial value");
    if (!initial) return false;
    const auto id = lex_.expect_uint("the environment variable id", UINT32_MAX);
    if (!id) return false;
    auto access = lex_.expect_name("the access type (DUMMY_NODE_VECTORn)");
    if (!access) return false;
    ev.minimum = range->minimum;
    ev.maximum = range->maximum;
    ev.unit = std::move(range->unit);
    ev.initial_value = *initial;
    ev.id = static_cast<std::uint32_t>(*id);
    ev.access_type = std::move(*access);
    return parse_name_list(ev.access_nodes, "an access node name");
  });
}

}  // namespace agw::protocol::dbc::detail
