// Black-box tests of dbc::parse: every construct of the grammar lands in the model, every quirk is
// an error in strict mode and a warning in tolerant mode, every diagnostic names file:line:col.
#include "protocol/dbc/parser.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "protocol/dbc/writer.hpp"

namespace agw::protocol::dbc {
namespace {

ParseResult parse_text(std::string_view text, Mode mode = Mode::kStrict) {
  return parse(text, ParseOptions{mode, "t.dbc", {}});
}

std::string all(const ParseResult& r) {
  std::string s;
  for (const Diagnostic& d : r.diagnostics)
    s += format(d) + "\n";
  return s;
}

/// The diagnostics of one severity, formatted.
std::vector<std::string> of(const ParseResult& r, Severity severity) {
  std::vector<std::string> out;
  for (const Diagnostic& d : r.diagnostics) {
    if (d.severity == severity) out.push_back(format(d));
  }
  return out;
}

bool has(const ParseResult& r, Severity severity, std::string_view prefix_and_text) {
  return std::any_of(r.diagnostics.begin(), r.diagnostics.end(), [&](const Diagnostic& d) {
    return d.severity == severity && format(d).find(prefix_and_text) != std::string::npos;
  });
}

// A file using every modelled construct.
constexpr std::string_view kFull = R"(VERSION "1.2"

NS_ :
	NS_DESC_
	CM_
	BA_DEF_
	SG_MUL_VAL_

BS_: 500 : 12,34

BU_: Ecu Tester Gw

VAL_TABLE_ OnOff 1 "On" 0 "Off" ;

BO_ 100 Plain: 8 Ecu
 SG_ Speed : 0|16@1+ (0.01,-5) [-5|650.3] "km/h" Tester,Gw
 SG_ Temp : 23|12@0- (0.5,40) [-984|1063.5] "degC" Tester
 SG_ Real : 32|32@1- (1,0) [0|0] "" Vector__XXX

BO_ 2147484160 Muxed: 64 Gw
 SG_ Sel M : 0|8@1+ (1,0) [0|255] "" Tester
 SG_ A m1 : 8|8@1+ (1,0) [0|0] "" Tester
 SG_ B m2 : 8|16@1+ (1,0) [0|0] "" Tester
 SG_ Sub m3M : 8|8@1+ (1,0) [0|0] "" Tester
 SG_ C m0 : 16|8@1+ (1,0) [0|0] "" Tester
 SG_ D : 500|12@1+ (1,0) [0|0] "" Tester

BO_TX_BU_ 100 : Tester,Gw;

EV_ EnvA: 0 [0|10] "V" 2 7 DUMMY_NODE_VECTOR0 Ecu,Gw;

CM_ "network comment";
CM_ BU_ Ecu "node comment";
CM_ BO_ 100 "message comment";
CM_ SG_ 100 Speed "signal comment
on two lines";
CM_ EV_ EnvA "env comment";
BA_DEF_ "DBName" STRING ;
BA_DEF_ BU_ "NodeNo" HEX 0 255;
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_DEF_ SG_ "GenSigStartValue" FLOAT -1e10 1E+10;
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_ EV_ "EvAttr" INT 0 9;
BA_DEF_REL_ BU_SG_REL_ "SigTimeout" INT 0 65535;
BA_DEF_REL_ BU_BO_REL_ "MsgRel" STRING ;
BA_DEF_REL_ BU_EV_REL_ "EvRel" FLOAT 0 1;
BA_DEF_DEF_ "DBName" "";
BA_DEF_DEF_ "GenMsgCycleTime" 100;
BA_DEF_DEF_ "GenSigStartValue" 0;
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_DEF_DEF_REL_ "SigTimeout" 50;
BA_ "DBName" "full";
BA_ "NodeNo" BU_ Ecu 18;
BA_ "GenMsgCycleTime" BO_ 100 10;
BA_ "VFrameFormat" BO_ 2147484160 3;
BA_ "GenSigStartValue" SG_ 100 Speed 5;
BA_ "EvAttr" EV_ EnvA 3;
BA_REL_ "SigTimeout" BU_SG_REL_ Tester SG_ 100 Speed 200;
BA_REL_ "MsgRel" BU_BO_REL_ Gw 2147484160 "x";
BA_REL_ "EvRel" BU_EV_REL_ Ecu EnvA 0.5;
VAL_ 100 Temp -1 "Invalid" 0 "Zero" ;
VAL_ EnvA 0 "Low" 1 "High" ;
SIG_GROUP_ 100 Group1 1 : Speed Temp;
SIG_VALTYPE_ 100 Real : 1;
SG_MUL_VAL_ 2147484160 C Sub 0-0, 4-7;
)";

TEST(Parse, FullFileFillsTheModel) {
  const ParseResult r = parse_text(kFull);
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_TRUE(r.diagnostics.empty()) << all(r);
  const Database& db = *r.database;
  EXPECT_EQ(db.version, "1.2");
  EXPECT_EQ(db.new_symbols,
            (std::vector<std::string>{"NS_DESC_", "CM_", "BA_DEF_", "SG_MUL_VAL_"}));
  EXPECT_EQ(db.baudrate, 500u);
  EXPECT_EQ(db.btr1, 12u);
  EXPECT_EQ(db.btr2, 34u);
  ASSERT_EQ(db.nodes.size(), 3u);
  EXPECT_EQ(db.nodes[0].comment, "node comment");
  EXPECT_EQ(db.nodes[0].attributes, (std::vector<Attribute>{{"NodeNo", std::int64_t{18}}}));
  ASSERT_EQ(db.value_tables.size(), 1u);
  EXPECT_EQ(db.value_tables[0].entries, (std::vector<ValueDescription>{{1, "On"}, {0, "Off"}}));
  EXPECT_EQ(db.comment, "network comment");
  EXPECT_EQ(db.attributes, (std::vector<Attribute>{{"DBName", std::string("full")}}));

  const Message* plain = db.find_message("Plain");
  ASSERT_NE(plain, nullptr);
  EXPECT_EQ(plain, db.find_message(100, false));
  EXPECT_EQ(db.find_message(100, true), nullptr);
  EXPECT_EQ(plain->size, 8u);
  EXPECT_EQ(plain->transmitter, "Ecu");
  EXPECT_EQ(plain->extra_transmitters, (std::vector<std::string>{"Tester", "Gw"}));
  EXPECT_EQ(plain->comment, "message comment");
  EXPECT_EQ(plain->attributes, (std::vector<Attribute>{{"GenMsgCycleTime", std::int64_t{10}}}));
  EXPECT_EQ(plain->location, (SourceLocation{15, 1}));

  const Signal* speed = plain->find_signal("Speed");
  ASSERT_NE(speed, nullptr);
  EXPECT_EQ(speed->start_bit, 0u);
  EXPECT_EQ(speed->length, 16u);
  EXPECT_EQ(speed->byte_order, ByteOrder::kLittleEndian);
  EXPECT_FALSE(speed->is_signed);
  EXPECT_EQ(speed->factor, 0.01);
  EXPECT_EQ(speed->offset, -5.0);
  EXPECT_EQ(speed->minimum, -5.0);
  EXPECT_EQ(speed->maximum, 650.3);
  EXPECT_EQ(speed->unit, "km/h");
  EXPECT_EQ(speed->receivers, (std::vector<std::string>{"Tester", "Gw"}));
  EXPECT_EQ(speed->comment, "signal comment\non two lines");
  // FLOAT attribute written as an integer is held as a double.
  EXPECT_EQ(speed->attributes, (std::vector<Attribute>{{"GenSigStartValue", 5.0}}));
  EXPECT_EQ(speed->location, (SourceLocation{16, 2}));

  const Signal* temp = plain->find_signal("Temp");
  ASSERT_NE(temp, nullptr);
  EXPECT_EQ(temp->byte_order, ByteOrder::kBigEndian);
  EXPECT_TRUE(temp->is_signed);
  EXPECT_EQ(temp->choices, (std::vector<ValueDescription>{{-1, "Invalid"}, {0, "Zero"}}));
  EXPECT_EQ(plain->find_signal("Real")->value_type, ValueType::kFloat32);
  EXPECT_EQ(plain->find_signal("Nope"), nullptr);

  const Message* muxed = db.find_message(0x200, true);
  ASSERT_NE(muxed, nullptr);
  EXPECT_EQ(muxed->name, "Muxed");
  EXPECT_EQ(muxed->size, 64u);
  EXPECT_EQ(dbc_id(*muxed), 2147484160u);
  EXPECT_EQ(muxed->find_signal("Sel")->mux_role, MuxRole::kMultiplexor);
  EXPECT_EQ(muxed->find_signal("A")->mux_role, MuxRole::kMultiplexed);
  EXPECT_EQ(muxed->find_signal("B")->mux_value, 2u);
  EXPECT_EQ(muxed->find_signal("Sub")->mux_role, MuxRole::kMultiplexedMultiplexor);
  EXPECT_EQ(muxed->find_signal("Sub")->mux_value, 3u);
  EXPECT_EQ(muxed->find_signal("C")->extended_mux,
            (std::vector<ExtendedMux>{{"Sub", {{0, 0}, {4, 7}}}}));
  EXPECT_EQ(muxed->attributes, (std::vector<Attribute>{{"VFrameFormat", std::int64_t{3}}}));

  ASSERT_EQ(db.environment_variables.size(), 1u);
  const EnvironmentVariable& ev = db.environment_variables[0];
  EXPECT_EQ(ev.name, "EnvA");
  EXPECT_EQ(ev.type, 0u);
  EXPECT_EQ(ev.maximum, 10.0);
  EXPECT_EQ(ev.unit, "V");
  EXPECT_EQ(ev.initial_value, 2.0);
  EXPECT_EQ(ev.id, 7u);
  EXPECT_EQ(ev.access_type, "DUMMY_NODE_VECTOR0");
  EXPECT_EQ(ev.access_nodes, (std::vector<std::string>{"Ecu", "Gw"}));
  EXPECT_EQ(ev.comment, "env comment");
  EXPECT_EQ(ev.choices, (std::vector<ValueDescription>{{0, "Low"}, {1, "High"}}));
  EXPECT_EQ(ev.attributes, (std::vector<Attribute>{{"EvAttr", std::int64_t{3}}}));

  ASSERT_EQ(db.signal_groups.size(), 1u);
  EXPECT_EQ(db.signal_groups[0].name, "Group1");
  EXPECT_EQ(db.signal_groups[0].message_id, 100u);
  EXPECT_EQ(db.signal_groups[0].signal_names, (std::vector<std::string>{"Speed", "Temp"}));

  ASSERT_EQ(db.attribute_definitions.size(), 9u);
  const AttributeDefinition& hex = db.attribute_definitions[1];
  EXPECT_EQ(hex.object, AttributeObject::kNode);
  EXPECT_EQ(hex.type, AttributeType::kHex);
  EXPECT_EQ(hex.maximum, 255.0);
  EXPECT_FALSE(hex.default_value.has_value());
  const AttributeDefinition& start = db.attribute_definitions[3];
  EXPECT_EQ(start.minimum, -1e10);
  EXPECT_EQ(start.default_value, AttributeValue{0.0});
  const AttributeDefinition& frame = db.attribute_definitions[4];
  EXPECT_EQ(frame.type, AttributeType::kEnum);
  EXPECT_EQ(frame.enum_values.size(), 4u);
  EXPECT_EQ(frame.default_value, AttributeValue{std::string("StandardCAN")});
  EXPECT_EQ(db.attribute_definitions[6].object, AttributeObject::kNodeSignalRelation);
  EXPECT_EQ(db.attribute_definitions[6].default_value, AttributeValue{std::int64_t{50}});
  EXPECT_EQ(db.attribute_definitions[7].object, AttributeObject::kNodeMessageRelation);
  EXPECT_EQ(db.attribute_definitions[8].object, AttributeObject::kNodeEnvRelation);

  ASSERT_EQ(db.relation_attributes.size(), 3u);
  const RelationAttribute& sig = db.relation_attributes[0];
  EXPECT_EQ(sig.object, AttributeObject::kNodeSignalRelation);
  EXPECT_EQ(sig.node, "Tester");
  EXPECT_EQ(sig.message_id, 100u);
  EXPECT_EQ(sig.signal_or_env, "Speed");
  EXPECT_EQ(sig.value, AttributeValue{std::int64_t{200}});
  EXPECT_EQ(db.relation_attributes[1].message_id, 0x200u);
  EXPECT_TRUE(db.relation_attributes[1].extended);
  EXPECT_EQ(db.relation_attributes[2].value, AttributeValue{0.5});
  EXPECT_EQ(db.relation_attributes[2].signal_or_env, "EnvA");
}

TEST(Parse, EmptyInputIsAnEmptyDatabase) {
  const ParseResult r = parse_text("");
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r.diagnostics.empty());
  EXPECT_TRUE(r.database->messages.empty());
}

