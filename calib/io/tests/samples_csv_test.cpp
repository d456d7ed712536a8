// Samples CSV: round trip through real files, and every refusal of the contract with its
// file:line:col and message.
#include "calib/io/samples_csv.hpp"

#include <gtest/gtest.h>

#include <string>

#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"

#include "common/tests/temp_dir.hpp"

namespace agw::calib::io {
namespace {

using common::test::TempDir;

constexpr std::string_view kHeader = "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1\n";

TEST(SamplesCsv, SimulatedSamplesRoundTripBitForBitWithTruthColumns) {
  TempDir dir;
  std::vector<sim::Truth> truth;
  const auto samples = sim::simulate(*sim::named_scenario("app-note-tmag6181"), &truth);
  ASSERT_TRUE(samples);
  auto writer = SamplesCsvWriter::create(dir / "s.csv", {true, {"shaft_deg", "field_deg"}});
  ASSERT_TRUE(writer) << writer.error().to_string();
  for (std::size_t i = 0; i < samples->size(); ++i) {
    const double extra[] = {truth[i].shaft_deg, truth[i].field_deg};
    writer->write((*samples)[i], extra);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "s.csv"));  // not before commit
  ASSERT_TRUE(writer->commit());

  SamplesReadOptions options;
  options.columns = {"shaft_deg"};
  const auto table = read_samples_csv(dir / "s.csv", options);
  ASSERT_TRUE(table) << table.error().to_string();
  ASSERT_EQ(table->samples.size(), samples->size());
  EXPECT_TRUE(table->has_quadrant_count);
  ASSERT_NE(table->column("shaft_deg"), nullptr);
  EXPECT_EQ(table->column("field_deg"), nullptr);  // not asked for
  for (std::size_t i = 0; i < samples->size(); ++i) {
    const auto& a = (*samples)[i];
    const auto& b = table->samples[i];
    ASSERT_EQ(a.t_s, b.t_s);
    ASSERT_EQ(a.sin_p, b.sin_p);
    ASSERT_EQ(a.sin_n, b.sin_n);
    ASSERT_EQ(a.cos_p, b.cos_p);
    ASSERT_EQ(a.cos_n, b.cos_n);
    ASSERT_EQ(a.q0, b.q0);
    ASSERT_EQ(a.q1, b.q1);
    ASSERT_EQ(a.quadrant_count, b.quadrant_count);
    ASSERT_EQ((*table->column("shaft_deg"))[i], truth[i].shaft_deg);
  }
  EXPECT_EQ(dir.entries(), 1u);  // no temporary file left behind
}

TEST(SamplesCsv, AcceptsAnyColumnOrderCrlfBomBlankLinesAndIgnoresOtherColumns) {
  TempDir dir;
  const auto p = dir.write("s.csv",
                           "\xEF\xBB\xBFq1, note ,t_s,cos_n,cos_p,sin_n,sin_p,q0,ref\r\n"
                           "0,hello,0.5,1.0,2.0,1.5,1.8,1,+10\r\n"
                           "\r\n"
                           "1,world,0.75,1.1,2.1,1.6,1.9,0,1e1\r\n");
  SamplesReadOptions options;
  options.columns = {"ref"};
  const auto t = read_samples_csv(p, options);
  ASSERT_TRUE(t) << t.error().to_string();
  ASSERT_EQ(t->samples.size(), 2u);
  EXPECT_EQ(t->samples[0].t_s, 0.5);
  EXPECT_EQ(t->samples[0].sin_p, 1.8);
  EXPECT_EQ(t->samples[0].cos_n, 1.0);
  EXPECT_TRUE(t->samples[0].q0);
  EXPECT_FALSE(t->samples[0].q1);
  EXPECT_TRUE(t->samples[1].q1);
  EXPECT_FALSE(t->has_quadrant_count);
  EXPECT_FALSE(t->samples[0].has_quadrant_count);
  EXPECT_EQ((*t->column("ref"))[0], 10.0);
  EXPECT_EQ((*t->column("ref"))[1], 10.0);
}

struct BadCase {
  const char* what;
  std::string text;
  IoErrc code;
  const char* where;    ///< expected ":line:col" (or ":line") after the file name
  const char* message;  ///< part of the message
  SamplesReadOptions options = {};
};

TEST(SamplesCsv, RefusesBadInputWithFileLineColumnAndMessage) {
  const std::string h(kHeader);
  const BadCase cases[] = {
      {"empty file", "", IoErrc::kEmptyFile, ":1:1", "empty file"},
      {"blank first line", "\n\n", IoErrc::kEmptyFile, ":1:1", "empty file"},
      {"header only", h, IoErrc::kEmptyFile, ":2", "no data rows"},
      {"missing column", "t_s,sin_p,sin_n,cos_p,cos_n,q0\n0,1,1,1,1,0\n", IoErrc::kMissingColumn,
       ":1", "missing column 'q1'"},
      {"duplicate column", "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1,sin_p\n", IoErrc::kDuplicateColumn,
       ":1:35", "'sin_p' appears twice"},
      {"missing reference", h + "0,1,1,1,1,0,0\n", IoErrc::kMissingColumn, ":1",
       "missing column 'shaft_deg'", SamplesReadOptions{{"shaft_deg"}, {}, false}},
      {"too few fields", h + "0,1,1,1,1,0,0\n1,1,1,1,1,0\n", IoErrc::kFieldCount, ":3:12",
       "expected 7 fields as in the header, found 6"},
      {"too many fields", h + "0,1,1,1,1,0,0,9\n", IoErrc::kFieldCount, ":2:15", "found 8"},
      {"non-number", h + "0,1,1,1,1,0,0\n0.1,1,abc,1,1,0,0\n", IoErrc::kNotANumber, ":3:7",
       "column sin_n: 'abc' is not a number"},
      {"trailing junk", h + "0,1,1,1,1.5V,0,0\n", IoErrc::kNotANumber, ":2:9",
       "column cos_n: '1.5V' is not a number"},
      {"two signs", h + "0,+-1,1,1,1,0,0\n", IoErrc::kNotANumber, ":2:3",
       "column sin_p: '+-1' is not a number"},
      {"a sign alone", h + "0,1,+,1,1,0,0\n", IoErrc::kNotANumber, ":2:5",
       "column sin_n: '+' is not a number"},
      {"count with two signs",
       "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1,quadrant_count\n0,1,1,1,1,0,0,+-3\n",
       IoErrc::kBadQuadrantCount, ":2:15", "'+-3'"},
      {"empty field", h + "0,1,,1,1,0,0\n", IoErrc::kNotANumber, ":2:5",
       "column sin_n: empty field"},
      {"NaN", h + "0,nan,1,1,1,0,0\n", IoErrc::kNotFinite, ":2:3",
       "column sin_p: 'nan' is not a finite number"},
      {"NaN upper case", h + "0,1,1,NaN,1,0,0\n", IoErrc::kNotFinite, ":2:7",
       "not a finite number"},
      {"infinity", h + "0,1,1,1,-inf,0,0\n", IoErrc::kNotFinite, ":2:9", "not a finite number"},
      {"overflow", h + "0,1e999,1,1,1,0,0\n", IoErrc::kNotFinite, ":2:3", "not a finite number"},
      {"NaN time", h + "nan,1,1,1,1,0,0\n", IoErrc::kNotFinite, ":2:1", "column t_s"},
      {"time equal", h + "0,1,1,1,1,0,0\n0.5,1,1,1,1,0,0\n0.5,1,1,1,1,0,0\n",
       IoErrc::kTimeNotIncreasing, ":4:1", "t_s 0.5 is not greater than 0.5 on line 3"},
      {"time decreasing", h + "1,1,1,1,1,0,0\n0.5,1,1,1,1,0,0\n", IoErrc::kTimeNotIncreasing,
       ":3:1", "time must increase strictly"},
      {"q0 not a bit", h + "0,1,1,1,1,2,0\n", IoErrc::kNotABit, ":2:11",
       "column q0: '2' must be 0 or 1"},
      {"q1 not a bit", h + "0,1,1,1,1,0,0.5\n", IoErrc::kNotABit, ":2:13", "column q1"},
      {"bad count", "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1,quadrant_count\n0,1,1,1,1,0,0,1.5\n",
       IoErrc::kBadQuadrantCount, ":2:15", "integer in [-1024, 1023]"},
      {"count out of range",
       "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1,quadrant_count\n0,1,1,1,1,0,0,1024\n",
       IoErrc::kBadQuadrantCount, ":2:15", "'1024'"},
      {"bad reference value", "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1,ref\n0,1,1,1,1,0,0,x\n",
       IoErrc::kNotANumber, ":2:15", "column ref: 'x'", SamplesReadOptions{{"ref"}, {}, false}},
      {"NaN reference value", "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1,ref\n0,1,1,1,1,0,0,NaN\n",
       IoErrc::kNotFinite, ":2:15", "column ref: 'NaN' is not a finite number",
       SamplesReadOptions{{"ref"}, {}, false}},
  };
  TempDir dir;
  for (const auto& c : cases) {
    const auto p = dir.write("bad.csv", c.text);
    const auto r = read_samples_csv(p, c.options);
    ASSERT_FALSE(r.has_value()) << c.what;
    EXPECT_EQ(r.error().code, make_error_code(c.code)) << c.what << ": " << r.error().to_string();
    const std::string text = r.error().to_string();
    EXPECT_TRUE(text.starts_with(p.string() + c.where + ": ")) << c.what << ": " << text;
    EXPECT_NE(text.find(c.message), std::string::npos) << c.what << ": " << text;
  }
}

TEST(SamplesCsv, IgnoredColumnsMayHoldAnything) {
  TempDir dir;
  const auto p = dir.write("s.csv", std::string("label,") +
                                        std::string(kHeader.substr(0, kHeader.size() - 1)) +
                                        "\nnan,0,1,1,1,1,0,0\n");
  EXPECT_TRUE(read_samples_csv(p));
  SamplesReadOptions all;
  all.all_columns = true;  // now the label column must be numeric
  const auto r = read_samples_csv(p, all);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, make_error_code(IoErrc::kNotFinite));
}

TEST(SamplesCsv, MissingFileNamesTheFileAndTheSystemError) {
  const auto r = read_samples_csv("/nonexistent/dir/x.csv");
  ASSERT_FALSE(r);
  EXPECT_TRUE(r.error().code == std::errc::no_such_file_or_directory) << r.error().code;
  EXPECT_EQ(r.error().to_string(),
            "/nonexistent/dir/x.csv: cannot open: No such file or directory");
}

TEST(SamplesCsv, WriterIntoAMissingDirectoryFailsAndWritesNothing) {
  const auto w = SamplesCsvWriter::create("/nonexistent/dir/x.csv", {});
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().to_string().find("/nonexistent/dir/x.csv"), std::string::npos);
}

TEST(SamplesCsv, AbandonedWriterLeavesNoFile) {
  TempDir dir;
  {
    auto w = SamplesCsvWriter::create(dir / "s.csv", {});
    ASSERT_TRUE(w);
    w->write(calib::Sample{});
  }
  EXPECT_EQ(dir.entries(), 0u);
}

}  // namespace
}  // namespace agw::calib::io
