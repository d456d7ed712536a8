
// Conformance on the shared cantools corpus: every file parses — in strict
// mode where cantools loads it strictly, tolerant otherwise — and the messages agree with what
// cantools reports (id, extended flag, length, name); parse → write → parse is the identity.
// The corpus is read from ${AGW_SHARED_DIR}/dbc-corpus; its absence is a test failure.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "protocol/dbc/parser.hpp"
#include "protocol/dbc/writer.hpp"
#include "protocol/tests/shared_corpus.hpp"

namespace agw::protocol::dbc {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(AGW_SHARED_DIR) / "dbc-corpus";
const fs::path kFiles = kCorpus / "cantools";
const fs::path kExpected = kCorpus / "cantools-expected";

/// The files cantools cannot load at all (ids out of range); they have no expected JSON.
bool is_unloadable(const std::string& name) {
  return name.starts_with("issue_199");
}

std::vector<fs::path> corpus_files() {
  std::vector<fs::path> files;
  if (!fs::is_directory(kFiles)) return files;
  for (const auto& entry : fs::directory_iterator(kFiles)) {
    if (entry.path().extension() == ".dbc") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string diagnostics_text(const ParseResult& result) {
  std::string text;
  for (const Diagnostic& d : result.diagnostics)
    text += format(d) + "\n";
  return text;
}

nlohmann::json expected_for(const fs::path& file) {
  std::ifstream in(kExpected / (file.filename().string() + ".expected.json"));
  if (!in) return nullptr;
  return nlohmann::json::parse(in);
}

class Corpus : public ::testing::Test {
 protected:
  void SetUp() override {
    AGW_SKIP_WITHOUT_SHARED_DIR();
    ASSERT_TRUE(fs::is_directory(kFiles))
        << "the shared DBC corpus is missing: expected " << kFiles
        << " (AGW_SHARED_DIR=" << AGW_SHARED_DIR << "); these acceptance tests need it";
    files_ = corpus_files();
    // 82 files today; a shrunken corpus would make the tests below prove less.
    ASSERT_GE(files_.size(), 82u) << "corpus at " << kFiles << " looks incomplete";
  }
  std::vector<fs::path> files_;
};

TEST_F(Corpus, EveryFileParsesInTheModeCantoolsLoadsIt) {
  int strict = 0;
  int tolerant = 0;
  for (const fs::path& file : files_) {
    const std::string name = file.filename().string();
    SCOPED_TRACE(name);
    if (is_unloadable(name)) continue;
    const nlohmann::json expected = expected_for(file);
    ASSERT_FALSE(expected.is_null()) << "no expected JSON for " << name;
    const bool cantools_strict = expected.at("strict").get<bool>();
    const ParseResult result = parse_file(file, cantools_strict ? Mode::kStrict : Mode::kTolerant);
    EXPECT_TRUE(result.ok()) << diagnostics_text(result);
    (cantools_strict ? strict : tolerant)++;
    if (!cantools_strict) {
      // What cantools refuses strictly, our strict mode refuses too, with a location.
      const ParseResult strict_result = parse_file(file, Mode::kStrict);
      EXPECT_FALSE(strict_result.ok()) << name << " passes strict mode; cantools refuses it";
      for (const Diagnostic& d : strict_result.diagnostics) {
        if (d.severity == Severity::kError) {
          EXPECT_GT(d.location.line, 0u) << format(d);
        }
      }
    }
  }
  // Figures quoted in the report: 78 strict + 2 tolerant (+ the 2 unloadable files below).
  EXPECT_EQ(strict, 78);
  EXPECT_EQ(tolerant, 2);
}

TEST_F(Corpus, FilesCantoolsCannotLoadAreRejectedStrictlyWithALocation) {
  int seen = 0;
  for (const fs::path& file : files_) {
    const std::string name = file.filename().string();
    if (!is_unloadable(name)) continue;
    SCOPED_TRACE(name);
    ++seen;
    const ParseResult strict = parse_file(file, Mode::kStrict);
    ASSERT_FALSE(strict.ok());
    const auto first_error =
        std::find_if(strict.diagnostics.begin(), strict.diagnostics.end(),
                     [](const Diagnostic& d) { return d.severity == Severity::kError; });
    ASSERT_NE(first_error, strict.diagnostics.end());
    // The first message of both files is on line 45, its id in column 5.
    EXPECT_EQ(first_error->location, (SourceLocation{45, 5})) << format(*first_error);
    EXPECT_NE(first_error->message.find("out of range"), std::string::npos) << format(*first_error);
    EXPECT_TRUE(format(*first_error).starts_with(file.string() + ":45:5: error: "))
        << format(*first_error);
    // Tolerant mode reads them, every out-of-range id as an extended id, with warnings.
    const ParseResult tolerant = parse_file(file, Mode::kTolerant);
    ASSERT_TRUE(tolerant.ok()) << diagnostics_text(tolerant);
    EXPECT_GE(tolerant.count(Severity::kWarning), 11u);
    for (const Message& m : tolerant.database->messages)
      EXPECT_TRUE(m.extended) << m.name;
  }
  EXPECT_EQ(seen, 2);
}

TEST_F(Corpus, MessagesAgreeWithCantools) {
  for (const fs::path& file : files_) {
    const std::string name = file.filename().string();
    if (is_unloadable(name)) continue;
    SCOPED_TRACE(name);
    const nlohmann::json expected = expected_for(file);
    ASSERT_FALSE(expected.is_null());
    const ParseResult result = parse_file(file, Mode::kTolerant);
    ASSERT_TRUE(result.ok()) << diagnostics_text(result);
    const Database& db = *result.database;
    const auto& messages = expected.at("messages");
    // cantools drops the pseudo-message VECTOR__INDEPENDENT_SIG_MSG; so does `messages`.
    ASSERT_EQ(db.messages.size(), messages.size());
    for (const auto& m : messages) {
      const auto id = m.at("id").get<std::uint32_t>();
      const bool extended = m.at("extended").get<bool>();
      const Message* ours = db.find_message(id, extended);
      ASSERT_NE(ours, nullptr) << "message " << id << (extended ? " (extended)" : "");
      // cantools shows long names (SystemMessageLongSymbol …), as long_name() does.
      EXPECT_EQ(long_name(*ours), m.at("name").get<std::string>());
      EXPECT_EQ(ours->size, m.at("length").get<std::uint32_t>()) << ours->name;
      EXPECT_EQ(db.find_message(ours->name), ours);
      // Every signal cantools decodes exists in our model.
      for (const auto& frame : m.at("frames")) {
        if (!frame.contains("signals")) continue;
        for (const auto& [signal, value] : frame.at("signals").items()) {
          const Signal* s = ours->find_signal(signal);
          ASSERT_NE(s, nullptr) << ours->name << "." << signal;
          EXPECT_EQ(long_name(*s), signal);
        }
      }
    }
  }
}

TEST_F(Corpus, ParseWriteParseIsTheIdentity) {
  for (const fs::path& file : files_) {
    const std::string name = file.filename().string();
    SCOPED_TRACE(name);
    const nlohmann::json expected = expected_for(file);
    const Mode mode =
        !expected.is_null() && expected.at("strict").get<bool>() ? Mode::kStrict : Mode::kTolerant;
    const ParseResult first = parse_file(file, mode);
    ASSERT_TRUE(first.ok()) << diagnostics_text(first);
    const std::string text = write(*first.database);
    ParseOptions options;
    options.mode = mode;
    options.file_name = name + " (rewritten)";
    const ParseResult second = parse(text, options);
    ASSERT_TRUE(second.ok()) << diagnostics_text(second) << text;
    EXPECT_TRUE(same_content(*first.database, *second.database)) << text;
    // The writer is deterministic and a fixed point after one round.
    EXPECT_EQ(write(*second.database), text);
    // The rewritten file raises no more warnings than the original (BOM/encoding notes vanish).
    EXPECT_LE(second.count(Severity::kWarning), first.count(Severity::kWarning))
        << diagnostics_text(second);
  }
}

TEST_F(Corpus, Cp1252CommentIsConvertedToUtf8) {
  const ParseResult result = parse_file(kFiles / "cp1252.dbc", Mode::kStrict);
  ASSERT_TRUE(result.ok()) << diagnostics_text(result);
  ASSERT_EQ(result.database->nodes.size(), 1u);
  const std::string& comment = result.database->nodes[0].comment;
  // The comment lists the printable bytes 0x20..0xFF in order; 0x80 is the euro sign, 0xFF ÿ.
  EXPECT_TRUE(comment.starts_with(" !#$%&'()*+,-./0123456789")) << comment;
  EXPECT_NE(comment.find("~\x7F\u20AC\u201A"), std::string::npos);
  EXPECT_TRUE(comment.ends_with("\u00FD\u00FE\u00FF")) << comment;
  EXPECT_EQ(result.count(Severity::kNote), 1u);
}

TEST_F(Corpus, VehicleDbcHasAllMessagesAndItsDegreeSigns) {
  const ParseResult result = parse_file(kFiles / "vehicle.dbc", Mode::kStrict);
  ASSERT_TRUE(result.ok()) << diagnostics_text(result);
  EXPECT_EQ(result.database->messages.size(), 217u);  // README: "vehicle.dbc 217 messages"
  // vehicle.dbc is Windows-1252: line 1048 has 0xB0 (°) in a comment, read as U+00B0.
  const Message* m = result.database->find_message(2304278818u & 0x1FFFFFFFu, true);
  ASSERT_NE(m, nullptr);
  const Signal* heading = m->find_signal("INS_Heading_2");
  ASSERT_NE(heading, nullptr);
  EXPECT_NE(heading->comment.find("0 - 360\u00B0, the direction"), std::string::npos)
      << heading->comment;
  EXPECT_EQ(result.count(Severity::kNote), 1u);
}

TEST(AngleGatewayDbc, ParsesStrictlyWithoutWarningsAndRoundTrips) {
  const fs::path file = fs::path(AGW_SOURCE_DIR) / "dbc" / "angle_gateway.dbc";
  const ParseResult result = parse_file(file, Mode::kStrict);
  ASSERT_TRUE(result.ok()) << diagnostics_text(result);
  EXPECT_TRUE(result.diagnostics.empty()) << diagnostics_text(result);
  const Database& db = *result.database;
  for (const char* name : {"AngleData", "Diagnostics", "CalCommand", "CalResponse"}) {
    const Message* m = db.find_message(name);
    ASSERT_NE(m, nullptr) << name;
    EXPECT_LE(m->size, 8u) << name << " must fit classic CAN";
  }
  const ParseResult again = parse(write(db), {Mode::kStrict, "angle_gateway (rewritten)", {}});
  ASSERT_TRUE(again.ok()) << diagnostics_text(again);
  EXPECT_TRUE(again.diagnostics.empty()) << diagnostics_text(again);
  EXPECT_TRUE(same_content(db, *again.database));
}

}  // namespace
}  // namespace agw::protocol::dbc