TEST(Parse, IndependentSignalsPseudoMessageIsKeptApart) {
  const ParseResult r = parse_text(
      "BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"
      " SG_ A : 0|8@1+ (1,0) [0|0] \"\" Vector__XXX\n"
      " SG_ B : 0|16@1+ (1,0) [0|0] \"\" Vector__XXX\n"
      "CM_ SG_ 3221225472 A \"loose\";\n");
  ASSERT_TRUE(r.ok()) << all(r);  // overlapping and outside the frame, but exempt
  EXPECT_TRUE(r.database->messages.empty());
  ASSERT_TRUE(r.database->independent_signals.has_value());
  EXPECT_EQ(r.database->independent_signals->signals.size(), 2u);
  EXPECT_EQ(r.database->independent_signals->signals[0].comment, "loose");
}

TEST(Parse, SlashSlashCommentsAndPlusSignsAreAccepted) {
  const ParseResult r = parse_text(
      "// header comment\nVERSION \"2.0\" // trailing\n"
      "BO_ 1 M: 8 Vector__XXX\n SG_ S : 0|8@1- (1,-128) [-128|+127] \"\" Vector__XXX\n");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_EQ(r.database->version, "2.0");
  EXPECT_EQ(r.database->messages[0].signals[0].maximum, 127.0);
}

