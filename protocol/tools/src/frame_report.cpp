// Text and JSON reports of decoded frames (FrameFormatter), and the layout dump of a message.
#include "protocol/tools/frame_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <string_view>
#include <unordered_set>
#include <vector>

namespace agw::protocol::tools {
namespace {

std::string number(double v) {
  return fmt::format("{}", v);
}

// Decimal places of a factor or offset as written ("0.01" → 2), 0 for integers; -1 when the
// shortest form is not a plain decimal (exponent form, or more than 12 places).
int decimals(double v) {
  const std::string s = number(v);
  if (s.find_first_of("eEn") != std::string::npos) return -1;
  const auto dot = s.find('.');
  const int d = dot == std::string::npos ? 0 : static_cast<int>(s.size() - dot - 1);
  return d > 12 ? -1 : d;
}

void append_uint(std::string& out, std::uint64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_int(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_hex(std::string& out, std::uint32_t v) {
  char buf[16];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, 16);
  for (const char* c = buf; c != r.ptr; ++c)
    out += static_cast<char>(*c >= 'a' ? *c - 'a' + 'A' : *c);
}

/// `width` digits with leading zeros (candump's %010lld / %06ld).
void append_padded(std::string& out, std::uint64_t v, std::size_t width) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  const auto digits = static_cast<std::size_t>(r.ptr - buf);
  if (digits < width) out.append(width - digits, '0');
  out.append(buf, r.ptr);
}

/// A JSON number exactly as nlohmann-json writes it (its own shortest-digits conversion, used
/// directly so that the output stays what `dbc-tool decode --json` always wrote).
void append_json_number(std::string& out, double v) {
  char buf[64];
  char* end = nlohmann::detail::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, end);
}

/// A JSON string as nlohmann-json's dump() writes it (UTF-8 kept, control characters escaped).
void append_json_string(std::string& out, std::string_view s) {
  constexpr char kHex[] = "0123456789abcdef";
  out += '"';
  std::size_t run = 0;  // start of the bytes that need no escape
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c != '"' && c != '\\') continue;
    out.append(s.data() + run, i - run);
    run = i + 1;
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        out += "\\u00";
        out += kHex[c >> 4];
        out += kHex[c & 0xF];
    }
  }
  out.append(s.data() + run, s.size() - run);
  out += '"';
}

const dbc::AttributeValue* find_attribute(const std::vector<dbc::Attribute>& attributes,
                                          std::string_view name) {
  for (const dbc::Attribute& a : attributes)
    if (a.name == name) return &a.value;
  return nullptr;
}

const dbc::AttributeDefinition* find_definition(const dbc::Database& db, std::string_view name) {
  for (const dbc::AttributeDefinition& d : db.attribute_definitions)
    if (d.name == name && d.object == dbc::AttributeObject::kMessage) return &d;
  return nullptr;
}

// A message attribute, or its BA_DEF_DEF_ default.
std::optional<dbc::AttributeValue> message_attribute(const dbc::Message& m, const dbc::Database& db,
                                                     std::string_view name) {
  if (const auto* v = find_attribute(m.attributes, name)) return *v;
  if (const auto* d = find_definition(db, name); d && d->default_value) return *d->default_value;
  return std::nullopt;
}

std::string attribute_text(const dbc::AttributeValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) return number(*d);
  return std::get<std::string>(v);
}

}  // namespace

// ============================================================================================
// FrameFormatter
// ============================================================================================

