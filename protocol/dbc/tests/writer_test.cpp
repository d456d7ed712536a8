// dbc::write: its output for fixed inputs, and the property parse(write(db)) == db for random
// models (random layouts, names, strings with quotes/backslashes/line breaks/UTF-8, numbers of
// every magnitude, all attribute kinds, multiplexing, extended ids).
#include "protocol/dbc/writer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "protocol/dbc/parser.hpp"

namespace agw::protocol::dbc {
namespace {

std::string all(const ParseResult& r) {
  std::string s;
  for (const Diagnostic& d : r.diagnostics)
    s += format(d) + "\n";
  return s;
}

TEST(Write, SignalLineAndExtendedIdInCanonicalForm) {
  Database db;
  Message m;
  m.id = 0x123;
  m.extended = true;
  m.name = "Msg";
  m.size = 8;
  m.transmitter = "Ecu";
  Signal s;
  s.name = "Sig";
  s.start_bit = 7;
  s.length = 12;
  s.byte_order = ByteOrder::kBigEndian;
  s.is_signed = true;
  s.factor = 0.1;
  s.offset = -40;
  s.minimum = -40;
  s.maximum = 369.5;
  s.unit = "say \"C\"";
  s.receivers = {"A", "B"};
  s.mux_role = MuxRole::kMultiplexedMultiplexor;
  s.mux_value = 3;
  m.signals.push_back(s);
  db.messages.push_back(m);
  const std::string text = write(db);
  EXPECT_NE(text.find("BO_ 2147483939 Msg: 8 Ecu\n"
                      " SG_ Sig m3M : 7|12@0- (0.1,-40) [-40|369.5] \"say \\\"C\\\"\" A,B\n"),
            std::string::npos)
      << text;
}

TEST(Write, AttributeDoublesStayDoubles) {
  Database db;
  db.attributes.push_back({"X", 5.0});  // no definition: the written form decides the kind
  db.attributes.push_back({"Y", std::int64_t{5}});
  const std::string text = write(db);
  EXPECT_NE(text.find("BA_ \"X\" 5.0;"), std::string::npos) << text;
  EXPECT_NE(text.find("BA_ \"Y\" 5;"), std::string::npos) << text;
  const ParseResult r = parse(text, {Mode::kTolerant, "w.dbc", {}});
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_EQ(r.database->attributes, db.attributes);
}

// ---- property: random models round-trip -----------------------------------------------------

class ModelGenerator {
 public:
  explicit ModelGenerator(std::uint32_t seed) : rng_(seed) {}

  Database make() {
    Database db;
    db.version = text();
    if (coin()) db.new_symbols = {"NS_DESC_", "CM_", "BA_DEF_", "BA_", "VAL_", "SG_MUL_VAL_"};
    if (coin()) {
      db.baudrate = uniform(0, 1000000);
      if (coin()) {
        db.btr1 = uniform(0, 255);
        db.btr2 = uniform(0, 255);
      }
    }
    const int nodes = uniform(0, 4);
    for (int i = 0; i < nodes; ++i) {
      db.nodes.push_back({name("Node", i), coin() ? text() : "", {}});
    }
    for (int i = 0, n = uniform(0, 2); i < n; ++i) {
      db.value_tables.push_back({name("Table", i), choices()});
    }
    define_attributes(db);
    for (Node& node : db.nodes) {
      if (coin()) node.attributes.push_back({"NodeInt", std::int64_t{uniform(0, 100)}});
    }
    const int messages = uniform(0, 6);
    for (int i = 0; i < messages; ++i)
      db.messages.push_back(message(db, i));
    if (coin()) {
      db.comment = text();
      db.attributes.push_back({"NetString", text()});
    }
    for (int i = 0, n = uniform(0, 2); i < n; ++i) {
      EnvironmentVariable ev;
      ev.name = name("Env", i);
      ev.type = static_cast<std::uint32_t>(uniform(0, 2));
      ev.minimum = number();
      ev.maximum = number();
      ev.unit = text();
      ev.initial_value = number();
      ev.id = static_cast<std::uint32_t>(uniform(0, 1000));
      ev.access_type = "DUMMY_NODE_VECTOR" + std::to_string(uniform(0, 3));
      if (!db.nodes.empty()) ev.access_nodes.push_back(db.nodes[0].name);
      ev.comment = coin() ? text() : "";
      ev.choices = coin() ? choices() : std::vector<ValueDescription>{};
      if (coin()) ev.attributes.push_back({"EnvFloat", number()});
      db.environment_variables.push_back(ev);
    }
    for (const Message& m : db.messages) {
      if (m.signals.empty() || !coin()) continue;
      db.signal_groups.push_back(
          {m.id, m.extended, "Group_" + m.name, 1, {m.signals.front().name}});
      if (!db.nodes.empty()) {
        db.relation_attributes.push_back({AttributeObject::kNodeSignalRelation, "RelSig",
                                          db.nodes[0].name, m.id, m.extended,
                                          m.signals.front().name, std::int64_t{uniform(0, 65535)}});
        db.relation_attributes.push_back({AttributeObject::kNodeMessageRelation, "RelMsg",
                                          db.nodes[0].name, m.id, m.extended, "", text()});
      }
    }
    if (coin()) {
      Message independent;
      independent.id = 0x40000000;
      independent.extended = true;
      independent.name = "VECTOR__INDEPENDENT_SIG_MSG";
      independent.transmitter = "Vector__XXX";
      independent.signals.push_back(plain_signal("Loose", 0, 8));
      db.independent_signals = independent;
    }
    return db;
  }