TEST(Parse, StringEscapes) {
  const ParseResult r = parse_text(R"(CM_ "say \"hi\" \\ back\slash";)");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_EQ(r.database->comment, R"(say "hi" \ back\slash)");
}

// ---- diagnostics: syntax errors -------------------------------------------------------------

TEST(Diagnostics, SyntaxErrorSaysWhereAndWhatWasExpected) {
  const ParseResult r = parse_text("BO_ 1 M: 8 Vector__XXX\n SG_ S : 0@8@1+ (1,0) [0|0] \"\" X\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(
      of(r, Severity::kError),
      (std::vector<std::string>{"t.dbc:2:11: error: expected '|' after start bit, found '@'"}));
}

TEST(Diagnostics, SeveralErrorsAreReportedAndParsingResumesAtTheNextStatement) {
  const ParseResult r = parse_text(
      "BO_ 1 M 8 Vector__XXX\n"               // missing ':'
      " SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\n"  // skipped with its message
      "BO_ 2 N: 8 Vector__XXX\n"
      " SG_ T : 0|8@2+ (1,0) [0|0] \"\" X\n"  // bad byte order
      "CM_ BO_ 2 \"fine\";\n"
      "VAL_ 2 T 1 \"a\" 2;\n");  // missing text
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(of(r, Severity::kError),
            (std::vector<std::string>{
                "t.dbc:1:9: error: expected ':' after the message name, found '8'",
                "t.dbc:4:14: error: expected byte order 0 (Motorola) or 1 (Intel) after '@', found "
                "'2'",
                "t.dbc:6:17: error: expected the description of the value (a string), found ';'"}));
}