FrameFormatter::FrameFormatter(const DatabaseCodec& db) : db_(db) {
  messages_.reserve(db.messages().size());
  for (const MessageCodec& codec : db.messages()) {
    MessageText m;
    m.name = display_name(codec.message());
    std::unordered_set<std::string_view> seen;
    for (const dbc::Signal& s : codec.message().signals) {
      SignalText t;
      t.name = display_name(s);
      t.json_name = nlohmann::json(std::string(t.name)).dump();
      if (!s.unit.empty()) t.unit_suffix = " " + s.unit;
      // Values at the resolution their scaling gives (raw 499 · 0.2 prints 99.8, not
      // 99.80000000000001); float signals and unusual factors in the shortest exact form.
      const int f = decimals(s.factor);
      const int o = decimals(s.offset);
      t.decimals = s.value_type != dbc::ValueType::kInteger || f < 0 || o < 0 ? -1 : std::max(f, o);
      m.duplicate_names = m.duplicate_names || !seen.insert(display_name(s)).second;
      m.signals.push_back(std::move(t));
    }
    messages_.push_back(std::move(m));
  }
  frame_.reserve(db.max_signal_count());
}

const FrameFormatter::MessageText& FrameFormatter::text_of(const MessageCodec& codec) const {
  return messages_[static_cast<std::size_t>(&codec - db_.messages().data())];
}

void FrameFormatter::append_physical(std::string& out, const SignalText& t, double v) {
  if (t.decimals < 0 || !std::isfinite(v)) {
    fmt::format_to(std::back_inserter(out), "{}", v);
    return;
  }
  char buf[400];  // fixed notation of any finite double with ≤ 12 decimals
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, t.decimals);
  const char* begin = buf;
  // "-0.00" prints as "0.00": a negative value that rounds to zero.
  if (*begin == '-' && std::all_of(begin + 1, static_cast<const char*>(r.ptr),
                                   [](char c) { return c == '0' || c == '.'; }))
    ++begin;
  out.append(begin, static_cast<std::size_t>(r.ptr - begin));
}

void FrameFormatter::append_prefix(std::string& out, const CandumpRecord& r) {
  if (r.timestamp) {
    out += '(';
    append_padded(out, static_cast<std::uint64_t>(r.timestamp->seconds), 10);
    out += '.';
    append_padded(out, r.timestamp->microseconds, 6);
    out += ") ";
  }
  if (!r.interface.empty()) {
    out += r.interface;
    out += ' ';
  }
  append_cansend(out, r.frame);
}

template <typename Sink>
void FrameFormatter::visit_notes(const MessageCodec& codec, const MessageText& text,
                                 std::size_t payload_size, Sink&& sink) {
  std::string& note = note_;
  for (const UnusedMuxValue& u : frame_.unused_mux_values) {
    if (codec.choice_text(u.switch_signal, static_cast<std::uint64_t>(u.value))) continue;
    note.clear();
    note += text.signals[u.switch_signal.index()].name;
    note += " = ";
    append_int(note, u.value);
    note += " selects no signals";
    sink(std::string_view(note));
  }
  if (!frame_.truncated.empty()) {
    note.clear();
    note += "beyond the ";
    append_uint(note, payload_size);
    note += "-byte payload: ";
    bool first = true;
    for (const SignalHandle h : frame_.truncated) {
      if (!first) note += ", ";
      first = false;
      note += text.signals[h.index()].name;
    }
    sink(std::string_view(note));
  } else if (frame_.length_mismatch) {
    note.clear();
    append_uint(note, payload_size);
    note += " bytes, the DBC says ";
    append_uint(note, codec.message().size);
    sink(std::string_view(note));
  }
}

