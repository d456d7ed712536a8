// DBC writer: the model in CANdb++'s section order, LF line breaks, numbers in their shortest
// exact decimal form (std::to_chars, read back exactly by the parser's std::from_chars).
#include "protocol/dbc/writer.hpp"

#include <fmt/format.h>

#include <array>
#include <charconv>
#include <iterator>
#include <string_view>
#include <variant>

namespace agw::protocol::dbc {
namespace {

constexpr std::string_view kNewSymbolsHeader = "NS_ :\n";

void append_string(std::string& out, std::string_view text) {
  out.push_back('"');
  for (const char c : text) {
    if (c == '"' || c == '\\') out.push_back('\\');
    out.push_back(c);
  }
  out.push_back('"');
}

/// Shortest decimal form that reads back as the same double (std::to_chars, not fmt: with
/// clang 14 and Debian's fmt 9.1, fmt::format_to(back_inserter, "{}", 87.5) writes "90").
std::string_view double_text(double value, std::array<char, 32>& buffer) {
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return {buffer.data(), static_cast<std::size_t>(result.ptr - buffer.data())};
}

void append_double(std::string& out, double value) {
  std::array<char, 32> buffer;
  out += double_text(value, buffer);
}

/// Attribute values keep their kind across a round trip: a double always shows a '.' or an
/// exponent, so that it is not read back as an integer.
void append_value(std::string& out, const AttributeValue& value) {
  if (const auto* i = std::get_if<std::int64_t>(&value)) {
    fmt::format_to(std::back_inserter(out), "{}", *i);
  } else if (const auto* d = std::get_if<double>(&value)) {
    std::array<char, 32> buffer;
    const std::string_view text = double_text(*d, buffer);
    out += text;
    if (text.find_first_of(".e") == std::string_view::npos) out += ".0";
  } else {
    append_string(out, std::get<std::string>(value));
  }
}

void append_names(std::string& out, const std::vector<std::string>& names, char separator) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out.push_back(separator);
    out += names[i];
  }
}

void append_mux(std::string& out, const Signal& signal) {
  switch (signal.mux_role) {
    case MuxRole::kNone:
      return;
    case MuxRole::kMultiplexor:
      out += " M";
      return;
    case MuxRole::kMultiplexed:
      fmt::format_to(std::back_inserter(out), " m{}", signal.mux_value);
      return;
    case MuxRole::kMultiplexedMultiplexor:
      fmt::format_to(std::back_inserter(out), " m{}M", signal.mux_value);
      return;
  }
}

void append_message(std::string& out, const Message& message) {
  fmt::format_to(std::back_inserter(out), "BO_ {} {}: {} {}\n", dbc_id(message), message.name,
                 message.size, message.transmitter);
  for (const Signal& s : message.signals) {
    out += " SG_ ";
    out += s.name;
    append_mux(out, s);
    fmt::format_to(std::back_inserter(out), " : {}|{}@{}{} (", s.start_bit, s.length,
                   s.byte_order == ByteOrder::kLittleEndian ? 1 : 0, s.is_signed ? '-' : '+');
    append_double(out, s.factor);
    out += ',';
    append_double(out, s.offset);
    out += ") [";
    append_double(out, s.minimum);
    out += '|';
    append_double(out, s.maximum);
    out += "] ";
    append_string(out, s.unit);
    out += ' ';
    append_names(out, s.receivers, ',');
    out += '\n';
  }
  out += '\n';
}

std::string_view object_prefix(AttributeObject object) {
  switch (object) {
    case AttributeObject::kNetwork:
      return "";
    case AttributeObject::kNode:
      return "BU_ ";
    case AttributeObject::kMessage:
      return "BO_ ";
    case AttributeObject::kSignal:
      return "SG_ ";
    case AttributeObject::kEnvironmentVariable:
      return "EV_ ";
    case AttributeObject::kNodeMessageRelation:
      return "BU_BO_REL_ ";
    case AttributeObject::kNodeSignalRelation:
      return "BU_SG_REL_ ";
    case AttributeObject::kNodeEnvRelation:
      return "BU_EV_REL_ ";
  }
  return "";
}

bool is_relation(AttributeObject object) {
  return object == AttributeObject::kNodeMessageRelation ||
         object == AttributeObject::kNodeSignalRelation ||
         object == AttributeObject::kNodeEnvRelation;
}