TEST(Diagnostics, ComeInFileOrderAcrossPhases) {
  // The syntax error (line 4) is found before the overlap (line 3), which needs the whole file.
  const ParseResult r = parse_text(
      "BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n SG_ B : 0|8@1+ (1,0) [0|0] \"\" X\n"
      "BO_ x\n");
  EXPECT_EQ(
      of(r, Severity::kError),
      (std::vector<std::string>{"t.dbc:3:2: error: signal 'B' overlaps signal 'A' in message 'M'",
                                "t.dbc:4:5: error: expected a message id after BO_, found 'x'"}));
}

TEST(Diagnostics, UnterminatedStringPointsAtItsStart) {
  const ParseResult r = parse_text("VERSION \"1.0\"\nCM_ \"never closed;\n");
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(has(r, Severity::kError, "t.dbc:2:5: error: unterminated string")) << all(r);
}

TEST(Diagnostics, ErrorsAreCapped) {
  std::string text;
  for (int i = 0; i < 50; ++i)
    text += "BO_ x\n";
  const ParseResult r = parse(text, ParseOptions{Mode::kStrict, "t.dbc", {1 << 20, 10}});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.count(Severity::kError), 11u);  // 10, then "too many diagnostics"
  EXPECT_NE(r.diagnostics.back().message.find("too many diagnostics"), std::string::npos);
}

TEST(Diagnostics, InputLargerThanTheLimitIsRefusedWhole) {
  const ParseResult r =
      parse(std::string(100, ' '), ParseOptions{Mode::kStrict, "t.dbc", {99, 10}});
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.diagnostics.size(), 1u);
  EXPECT_EQ(format(r.diagnostics[0]),
            "t.dbc: error: input of 100 bytes is larger than the limit of 99 bytes");
}

TEST(Diagnostics, UnknownKeywordIsAnErrorStrictAndSkippedTolerant) {
  constexpr std::string_view text = "FOO_ 1 2 3;\nBO_ 1 M: 8 X\n";
  const ParseResult strict = parse_text(text);
  EXPECT_FALSE(strict.ok());
  EXPECT_TRUE(has(strict, Severity::kError, "t.dbc:1:1: error: unknown keyword 'FOO_'"))
      << all(strict);
  const ParseResult tolerant = parse_text(text, Mode::kTolerant);
  ASSERT_TRUE(tolerant.ok()) << all(tolerant);
  EXPECT_TRUE(has(tolerant, Severity::kWarning, "t.dbc:1:1: warning: unknown keyword 'FOO_'"));
  EXPECT_EQ(tolerant.database->messages.size(), 1u);
}

TEST(Diagnostics, KnownButUnmodelledStatementsAreSkippedWithAWarningNamingThem) {
  const ParseResult r = parse_text(
      "SGTYPE_ T : 8@1+ (1,0) [0|0] \"\" 0 Tab;\n"
      "CAT_DEF_ 1 Cat 0;\nFILTER 0 Ecu;\n"
      "BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\n");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_EQ(of(r, Severity::kWarning),
            (std::vector<std::string>{
                "t.dbc:1:1: warning: 'SGTYPE_' is not supported; statement skipped",
                "t.dbc:2:1: warning: 'CAT_DEF_' is not supported; statement skipped",
                "t.dbc:3:1: warning: 'FILTER' is not supported; statement skipped"}));
  EXPECT_EQ(r.database->messages.size(), 1u);
}

TEST(Diagnostics, NumbersOutOfRange) {
  EXPECT_TRUE(has(parse_text("BO_ 4294967296 M: 8 X\n"), Severity::kError,
                  "t.dbc:1:5: error: a message id after BO_ 4294967296 is out of range"));
  EXPECT_TRUE(has(parse_text("BO_ 1 M: 65 X\n"), Severity::kError,
                  "t.dbc:1:10: error: message size 65 is larger than 64 bytes"));
  EXPECT_TRUE(has(parse_text("BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1e999,0) [0|0] \"\" X\n"),
                  Severity::kError, "error: the factor '1e999' is out of range"));
  EXPECT_TRUE(has(parse_text("VAL_TABLE_ T 9223372036854775808 \"x\";\n"), Severity::kError,
                  "out of range (64-bit signed)"));
}

// ---- quirks: strict error, tolerant warning -------------------------------------------------

struct QuirkCase {
  const char* name;
  const char* text;
  const char* location;  ///< "line:col" of the diagnostic
  const char* message;   ///< part of its text
};

void PrintTo(const QuirkCase& c, std::ostream* os) {
  *os << c.name;
}

class Quirk : public ::testing::TestWithParam<QuirkCase> {};

TEST_P(Quirk, IsAnErrorInStrictModeAndAWarningInTolerantMode) {
  const QuirkCase& c = GetParam();
  const ParseResult strict = parse_text(c.text, Mode::kStrict);
  EXPECT_FALSE(strict.ok());
  const std::string where = std::string("t.dbc:") + c.location + ": ";
  EXPECT_TRUE(has(strict, Severity::kError, where + "error: ")) << all(strict);
  EXPECT_TRUE(has(strict, Severity::kError, c.message)) << all(strict);
  const ParseResult tolerant = parse_text(c.text, Mode::kTolerant);
  EXPECT_TRUE(tolerant.ok()) << all(tolerant);
  EXPECT_EQ(tolerant.count(Severity::kError), 0u) << all(tolerant);
  EXPECT_TRUE(has(tolerant, Severity::kWarning, where + "warning: ")) << all(tolerant);
  EXPECT_TRUE(has(tolerant, Severity::kWarning, c.message)) << all(tolerant);
}