void FrameFormatter::append_text(std::string& out, const CandumpRecord& record) {
  const CanFrame& frame = record.frame;
  append_prefix(out, record);
  out += " :: ";
  if (frame.error) {
    out += "error frame (class 0x";
    append_hex(out, frame.id);
    out += ')';
    return;
  }
  if (frame.remote) {
    if (const MessageCodec* c = db_.find(frame.id, frame.extended)) {
      out += text_of(*c).name;
      out += ": remote request";
    } else {
      out += "remote request for unknown id 0x";
      append_hex(out, frame.id);
    }
    return;
  }
  const auto found = db_.for_frame(frame);
  if (!found) {
    if (const auto* b = db_.find_broken(frame.id, frame.extended)) {
      out += display_name(b->message);
      out += ": cannot decode: ";
      out += to_string(b->error.code);
    } else {
      out += "unknown frame id 0x";
      append_hex(out, frame.id);
      if (frame.extended) out += " (extended)";
    }
    return;
  }
  const MessageCodec& codec = **found;
  const MessageText& text = text_of(codec);
  out += text.name;
  const auto decoded = codec.decode(frame.payload(), frame_, {.allow_truncated = true});
  if (!decoded) {
    out += ": cannot decode: ";
    out += codec.describe(decoded.error());
    return;
  }
  out += '(';
  bool first = true;
  for (const DecodedSignal& s : frame_.signals) {
    const SignalText& t = text.signals[s.handle.index()];
    if (!first) out += ", ";
    first = false;
    out += t.name;
    out += ": ";
    if (s.choice) {
      out += '\'';
      out += *s.choice;
      out += '\'';
    } else {
      append_physical(out, t, s.physical);
      out += t.unit_suffix;
    }
  }
  out += ')';
  visit_notes(codec, text, frame.payload().size(), [&](std::string_view note) {
    out += " [";
    out += note;
    out += ']';
  });
}

void FrameFormatter::append_json(std::string& out, const CandumpRecord& record) {
  const CanFrame& frame = record.frame;
  out += "{\"time\":";
  if (record.timestamp)
    append_json_number(out, static_cast<double>(record.timestamp->seconds) +
                                record.timestamp->microseconds * 1e-6);
  else
    out += "null";
  out += ",\"interface\":";
  if (record.interface.empty())
    out += "null";
  else
    append_json_string(out, record.interface);
  out += ",\"id\":";
  append_uint(out, frame.id);
  out += frame.extended ? ",\"extended\":true" : ",\"extended\":false";
  if (frame.fd) out += ",\"fd\":true";
  out += ",\"data\":\"";
  constexpr char kHex[] = "0123456789ABCDEF";
  for (const std::uint8_t b : frame.payload()) {
    out += kHex[b >> 4];
    out += kHex[b & 0xF];
  }
  out += "\",\"name\":";
  if (frame.error) {
    out += "null,\"error\":\"error frame\"}";
    return;
  }
  if (frame.remote) {
    if (const MessageCodec* c = db_.find(frame.id, frame.extended)) {
      append_json_string(out, text_of(*c).name);
      out += ",\"remote\":true}";
    } else {
      out += "null,\"remote\":true,\"error\":\"remote request for unknown id\"}";
    }
    return;
  }
  const auto found = db_.for_frame(frame);
  if (!found) {
    if (const auto* b = db_.find_broken(frame.id, frame.extended)) {
      append_json_string(out, display_name(b->message));
      out += ",\"error\":";
      append_json_string(out, fmt::format("cannot decode: {}", to_string(b->error.code)));
      out += '}';
    } else {
      out += "null,\"error\":\"unknown frame id\"}";
    }
    return;
  }
  const MessageCodec& codec = **found;
  const MessageText& text = text_of(codec);
  append_json_string(out, text.name);
  const auto decoded = codec.decode(frame.payload(), frame_, {.allow_truncated = true});
  if (!decoded) {
    out += ",\"error\":";
    append_json_string(out, fmt::format("cannot decode: {}", codec.describe(decoded.error())));
    out += '}';
    return;
  }
  if (text.duplicate_names) {
    // Two signals shown under one name: an object keeps one key (the last value, at the first
    // key's place), as nlohmann-json's object does. Rare: built the slow way.
    append_signals_with_duplicate_names(out, codec, text, frame.payload().size());
    return;
  }
  out += ",\"signals\":{";
  bool any_choice = false;
  bool any_non_finite = false;
  for (std::size_t k = 0; k < frame_.signals.size(); ++k) {
    const DecodedSignal& s = frame_.signals[k];
    if (k) out += ',';
    out += text.signals[s.handle.index()].json_name;
    out += ':';
    if (std::isfinite(s.physical)) {
      append_json_number(out, s.physical);
    } else {
      out += "null";
      any_non_finite = true;
    }
    any_choice = any_choice || s.choice;
  }
  out += '}';
  if (any_choice) {
    out += ",\"choices\":{";
    bool first = true;
    for (const DecodedSignal& s : frame_.signals) {
      if (!s.choice) continue;
      if (!first) out += ',';
      first = false;
      out += text.signals[s.handle.index()].json_name;
      out += ':';
      append_json_string(out, *s.choice);
    }
    out += '}';
  }
  if (any_non_finite) {
    out += ",\"non_finite\":{";
    bool first = true;
    for (const DecodedSignal& s : frame_.signals) {
      if (std::isfinite(s.physical)) continue;
      if (!first) out += ',';
      first = false;
      out += text.signals[s.handle.index()].json_name;
      out += std::isnan(s.physical) ? ":\"nan\"" : (s.physical < 0 ? ":\"-inf\"" : ":\"inf\"");
    }
    out += '}';
  }
  append_json_notes(out, codec, text, frame.payload().size());
  out += '}';
}

