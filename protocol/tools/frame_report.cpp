// Text and JSON reports of decoded frames, and the layout dump of a message.
#include "protocol/tools/frame_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string_view>
#include <vector>

namespace agw::protocol {
namespace {

std::string prefix(const CandumpRecord& r) {
  std::string s;
  if (r.timestamp)
    s += fmt::format("({:010}.{:06}) ", r.timestamp->seconds, r.timestamp->microseconds);
  if (!r.interface.empty()) s += fmt::format("{} ", r.interface);
  return s + format_cansend(r.frame);
}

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

// A physical value at the resolution its scaling gives (raw 499 · 0.2 prints 99.8, not
// 99.80000000000001); float signals and unusual factors print in the shortest exact form.
std::string physical_text(const dbc::Signal& s, double v) {
  if (s.value_type != dbc::ValueType::kInteger || !std::isfinite(v)) return number(v);
  const int f = decimals(s.factor);
  const int o = decimals(s.offset);
  if (f < 0 || o < 0) return number(v);
  std::string t = fmt::format("{:.{}f}", v, std::max(f, o));
  if (t.front() == '-' && t.find_first_not_of("-0.") == std::string::npos) t.erase(0, 1);
  return t;
}

std::string hex_data(const CanFrame& f) {
  std::string s;
  for (const std::uint8_t b : f.payload())
    s += fmt::format("{:02X}", b);
  return s;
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

// Notes that follow a decoded frame.
std::vector<std::string> frame_notes(const MessageCodec& codec, const DecodedFrame& decoded,
                                     std::size_t payload_size) {
  std::vector<std::string> notes;
  for (const UnusedMuxValue& u : decoded.unused_mux_values) {
    if (codec.choice_text(u.switch_signal, static_cast<std::uint64_t>(u.value))) continue;
    notes.push_back(fmt::format("{} = {} selects no signals",
                                display_name(codec.signal(u.switch_signal)), u.value));
  }
  if (!decoded.truncated.empty()) {
    std::string names;
    for (const SignalHandle h : decoded.truncated)
      names += (names.empty() ? "" : ", ") + std::string(display_name(codec.signal(h)));
    notes.push_back(fmt::format("beyond the {}-byte payload: {}", payload_size, names));
  } else if (decoded.length_mismatch) {
    notes.push_back(fmt::format("{} bytes, the DBC says {}", payload_size, codec.message().size));
  }
  return notes;
}

}  // namespace

std::string report_text(const CandumpRecord& record, const DatabaseCodec& db) {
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
  for (const std::string& note : frame_notes(codec, *decoded, frame.payload().size()))
    out += fmt::format(" [{}]", note);
  return out;
}

nlohmann::ordered_json report_json(const CandumpRecord& record, const DatabaseCodec& db) {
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
  j["data"] = hex_data(frame);
  j["name"] = nullptr;
  if (frame.error) {
    j["error"] = "error frame";
    return j;
  }
  if (frame.remote) {
    j["remote"] = true;
    if (const MessageCodec* c = db.find(frame.id, frame.extended))
      j["name"] = std::string(display_name(c->message()));
    else
      j["error"] = "remote request for unknown id";
    return j;
  }
  const auto found = db.for_frame(frame);
  if (!found) {
    if (const auto* b = db.find_broken(frame.id, frame.extended)) {
      j["name"] = std::string(display_name(b->message));
      j["error"] = fmt::format("cannot decode: {}", to_string(b->error.code));
    } else {
      j["error"] = "unknown frame id";
    }
    return j;
  }
  const MessageCodec& codec = **found;
  j["name"] = std::string(display_name(codec.message()));
  const auto decoded = codec.decode(frame.payload(), {.allow_truncated = true});
  if (!decoded) {
    j["error"] = fmt::format("cannot decode: {}", codec.describe(decoded.error()));
    return j;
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
  const auto notes = frame_notes(codec, *decoded, frame.payload().size());
  if (!notes.empty()) j["notes"] = notes;
  return j;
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

}  // namespace agw::protocol