INSTANTIATE_TEST_SUITE_P(
    AllQuirks, Quirk,
    ::testing::Values(
        QuirkCase{"NameStartsWithDigit", "BO_ 1 2ndMessage: 8 X\n", "1:7", "starts with a digit"},
        QuirkCase{"LeadingDotNumber", "BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (.25,0) [0|1] \"\" X\n",
                  "2:18", "no digit before the decimal point"},
        QuirkCase{"CommentOnSignalWithoutName", "BO_ 304 M: 8 X\nCM_ SG_ 304 \"text\";\n", "2:13",
                  "expected a signal name after CM_ SG_ 304"},
        QuirkCase{"ExtendedIdWithoutBit31", "BO_ 274923520 M: 8 X\n", "1:5",
                  "bit 31 (extended) is not set"},
        QuirkCase{"IdWiderThan29Bits", "BO_ 4294967295 M: 8 X\n", "1:5", "at most 29 bits"},
        QuirkCase{"OverlappingSignals",
                  "BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n"
                  " SG_ B : 7|8@1+ (1,0) [0|0] \"\" X\n",
                  "3:2", "signal 'B' overlaps signal 'A' in message 'M'"},
        QuirkCase{"MotorolaOverlap",
                  "BO_ 1 M: 8 X\n SG_ A : 7|8@0+ (1,0) [0|0] \"\" X\n"
                  " SG_ B : 0|1@1+ (1,0) [0|0] \"\" X\n",
                  "3:2", "overlaps signal 'A'"},
        QuirkCase{"MuxedSignalOverlapsItsGroup",
                  "BO_ 1 M: 8 X\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" X\n"
                  " SG_ A m1 : 8|8@1+ (1,0) [0|0] \"\" X\n SG_ B m1 : 12|8@1+ (1,0) [0|0] \"\" X\n",
                  "4:2", "signal 'B' overlaps signal 'A'"},
        QuirkCase{"SignalOutsideFrame", "BO_ 1 M: 1 X\n SG_ A : 8|1@1+ (1,0) [0|0] \"\" X\n", "2:2",
                  "does not fit message 'M' of 1 bytes (it needs 2)"},
        QuirkCase{"MotorolaSignalOutsideFrame",
                  "BO_ 1 M: 2 X\n SG_ A : 15|12@0+ (1,0) [0|0] \"\" X\n", "2:2",
                  "does not fit message 'M' of 2 bytes (it needs 3)"},
        QuirkCase{"DuplicateMessageId", "BO_ 1 A: 8 X\nBO_ 1 B: 8 X\n", "2:1",
                  "same standard id 0x1 as message 'A' (line 1)"},
        QuirkCase{"DuplicateMessageName", "BO_ 1 A: 8 X\nBO_ 2 A: 8 X\n", "2:1",
                  "second message named 'A' (first at line 1)"},
        QuirkCase{"DuplicateSignalName",
                  "BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n"
                  " SG_ A : 8|8@1+ (1,0) [0|0] \"\" X\n",
                  "3:2", "second signal named 'A' in message 'M'"},
        QuirkCase{"DuplicateNode", "BU_: A B A\n", "1:10", "node 'A' is listed twice"},
        QuirkCase{"CommentOnUnknownMessage", "CM_ BO_ 5 \"x\";\n", "1:1",
                  "CM_ BO_ refers to message id 5, which no BO_ defines"},
        QuirkCase{"ChoicesForUnknownSignal", "BO_ 1 M: 8 X\nVAL_ 1 Nope 1 \"a\";\n", "2:1",
                  "VAL_ refers to signal 'Nope', which message 'M' (1) does not have"},
        QuirkCase{"AttributeOnUnknownSignal",
                  "BA_DEF_ SG_ \"A\" INT 0 1;\nBO_ 1 M: 8 X\nBA_ \"A\" SG_ 1 Nope 1;\n", "3:1",
                  "refers to signal 'Nope'"},
        QuirkCase{"UndefinedAttribute", "BA_ \"Undefined\" 1;\n", "1:1",
                  "which no BA_DEF_ defines"},
        QuirkCase{"CommentOnUnknownNode", "CM_ BU_ Ghost \"x\";\n", "1:1",
                  "refers to node 'Ghost'"},
        QuirkCase{"MissingSemicolon", "CM_ \"x\"\nBO_ 1 M: 8 X\n", "2:1",
                  "expected ';' at the end of CM_"},
        QuirkCase{"MissingSemicolonAfterChoices",
                  "BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\nVAL_ 1 S 1 \"a\"\n"
                  "CM_ \"x\";\n",
                  "4:1", "expected ';' at the end of VAL_"},
        QuirkCase{"MissingSemicolonAfterNameList", "BO_ 1 M: 8 X\nBO_TX_BU_ 1 : A,B\nBU_: A B\n",
                  "3:1", "expected ';' at the end of BO_TX_BU_"},
        QuirkCase{"MissingTransmitter", "BO_ 1 M: 8\n", "1:11", "expected the transmitter"},
        QuirkCase{"MissingReceivers", "BO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] \"\"\n", "2:31",
                  "expected the receivers of signal 'A'"},
        QuirkCase{"Float32OfWrongLength",
                  "BO_ 1 M: 8 X\n SG_ A : 0|16@1+ (1,0) [0|0] \"\" X\nSIG_VALTYPE_ 1 A : 1;\n",
                  "2:2", "declared float32 by SIG_VALTYPE_ but has 16 bits"},
        QuirkCase{"LowerCaseMultiplexor",
                  "BO_ 1 M: 8 X\n SG_ S m : 0|8@1+ (1,0) [0|0] \"\" X\n"
                  " SG_ A m1 : 8|8@1+ (1,0) [0|0] \"\" X\n",
                  "2:8", "multiplexor indicator 'm' of signal 'S' is lower case"},
        QuirkCase{"MuxedWithoutMultiplexor",
                  "BO_ 1 M: 8 X\n SG_ A m1 : 0|8@1+ (1,0) [0|0] \"\" X\n", "1:1",
                  "no multiplexor signal (M)"},
        QuirkCase{"DuplicateAttributeDefinition",
                  "BA_DEF_ \"A\" INT 0 1;\nBA_DEF_ BO_ \"A\" INT 0 1;\n", "2:1",
                  "defined a second time (first at line 1)"}),
    [](const ::testing::TestParamInfo<QuirkCase>& p) { return std::string(p.param.name); });