 private:
  int uniform(int low, int high) { return std::uniform_int_distribution<int>(low, high)(rng_); }
  bool coin() { return uniform(0, 1) == 1; }

  static std::string name(const char* prefix, int i) { return prefix + std::to_string(i); }

  /// Valid UTF-8 with the characters that need care in a DBC string.
  std::string text() {
    static const std::vector<std::string> pieces = {
        "a",      "Z", " ",  "\"",   "\\", "\n", "\u00B0", "\u20AC",
        "\u00FC", ";", "//", "BO_ ", "0",  "\t", "\\\"",   "x\\"};
    std::string s;
    for (int i = 0, n = uniform(0, 8); i < n; ++i)
      s += pieces[uniform(0, pieces.size() - 1)];
    return s;
  }

  /// Finite doubles of every magnitude, both signs, some integral.
  double number() {
    switch (uniform(0, 3)) {
      case 0:
        return uniform(-1000, 1000);
      case 1:
        return std::uniform_real_distribution<double>(-1.0, 1.0)(rng_);
      case 2:
        return std::ldexp(std::uniform_real_distribution<double>(-1.0, 1.0)(rng_),
                          uniform(-300, 300));
      default:
        return uniform(-5, 5) * 0.1;
    }
  }

  std::vector<ValueDescription> choices() {
    std::vector<ValueDescription> out;
    for (int i = 0, n = uniform(1, 4); i < n; ++i) {
      out.push_back({static_cast<std::int64_t>(uniform(-3, 3)) * 1000000007LL + i, text()});
    }
    return out;
  }

  static Signal plain_signal(std::string signal_name, std::uint32_t start, std::uint32_t length) {
    Signal s;
    s.name = std::move(signal_name);
    s.start_bit = start;
    s.length = length;
    s.receivers = {"Vector__XXX"};
    return s;
  }

  void define_attributes(Database& db) {
    db.attribute_definitions = {
        {AttributeObject::kNetwork, "NetString", AttributeType::kString, 0, 0, {}, std::nullopt},
        {AttributeObject::kNode,
         "NodeInt",
         AttributeType::kInt,
         0,
         100,
         {},
         AttributeValue{std::int64_t{0}}},
        {AttributeObject::kMessage,
         "MsgEnum",
         AttributeType::kEnum,
         0,
         0,
         {"A", "B", "C"},
         AttributeValue{std::string("A")}},
        {AttributeObject::kMessage, "MsgHex", AttributeType::kHex, 0, 4095, {}, std::nullopt},
        {AttributeObject::kSignal,
         "SigFloat",
         AttributeType::kFloat,
         -1e300,
         1e300,
         {},
         AttributeValue{0.5}},
        {AttributeObject::kEnvironmentVariable,
         "EnvFloat",
         AttributeType::kFloat,
         0,
         1,
         {},
         std::nullopt},
        {AttributeObject::kNodeSignalRelation,
         "RelSig",
         AttributeType::kInt,
         0,
         65535,
         {},
         AttributeValue{std::int64_t{7}}},
        {AttributeObject::kNodeMessageRelation,
         "RelMsg",
         AttributeType::kString,
         0,
         0,
         {},
         std::nullopt},
    };
    (void)db;
  }