void FrameFormatter::append_json_notes(std::string& out, const MessageCodec& codec,
                                       const MessageText& text, std::size_t payload_size) {
  bool first = true;
  visit_notes(codec, text, payload_size, [&](std::string_view note) {
    out += first ? ",\"notes\":[" : ",";
    first = false;
    append_json_string(out, note);
  });
  if (!first) out += ']';
}

void FrameFormatter::append_signals_with_duplicate_names(std::string& out,
                                                         const MessageCodec& codec,
                                                         const MessageText& text,
                                                         std::size_t payload_size) {
  using json = nlohmann::ordered_json;
  json signals = json::object();
  json choices = json::object();
  json non_finite = json::object();
  for (const DecodedSignal& s : frame_.signals) {
    const std::string& n = text.signals[s.handle.index()].name;
    if (std::isfinite(s.physical)) {
      signals[n] = s.physical;
    } else {
      signals[n] = nullptr;
      non_finite[n] = std::isnan(s.physical) ? "nan" : (s.physical < 0 ? "-inf" : "inf");
    }
    if (s.choice) choices[n] = *s.choice;
  }
  out += ",\"signals\":";
  out += signals.dump();
  if (!choices.empty()) out += ",\"choices\":" + choices.dump();
  if (!non_finite.empty()) out += ",\"non_finite\":" + non_finite.dump();
  append_json_notes(out, codec, text, payload_size);
  out += '}';
}

bool is_fd_message(const dbc::Message& message, const dbc::Database& db) {
  if (message.size > kClassicMaxLen) return true;
  const auto v = message_attribute(message, db, "VFrameFormat");
  if (!v) return false;
  if (const auto* s = std::get_if<std::string>(&*v)) return s->ends_with("CAN_FD");
  const auto* d = find_definition(db, "VFrameFormat");
  const auto* i = std::get_if<std::int64_t>(&*v);
  if (!d || !i || *i < 0 || static_cast<std::size_t>(*i) >= d->enum_values.size()) return false;
  return d->enum_values[static_cast<std::size_t>(*i)].ends_with("CAN_FD");
}

// ============================================================================================
// dump
// ============================================================================================