void append_definition(std::string& out, const AttributeDefinition& def) {
  out += is_relation(def.object) ? "BA_DEF_REL_ " : "BA_DEF_ ";
  out += object_prefix(def.object);
  append_string(out, def.name);
  switch (def.type) {
    case AttributeType::kInt:
    case AttributeType::kHex:
    case AttributeType::kFloat:
      out += def.type == AttributeType::kInt   ? " INT "
             : def.type == AttributeType::kHex ? " HEX "
                                               : " FLOAT ";
      append_double(out, def.minimum);
      out += ' ';
      append_double(out, def.maximum);
      break;
    case AttributeType::kString:
      out += " STRING";
      break;
    case AttributeType::kEnum:
      out += " ENUM ";
      for (std::size_t i = 0; i < def.enum_values.size(); ++i) {
        if (i > 0) out += ',';
        append_string(out, def.enum_values[i]);
      }
      break;
  }
  out += ";\n";
}

void append_attributes(std::string& out, std::string_view object,
                       const std::vector<Attribute>& attributes) {
  for (const Attribute& a : attributes) {
    out += "BA_ ";
    append_string(out, a.name);
    out += ' ';
    out += object;
    append_value(out, a.value);
    out += ";\n";
  }
}

void append_choices(std::string& out, std::string_view object,
                    const std::vector<ValueDescription>& choices) {
  if (choices.empty()) return;
  out += "VAL_ ";
  out += object;
  for (const ValueDescription& c : choices) {
    fmt::format_to(std::back_inserter(out), " {} ", c.value);
    append_string(out, c.text);
  }
  out += " ;\n";
}

}  // namespace