TEST(Tolerant, QuirksAreReadSensibly) {
  const ParseResult r = parse_text(
      "BU_: 1st\n"
      "BO_ 274923520 M: 8 1st\n"
      " SG_ S : 0|8@1+ (.5,0) [0|1] \"\" 1st\n"
      "BO_ 4 N: 8\n"
      "CM_ SG_ 274923520 \"message text\";\n"
      "SIG_VALTYPE_ 274923520 S : 1;\n",
      Mode::kTolerant);
  ASSERT_TRUE(r.ok()) << all(r);
  const Database& db = *r.database;
  EXPECT_EQ(db.nodes[0].name, "1st");
  const Message* m = db.find_message(274923520, true);  // read as extended
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->comment, "message text");  // CM_ SG_ without signal name → message comment
  EXPECT_EQ(m->signals[0].factor, 0.5);
  EXPECT_EQ(m->signals[0].value_type, ValueType::kInteger);  // float32 on 8 bits dropped
  EXPECT_EQ(db.find_message("N")->transmitter, "Vector__XXX");
}

// ---- layout checks that must not fire --------------------------------------------------------

TEST(Layout, MultiplexedSignalsOfDifferentValuesMayShareBits) {
  const ParseResult r = parse_text(
      "BO_ 1 M: 8 X\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" X\n"
      " SG_ A m1 : 8|16@1+ (1,0) [0|0] \"\" X\n SG_ B m2 : 8|8@1+ (1,0) [0|0] \"\" X\n"
      " SG_ C m2 : 16|8@1+ (1,0) [0|0] \"\" X\n");
  EXPECT_TRUE(r.ok()) << all(r);
  EXPECT_TRUE(r.diagnostics.empty()) << all(r);
}

TEST(Layout, ExtendedMultiplexingWithCantoolsStyleNestedMultiplexor) {
  // cantools writes a nested multiplexor as "M" plus SG_MUL_VAL_ (issue_184 *_dumped.dbc).
  const ParseResult r = parse_text(
      "BO_ 2147483649 M: 8 X\n"
      " SG_ B1 m1 : 24|8@1- (1,0) [0|0] \"\" X\n"
      " SG_ A1 m1 : 8|8@1- (1,0) [0|0] \"\" X\n"
      " SG_ A2B M : 8|8@1- (1,0) [0|0] \"\" X\n"
      " SG_ MA M : 0|8@1- (1,0) [0|0] \"\" X\n"
      "SG_MUL_VAL_ 2147483649 A2B MA 2-2;\n"
      "SG_MUL_VAL_ 2147483649 A1 MA 1-1;\n"
      "SG_MUL_VAL_ 2147483649 B1 A2B 1-1;\n");
  EXPECT_TRUE(r.ok()) << all(r);
  EXPECT_TRUE(r.diagnostics.empty()) << all(r);
}

TEST(Layout, ExtendedMuxRangesOverlapWithinTheSameSwitch) {
  const ParseResult r = parse_text(
      "BO_ 1 M: 8 X\n SG_ S M : 0|8@1+ (1,0) [0|0] \"\" X\n"
      " SG_ A m1 : 8|8@1+ (1,0) [0|0] \"\" X\n SG_ B m5 : 8|8@1+ (1,0) [0|0] \"\" X\n"
      "SG_MUL_VAL_ 1 A S 1-3;\nSG_MUL_VAL_ 1 B S 3-9;\n");
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(has(r, Severity::kError, "signal 'B' overlaps signal 'A'")) << all(r);
}