  Message message(const Database& db, int index) {
    Message m;
    m.extended = coin();
    m.id = m.extended ? static_cast<std::uint32_t>(uniform(0, 0x1FFFFFFF))
                      : static_cast<std::uint32_t>(uniform(0, 0x7FF));
    m.id = (m.id & ~0xFFu) | static_cast<std::uint32_t>(index);  // unique
    m.name = name("Message", index);
    static constexpr std::uint32_t kSizes[] = {0, 1,  2,  3,  4,  5,  6,  7,
                                               8, 12, 16, 20, 24, 32, 48, 64};
    m.size = kSizes[uniform(0, 15)];
    m.transmitter = db.nodes.empty() || coin() ? "Vector__XXX" : db.nodes[0].name;
    if (!db.nodes.empty() && coin()) m.extra_transmitters.push_back(db.nodes.back().name);
    m.comment = coin() ? text() : "";
    if (coin()) m.attributes.push_back({"MsgEnum", std::int64_t{uniform(0, 2)}});
    if (coin()) m.attributes.push_back({"MsgHex", std::int64_t{uniform(0, 4095)}});
    const bool multiplexed = coin();
    for (int i = 0, n = uniform(0, 6); i < n; ++i) {
      Signal s;
      s.name = name("Signal", i);
      s.byte_order = coin() ? ByteOrder::kLittleEndian : ByteOrder::kBigEndian;
      const int kind = uniform(0, 5);
      s.value_type = kind == 0   ? ValueType::kFloat32
                     : kind == 1 ? ValueType::kFloat64
                                 : ValueType::kInteger;
      s.length = s.value_type == ValueType::kFloat32   ? 32
                 : s.value_type == ValueType::kFloat64 ? 64
                                                       : static_cast<std::uint32_t>(uniform(1, 64));
      // Anywhere in a 64-byte frame (tolerant mode: overlaps and misfits are warnings).
      if (s.byte_order == ByteOrder::kLittleEndian) {
        s.start_bit = static_cast<std::uint32_t>(uniform(0, 512 - static_cast<int>(s.length)));
      } else {
        const int linear = uniform(0, 512 - static_cast<int>(s.length));
        s.start_bit = static_cast<std::uint32_t>(8 * (linear / 8) + 7 - linear % 8);
      }
      s.is_signed = coin();
      s.factor = number();
      if (s.factor == 0.0) s.factor = 1.0;
      s.offset = number();
      s.minimum = number();
      s.maximum = number();
      s.unit = text();
      s.receivers = db.nodes.empty() || coin() ? std::vector<std::string>{"Vector__XXX"}
                                               : std::vector<std::string>{db.nodes[0].name};
      if (multiplexed) {
        if (i == 0) {
          s.mux_role = MuxRole::kMultiplexor;
        } else {
          s.mux_role = coin() ? MuxRole::kMultiplexed : MuxRole::kNone;
          if (s.mux_role == MuxRole::kMultiplexed) {
            s.mux_value = static_cast<std::uint64_t>(uniform(0, 100000));
            if (coin()) {
              s.extended_mux.push_back(
                  {m.signals.front().name,
                   {{s.mux_value, s.mux_value}, {s.mux_value + 2, s.mux_value + 9}}});
            }
          }
        }
      }
      s.choices = coin() ? choices() : std::vector<ValueDescription>{};
      s.comment = coin() ? text() : "";
      if (coin()) s.attributes.push_back({"SigFloat", number()});
      m.signals.push_back(s);
    }
    return m;
  }

  std::mt19937 rng_;
};

TEST(WriteProperty, RandomModelsRoundTrip) {
  // 300 models in well under a second; the seed makes a failure reproducible.
  for (std::uint32_t seed = 1; seed <= 300; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Database db = ModelGenerator(seed).make();
    const std::string text = write(db);
    const ParseResult r = parse(text, {Mode::kTolerant, "random.dbc", {}});
    ASSERT_TRUE(r.ok()) << all(r) << text;
    ASSERT_TRUE(same_content(db, *r.database)) << text << "\n---\n" << write(*r.database);
    EXPECT_EQ(write(*r.database), text);
  }
}

}  // namespace
}  // namespace agw::protocol::dbc