std::string write(const Database& db) {
  std::string out;
  out += "VERSION ";
  append_string(out, db.version);
  out += "\n\n\n";
  out += kNewSymbolsHeader;
  for (const std::string& symbol : db.new_symbols) {
    out += '\t';
    out += symbol;
    out += '\n';
  }
  out += "\nBS_:";
  if (db.baudrate) {
    fmt::format_to(std::back_inserter(out), " {}", *db.baudrate);
    if (db.btr1 && db.btr2) fmt::format_to(std::back_inserter(out), " : {},{}", *db.btr1, *db.btr2);
  }
  out += "\n\nBU_:";
  for (const Node& node : db.nodes) {
    out += ' ';
    out += node.name;
  }
  out += "\n\n";
  for (const ValueTable& table : db.value_tables) {
    out += "VAL_TABLE_ ";
    out += table.name;
    for (const ValueDescription& e : table.entries) {
      fmt::format_to(std::back_inserter(out), " {} ", e.value);
      append_string(out, e.text);
    }
    out += " ;\n";
  }
  out += '\n';

  // All frames, then the pseudo-message of independent signals (CANdb++ writes it last too).
  std::vector<const Message*> messages;
  messages.reserve(db.messages.size() + 1);
  for (const Message& m : db.messages)
    messages.push_back(&m);
  if (db.independent_signals) messages.push_back(&*db.independent_signals);

  for (const Message* m : messages)
    append_message(out, *m);
  out += '\n';
  for (const Message* m : messages) {
    if (m->extra_transmitters.empty()) continue;
    fmt::format_to(std::back_inserter(out), "BO_TX_BU_ {} : ", dbc_id(*m));
    append_names(out, m->extra_transmitters, ',');
    out += ";\n";
  }
  out += '\n';

  for (const EnvironmentVariable& ev : db.environment_variables) {
    fmt::format_to(std::back_inserter(out), "EV_ {}: {} [", ev.name, ev.type);
    append_double(out, ev.minimum);
    out += '|';
    append_double(out, ev.maximum);
    out += "] ";
    append_string(out, ev.unit);
    out += ' ';
    append_double(out, ev.initial_value);
    fmt::format_to(std::back_inserter(out), " {} {} ", ev.id, ev.access_type);
    append_names(out, ev.access_nodes, ',');
    out += ";\n";
  }
  out += '\n';

  // Comments.
  if (!db.comment.empty()) {
    out += "CM_ ";
    append_string(out, db.comment);
    out += ";\n";
  }
  for (const Node& node : db.nodes) {
    if (node.comment.empty()) continue;
    fmt::format_to(std::back_inserter(out), "CM_ BU_ {} ", node.name);
    append_string(out, node.comment);
    out += ";\n";
  }
  for (const Message* m : messages) {
    if (!m->comment.empty()) {
      fmt::format_to(std::back_inserter(out), "CM_ BO_ {} ", dbc_id(*m));
      append_string(out, m->comment);
      out += ";\n";
    }
    for (const Signal& s : m->signals) {
      if (s.comment.empty()) continue;
      fmt::format_to(std::back_inserter(out), "CM_ SG_ {} {} ", dbc_id(*m), s.name);
      append_string(out, s.comment);
      out += ";\n";
    }
  }
  for (const EnvironmentVariable& ev : db.environment_variables) {
    if (ev.comment.empty()) continue;
    fmt::format_to(std::back_inserter(out), "CM_ EV_ {} ", ev.name);
    append_string(out, ev.comment);
    out += ";\n";
  }

  // Attribute definitions and defaults.
  for (const AttributeDefinition& def : db.attribute_definitions)
    append_definition(out, def);
  for (const AttributeDefinition& def : db.attribute_definitions) {
    if (!def.default_value) continue;
    out += is_relation(def.object) ? "BA_DEF_DEF_REL_ " : "BA_DEF_DEF_ ";
    append_string(out, def.name);
    out += ' ';
    append_value(out, *def.default_value);
    out += ";\n";
  }

  // Attribute values.
  append_attributes(out, "", db.attributes);
  for (const Node& node : db.nodes) {
    append_attributes(out, fmt::format("BU_ {} ", node.name), node.attributes);
  }
  for (const Message* m : messages) {
    append_attributes(out, fmt::format("BO_ {} ", dbc_id(*m)), m->attributes);
    for (const Signal& s : m->signals) {
      append_attributes(out, fmt::format("SG_ {} {} ", dbc_id(*m), s.name), s.attributes);
    }
  }
  for (const EnvironmentVariable& ev : db.environment_variables) {
    append_attributes(out, fmt::format("EV_ {} ", ev.name), ev.attributes);
  }
  for (const RelationAttribute& r : db.relation_attributes) {
    out += "BA_REL_ ";
    append_string(out, r.name);
    const std::uint32_t raw_id = r.message_id | (r.extended ? 0x80000000u : 0u);
    switch (r.object) {
      case AttributeObject::kNodeSignalRelation:
        fmt::format_to(std::back_inserter(out), " BU_SG_REL_ {} SG_ {} {} ", r.node, raw_id,
                       r.signal_or_env);
        break;
      case AttributeObject::kNodeEnvRelation:
        fmt::format_to(std::back_inserter(out), " BU_EV_REL_ {} {} ", r.node, r.signal_or_env);
        break;
      default:
        fmt::format_to(std::back_inserter(out), " BU_BO_REL_ {} {} ", r.node, raw_id);
        break;
    }
    append_value(out, r.value);
    out += ";\n";
  }

  // Value descriptions.
  for (const Message* m : messages) {
    for (const Signal& s : m->signals) {
      append_choices(out, fmt::format("{} {}", dbc_id(*m), s.name), s.choices);
    }
  }
  for (const EnvironmentVariable& ev : db.environment_variables) {
    append_choices(out, ev.name, ev.choices);
  }

  // Signal groups, float types, extended multiplexing.
  for (const SignalGroup& g : db.signal_groups) {
    fmt::format_to(std::back_inserter(out),
                   "SIG_GROUP_ {} {} {} :", g.message_id | (g.extended ? 0x80000000u : 0u), g.name,
                   g.repetitions);
    for (const std::string& name : g.signal_names) {
      out += ' ';
      out += name;
    }
    out += ";\n";
  }
  for (const Message* m : messages) {
    for (const Signal& s : m->signals) {
      if (s.value_type == ValueType::kInteger) continue;
      fmt::format_to(std::back_inserter(out), "SIG_VALTYPE_ {} {} : {};\n", dbc_id(*m), s.name,
                     s.value_type == ValueType::kFloat32 ? 1 : 2);
    }
  }
  for (const Message* m : messages) {
    for (const Signal& s : m->signals) {
      for (const ExtendedMux& mux : s.extended_mux) {
        fmt::format_to(std::back_inserter(out), "SG_MUL_VAL_ {} {} {} ", dbc_id(*m), s.name,
                       mux.switch_name);
        for (std::size_t i = 0; i < mux.ranges.size(); ++i) {
          if (i > 0) out += ", ";
          fmt::format_to(std::back_inserter(out), "{}-{}", mux.ranges[i].low, mux.ranges[i].high);
        }
        out += ";\n";
      }
    }
  }
  return out;
}

}  // namespace agw::protocol::dbc