TEST(Layout, SignalsBeyond64BytesAndBadLengthsAreErrorsInBothModes) {
  for (const Mode mode : {Mode::kStrict, Mode::kTolerant}) {
    const ParseResult r = parse_text(
        "BO_ 1 M: 8 X\n SG_ A : 510|8@1+ (1,0) [0|0] \"\" X\n SG_ B : 0|0@1+ (1,0) [0|0] \"\" X\n"
        " SG_ C : 0|65@1+ (1,0) [0|0] \"\" X\n SG_ D : 4000000000|8@0+ (1,0) [0|0] \"\" X\n",
        mode);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(of(r, Severity::kError),
              (std::vector<std::string>{
                  "t.dbc:2:2: error: signal 'A' (510|8@1) lies beyond 64 bytes, the largest CAN FD "
                  "frame",
                  "t.dbc:3:2: error: signal 'B' has length 0 (expected 1 to 64 bits)",
                  "t.dbc:4:2: error: signal 'C' has length 65 (expected 1 to 64 bits)",
                  "t.dbc:5:2: error: signal 'D' (4000000000|8@0) lies beyond 64 bytes, the largest "
                  "CAN FD frame"}));
  }
}

TEST(Layout, FdSizeThatIsNoFdLengthIsAWarningOnly) {
  const ParseResult r = parse_text("BO_ 1 M: 10 X\n");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(of(r, Severity::kWarning),
            (std::vector<std::string>{"t.dbc:1:1: warning: message 'M' has size 10, which is not a "
                                      "CAN FD length (0-8, 12, 16, 20, 24, 32, 48 or 64)"}));
}

// ---- attribute values ------------------------------------------------------------------------

TEST(Attributes, ValuesTakeTheTypeOfTheirDefinition) {
  const ParseResult r = parse_text(
      "BA_DEF_ \"I\" INT 0 10;\nBA_DEF_ \"F\" FLOAT 0 10;\nBA_DEF_ \"S\" STRING;\n"
      "BA_DEF_ \"E\" ENUM \"a\",\"b\";\nBA_DEF_ \"H\" HEX 0 10;\n"
      "BA_ \"I\" 4.0;\nBA_ \"F\" 4;\nBA_ \"S\" \"s\";\nBA_ \"E\" 1;\nBA_ \"H\" 9;\n");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_TRUE(r.diagnostics.empty()) << all(r);
  EXPECT_EQ(r.database->attributes, (std::vector<Attribute>{{"I", std::int64_t{4}},
                                                            {"F", 4.0},
                                                            {"S", std::string("s")},
                                                            {"E", std::int64_t{1}},
                                                            {"H", std::int64_t{9}}}));
}

TEST(Attributes, MismatchedValuesAreKeptWithAWarning) {
  const ParseResult r = parse_text(
      "BA_DEF_ \"I\" INT 0 10;\nBA_DEF_ \"E\" ENUM \"a\",\"b\";\nBA_ \"I\" \"text\";\n"
      "BA_ \"E\" 5;\nBA_ \"I\" 2;\n");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_EQ(
      of(r, Severity::kWarning),
      (std::vector<std::string>{
          "t.dbc:3:1: warning: attribute 'I' is INT but the value is a string; kept as "
          "written",
          "t.dbc:4:1: warning: value 5 of ENUM attribute 'E' is not an index of its 2 values; "
          "kept as written",
          "t.dbc:5:1: warning: attribute 'I' is set a second time on the same object; the "
          "second value replaces the first"}));
  EXPECT_EQ(r.database->attributes,
            (std::vector<Attribute>{{"I", std::int64_t{2}}, {"E", std::int64_t{5}}}));
}

// ---- encodings ---------------------------------------------------------------------------------

TEST(Encoding, BomIsAWarningAndCrLfIsNormal) {
  const ParseResult r = parse_text("\xEF\xBB\xBFVERSION \"1\"\r\nCM_ \"a\r\nb\";\r\n");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_EQ(of(r, Severity::kWarning),
            (std::vector<std::string>{
                "t.dbc:1:1: warning: UTF-8 byte order mark at the start of the file (ignored)"}));
  EXPECT_EQ(r.database->comment, "a\nb");  // line breaks in the model are LF
}

TEST(Encoding, Utf8IsKeptAsIs) {
  const ParseResult r = parse_text(
      "BO_ 1 M: 8 X\n SG_ T : 0|8@1+ (1,0) [0|0] \"\xC2\xB0"
      "C\" X\n");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_TRUE(r.diagnostics.empty());
  EXPECT_EQ(r.database->messages[0].signals[0].unit, "\u00B0C");
}

TEST(Encoding, Cp1252IsDetectedAndConverted) {
  // 0xB0 alone is not UTF-8: the file is Windows-1252 (° and €).
  const ParseResult r = parse_text(
      "VERSION \"\"\nBO_ 1 M: 8 X\n SG_ T : 0|8@1+ (1,0) [0|0] "
      "\"\xB0"
      "C\" X\nCM_ \"\x80\";\n");
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_EQ(r.database->messages[0].signals[0].unit, "\u00B0C");
  EXPECT_EQ(r.database->comment, "\u20AC");
  EXPECT_EQ(of(r, Severity::kNote),
            (std::vector<std::string>{"t.dbc:3:30: note: byte 0xB0 is not valid UTF-8: strings of "
                                      "this file are read as Windows-1252 and converted to "
                                      "UTF-8"}));
}

TEST(Encoding, NonAsciiOutsideStringsIsAnError) {
  const ParseResult r = parse_text("BU_: Gr\xC3\xBC\x65n\n", Mode::kTolerant);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(has(r, Severity::kError, "t.dbc:1:8: error: expected a keyword")) << all(r);
}