namespace {

constexpr std::string_view kKeys = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";

char key_of(std::size_t index) {
  return index < kKeys.size() ? kKeys[index] : '*';
}

std::string mux_text(const dbc::Signal& s) {
  std::string t;
  switch (s.mux_role) {
    case dbc::MuxRole::kNone:
      break;
    case dbc::MuxRole::kMultiplexor:
      t = "M";
      break;
    case dbc::MuxRole::kMultiplexed:
      t = fmt::format("m{}", s.mux_value);
      break;
    case dbc::MuxRole::kMultiplexedMultiplexor:
      t = fmt::format("m{}M", s.mux_value);
      break;
  }
  for (const dbc::ExtendedMux& e : s.extended_mux) {
    std::string ranges;
    for (const dbc::MuxRange& r : e.ranges)
      ranges += (ranges.empty() ? "" : ",") +
                (r.low == r.high ? fmt::format("{}", r.low) : fmt::format("{}-{}", r.low, r.high));
    t += fmt::format(" when {} in {}", e.switch_name, ranges);
  }
  return t;
}

// Signals in one table: the always-present ones, plus one multiplexer branch.
struct Group {
  std::string title;
  std::vector<std::size_t> members;
};

std::vector<Group> layout_groups(const MessageCodec& codec) {
  const auto& signals = codec.message().signals;
  // A branch is identified by its switch chain: signals whose activation conditions are equal.
  auto condition = [&](std::size_t i) {
    const dbc::Signal& s = signals[i];
    const bool muxed = s.mux_role == dbc::MuxRole::kMultiplexed ||
                       s.mux_role == dbc::MuxRole::kMultiplexedMultiplexor ||
                       (s.mux_role == dbc::MuxRole::kMultiplexor && !s.extended_mux.empty());
    if (!muxed) return std::string();
    if (!s.extended_mux.empty()) {
      std::string c;
      for (const dbc::ExtendedMux& e : s.extended_mux) {
        c += e.switch_name + " =";
        for (const dbc::MuxRange& r : e.ranges)
          c += r.low == r.high ? fmt::format(" {}", r.low) : fmt::format(" {}-{}", r.low, r.high);
      }
      return c;
    }
    for (const dbc::Signal& sw : signals)
      if (sw.mux_role == dbc::MuxRole::kMultiplexor && sw.extended_mux.empty())
        return fmt::format("{} = {}", sw.name, s.mux_value);
    return fmt::format("? = {}", s.mux_value);
  };
  std::vector<std::size_t> base;
  std::map<std::string, std::vector<std::size_t>> branches;
  std::vector<std::string> order;
  for (std::size_t i = 0; i < signals.size(); ++i) {
    const std::string c = condition(i);
    if (c.empty()) {
      base.push_back(i);
      continue;
    }
    if (!branches.contains(c)) order.push_back(c);
    branches[c].push_back(i);
  }
  std::vector<Group> groups;
  if (order.empty()) {
    groups.push_back({"", base});
    return groups;
  }
  for (const std::string& c : order) {
    Group g{"when " + c, base};
    // Cascaded: a branch of a switched switch also shows that switch.
    for (std::size_t j = 0; j < signals.size(); ++j)
      if (signals[j].mux_role != dbc::MuxRole::kNone && c.starts_with(signals[j].name + " =") &&
          std::find(g.members.begin(), g.members.end(), j) == g.members.end())
        g.members.push_back(j);
    for (const std::size_t i : branches[c])
      if (std::find(g.members.begin(), g.members.end(), i) == g.members.end())
        g.members.push_back(i);
    std::sort(g.members.begin(), g.members.end());
    groups.push_back(std::move(g));
  }
  return groups;
}

void render_table(std::string& out, const MessageCodec& codec,
                  const std::vector<std::size_t>& members) {
  const std::size_t size = codec.message().size;
  std::size_t rows = size;
  // cells[bit] = (key, MSB?, LSB?, conflict?)
  struct Cell {
    char key = ' ';
    bool msb = false;
    bool lsb = false;
  };
  std::vector<Cell> cells(8 * 64);
  for (const std::size_t i : members) {
    const auto bits = codec.signal_bits(codec.handle_at(i));
    for (std::size_t k = 0; k < bits.size(); ++k) {
      Cell& c = cells[bits[k]];
      c.key = c.key == ' ' ? key_of(i) : '#';
      c.msb = c.msb || k == 0;
      c.lsb = c.lsb || k + 1 == bits.size();
      rows = std::max<std::size_t>(rows, bits[k] / 8 + 1);
    }
  }
  out += "              Bit  7   6   5   4   3   2   1   0\n";
  std::string line = "                 +";
  for (int b = 0; b < 8; ++b)
    line += "---+";
  out += line + "\n";
  for (std::size_t byte = 0; byte < rows; ++byte) {
    out += fmt::format("         Byte {:>2} |", byte);
    for (int bit = 7; bit >= 0; --bit) {
      const Cell& c = cells[byte * 8 + static_cast<std::size_t>(bit)];
      out += c.key == ' ' ? std::string("   ")
                          : fmt::format("{}{}{}", c.msb ? '<' : ' ', c.key, c.lsb ? 'x' : ' ');
      out += '|';
    }
    out += byte >= size ? "  (beyond the message size)\n" : "\n";
    out += line + "\n";
  }
}

}  // namespace