// ---- files -------------------------------------------------------------------------------------

const std::filesystem::path kData =
    std::filesystem::path(AGW_SOURCE_DIR) / "protocol/dbc/tests/data";

TEST(ParseFile, LowerCaseMultiplexorIsReadAsMInTolerantMode) {
  // cantools loads such files; an exporter wrote the switch as `m` (line 15, column 11).
  const std::filesystem::path file = kData / "lower_case_multiplexor.dbc";
  const ParseResult tolerant = parse_file(file, Mode::kTolerant);
  ASSERT_TRUE(tolerant.ok()) << all(tolerant);
  ASSERT_EQ(of(tolerant, Severity::kWarning).size(), 1u) << all(tolerant);
  EXPECT_EQ(of(tolerant, Severity::kWarning)[0],
            file.string() +
                ":15:11: warning: multiplexor indicator 'm' of signal 'Mode' is lower case "
                "(expected 'M'); read as 'M'");
  const Message* m = tolerant.database->find_message("ModeFrame");
  ASSERT_NE(m, nullptr);
  ASSERT_EQ(m->signals.size(), 5u);
  EXPECT_EQ(m->signals[1].mux_role, MuxRole::kMultiplexor);
  EXPECT_EQ(m->signals[2].mux_role, MuxRole::kMultiplexed);
  EXPECT_EQ(m->signals[3].mux_value, 1u);
  EXPECT_EQ(m->signals[1].choices.size(), 2u);  // VAL_ and CM_ still find the switch
  EXPECT_FALSE(m->signals[1].comment.empty());
  // No overlap warnings: Speed (m0) and Torque (m1) share bits in different branches only.
  const ParseResult strict = parse_file(file, Mode::kStrict);
  ASSERT_FALSE(strict.ok());
  ASSERT_EQ(of(strict, Severity::kError).size(), 1u) << all(strict);
  EXPECT_TRUE(of(strict, Severity::kError)[0].starts_with(file.string() + ":15:11: error: "))
      << all(strict);
}

TEST(ParseFile, IndependentSignalsPseudoMessageIsKnownByItsName) {
  // Written with id 1073741824 (no bit 31, more than 29 bits): cantools drops it by its name,
  // and so do we, without an id warning; references to it still resolve.
  const std::filesystem::path file = kData / "independent_signals_without_bit31.dbc";
  const ParseResult r = parse_file(file, Mode::kStrict);
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_TRUE(r.diagnostics.empty()) << all(r);
  const Database& db = *r.database;
  ASSERT_EQ(db.messages.size(), 1u);
  EXPECT_EQ(db.messages[0].name, "Engine");
  EXPECT_EQ(db.find_message("VECTOR__INDEPENDENT_SIG_MSG"), nullptr);
  ASSERT_TRUE(db.independent_signals.has_value());
  EXPECT_EQ(dbc_id(*db.independent_signals), 1073741824u);  // kept as written
  ASSERT_EQ(db.independent_signals->signals.size(), 2u);
  EXPECT_FALSE(db.independent_signals->signals[0].comment.empty());
  ASSERT_EQ(db.independent_signals->signals[1].attributes.size(), 1u);
  EXPECT_EQ(db.independent_signals->signals[1].attributes[0].value, AttributeValue{400.0});
  const ParseResult again = parse(write(db), {Mode::kStrict, "rewritten.dbc", {}});
  ASSERT_TRUE(again.ok()) << all(again);
  EXPECT_TRUE(same_content(db, *again.database));
  // A second pseudo-message is an error that points at it.
  const ParseResult twice = parse_text(
      "BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"
      "BO_ 1073741824 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n",
      Mode::kTolerant);
  EXPECT_FALSE(twice.ok());
  EXPECT_TRUE(has(twice, Severity::kError,
                  "t.dbc:2:1: error: second pseudo-message VECTOR__INDEPENDENT_SIG_MSG (the "
                  "first is at line 1)"))
      << all(twice);
}

TEST(ParseFile, MissingFileIsADiagnostic) {
  const ParseResult r = parse_file("/nonexistent/x.dbc", Mode::kStrict);
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.diagnostics.size(), 1u);
  EXPECT_EQ(format(r.diagnostics[0]),
            "/nonexistent/x.dbc: error: cannot open: No such file or directory");
}

TEST(ParseFile, DirectoryIsADiagnosticWithTheReason) {
  const std::string dir = ::testing::TempDir();
  const ParseResult r = parse_file(dir, Mode::kStrict);
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.diagnostics.size(), 1u);
  EXPECT_TRUE(format(r.diagnostics[0]).starts_with(dir + ": error: cannot "))
      << format(r.diagnostics[0]);
  EXPECT_NE(format(r.diagnostics[0]).find("directory"), std::string::npos)
      << format(r.diagnostics[0]);
}

TEST(ParseFile, ReadsARealFileWithItsNameInDiagnostics) {
  const std::filesystem::path file =
      std::filesystem::path(AGW_SOURCE_DIR) / "dbc" / "angle_gateway.dbc";
  const ParseResult r = parse_file(file, Mode::kStrict);
  ASSERT_TRUE(r.ok()) << all(r);
  EXPECT_NE(r.database->find_message("AngleData"), nullptr);
}

}  // namespace
}  // namespace agw::protocol::dbc