std::string dump_message(const MessageCodec& codec, const dbc::Database& db) {
  const dbc::Message& m = codec.message();
  std::string out;
  out += fmt::format("{}: id 0x{:X} ({}), {}{}, {} bytes", display_name(m), m.id, m.id,
                     m.extended ? "extended" : "standard", is_fd_message(m, db) ? ", CAN FD" : "",
                     m.size);
  std::string senders = m.transmitter;
  for (const std::string& t : m.extra_transmitters)
    senders += ", " + t;
  out += fmt::format(", sender {}", senders.empty() ? "-" : senders);
  if (const auto cycle = message_attribute(m, db, "GenMsgCycleTime")) {
    const std::string t = attribute_text(*cycle);
    if (t != "0") out += fmt::format(", cycle {} ms", t);
  }
  out += "\n";
  if (!m.comment.empty()) out += fmt::format("  {}\n", m.comment);

  for (const Group& g : layout_groups(codec)) {
    out += "\n";
    if (!g.title.empty()) out += fmt::format("  Layout {}:\n", g.title);
    render_table(out, codec, g.members);
  }
  out += "\n  Signals (<: most significant bit, x: least significant bit, #: shared bit):\n";
  std::size_t width = 4;
  for (const dbc::Signal& s : m.signals)
    width = std::max(width, display_name(s).size());
  for (std::size_t i = 0; i < m.signals.size(); ++i) {
    const dbc::Signal& s = m.signals[i];
    const std::string type = s.value_type == dbc::ValueType::kFloat32   ? " float32"
                             : s.value_type == dbc::ValueType::kFloat64 ? " float64"
                                                                        : "";
    const bool no_range = s.minimum == 0.0 && s.maximum == 0.0;
    const std::string layout = fmt::format(
        "{}|{}@{}{}", s.start_bit, s.length,
        s.byte_order == dbc::ByteOrder::kLittleEndian ? "1" : "0", s.is_signed ? "-" : "+");
    std::string line = fmt::format(
        "    {}  {:<{}}  {:<10} {:<8} {:<8} {:<7}  ({},{})  {}  {}", key_of(i), display_name(s),
        width, layout, s.byte_order == dbc::ByteOrder::kLittleEndian ? "Intel" : "Motorola",
        s.is_signed ? "signed" : "unsigned", type.empty() ? "integer" : type.substr(1),
        number(s.factor), number(s.offset),
        no_range ? std::string("[-]")
                 : fmt::format("[{}|{}]", number(s.minimum), number(s.maximum)),
        s.unit.empty() ? "-" : s.unit);
    const std::string mux = mux_text(s);
    if (!mux.empty()) line += "  " + mux;
    out += line + "\n";
  }
  bool any_choices = false;
  for (const dbc::Signal& s : m.signals) {
    if (s.choices.empty()) continue;
    if (!any_choices) out += "\n  Choices:\n";
    any_choices = true;
    out += fmt::format("    {}\n", display_name(s));
    for (const dbc::ValueDescription& v : s.choices)
      out += fmt::format("      {:>6} {}\n", v.value, v.text);
  }
  return out;
}

}  // namespace agw::protocol::tools
