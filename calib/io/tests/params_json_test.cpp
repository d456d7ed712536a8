// PARAMS.json: exact round trip, strict validation with line:col and JSON pointer.
#include "calib/io/params_json.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/tests/temp_dir.hpp"
#include "common/text_file.hpp"

namespace agw::calib::io {
namespace {

using common::test::TempDir;

calib::Calibration sample_calibration() {
  calib::Calibration c;
  c.calibrated = true;
  c.electrical = {0.0301234567890123, -0.0199999999999, 2.0101010101, 1.9498989898,
                  0.02617993877991494};
  c.mechanical = calib::MechanicalCorrection::kHarmonic;
  c.harmonics.count = 3;
  c.harmonics.order = {1, 2, 8};
  c.harmonics.cos_coef = {0.15, -0.0001, 1.0 / 3.0};
  c.harmonics.sin_coef = {0.2598, 3.0156, -1e-7};
  c.table.count = 12;
  for (int k = 0; k < 12; ++k) {
    c.table.measured_deg[k] = 30.0 * k + 0.1;
    c.table.error_deg[k] = std::sin(k) * 0.3;
  }
  c.zero_offset_deg = 12.345678901234567;
  c.direction = -1;
  return c;
}

TEST(ParamsJson, CalibrationAndFitReportRoundTripExactly) {
  TempDir dir;
  ParamsFile p;
  p.calibration = sample_calibration();
  p.fit_report = {{"method", "ellipse"}, {"rms_radial_residual_v", 1.2e-4}, {"samples", 30000}};
  ASSERT_TRUE(write_params_json(dir / "p.json", p));
  const auto back = read_params_json(dir / "p.json");
  ASSERT_TRUE(back) << back.error().to_string();
  EXPECT_EQ(back->calibration, p.calibration);  // bit-identical doubles
  EXPECT_EQ(back->fit_report, p.fit_report);
  const auto text = common::read_text_file(dir / "p.json");
  EXPECT_NE(text->find("\"format\": \"angle-calib-params\""), std::string::npos);
  EXPECT_NE(text->find("\"version\": 1"), std::string::npos);
  EXPECT_EQ(dir.entries(), 1u);
}

/// A valid document to break in one place.
std::string valid_text() {
  ParamsFile p;
  p.calibration = sample_calibration();
  return params_to_json(p);
}

std::string replace(std::string text, std::string_view from, std::string_view to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

struct BadCase {
  const char* what;
  std::string text;
  IoErrc code;
  const char* message;
};

TEST(ParamsJson, RefusesBadFilesWithPositionPointerAndMessage) {
  const std::string v = valid_text();
  const BadCase cases[] = {
      {"syntax", replace(v, "\"calibrated\": true", "\"calibrated\": tru"), IoErrc::kSyntax,
       "syntax error"},
      {"empty", "", IoErrc::kSyntax, "syntax error"},
      {"not an object", "[1, 2]", IoErrc::kWrongType, "/: expected an object"},
      {"wrong format", replace(v, "angle-calib-params", "something-else"),
       IoErrc::kUnsupportedFormat, "/format: \"something-else\" is not \"angle-calib-params\""},
      {"wrong version", replace(v, "\"version\": 1", "\"version\": 2"), IoErrc::kUnsupportedFormat,
       "/version: version 2 is not supported (this build reads version 1)"},
      {"missing key", replace(v, "\"zero_offset_deg\"", "\"zero_offset\""), IoErrc::kUnknownKey,
       "/calibration/zero_offset: unknown key \"zero_offset\""},
      {"missing electrical key", replace(v, "\"offset_cos_v\": -0.0199999999999,", ""),
       IoErrc::kMissingKey, "/calibration/electrical: missing key \"offset_cos_v\""},
      {"extra key", replace(v, "\"calibrated\": true", "\"calibrated\": true, \"colour\": 3"),
       IoErrc::kUnknownKey, "/calibration/colour: unknown key \"colour\" (known: calibrated,"},
      {"extra top-level key", replace(v, "\"version\": 1", "\"version\": 1, \"x\": {}"),
       IoErrc::kUnknownKey, "/x: unknown key"},
      {"duplicate key",
       replace(v, "\"calibrated\": true", "\"calibrated\": true, \"calibrated\": true"),
       IoErrc::kInvalidValue, "/calibration/calibrated: duplicate key"},
      {"wrong type", replace(v, "\"calibrated\": true", "\"calibrated\": 1"), IoErrc::kWrongType,
       "/calibration/calibrated: expected true or false, found number"},
      {"string number",
       replace(v, "\"zero_offset_deg\": 12.345678901234567", "\"zero_offset_deg\": \"12\""),
       IoErrc::kWrongType, "/calibration/zero_offset_deg: expected a number, found string"},
      {"out of range", replace(v, "\"amplitude_sin_v\": 2.0101010101", "\"amplitude_sin_v\": -2"),
       IoErrc::kOutOfRange, "/calibration/electrical/amplitude_sin_v: -2 is out of range [0, 10]"},
      {"zero amplitude", replace(v, "\"amplitude_cos_v\": 1.9498989898", "\"amplitude_cos_v\": 0"),
       IoErrc::kOutOfRange, "/calibration/electrical/amplitude_cos_v: must be > 0"},
      {"beta", replace(v, "\"beta_rad\": 0.02617993877991494", "\"beta_rad\": 1.0"),
       IoErrc::kOutOfRange, "/calibration/electrical/beta_rad"},
      {"zero offset",
       replace(v, "\"zero_offset_deg\": 12.345678901234567", "\"zero_offset_deg\": 1e3"),
       IoErrc::kOutOfRange, "/calibration/zero_offset_deg: 1000 is out of range [0, 360)"},
      {"zero offset of a full turn",
       replace(v, "\"zero_offset_deg\": 12.345678901234567", "\"zero_offset_deg\": 360.0"),
       IoErrc::kOutOfRange, "/calibration/zero_offset_deg: 360 is out of range [0, 360)"},
      {"negative zero offset",
       replace(v, "\"zero_offset_deg\": 12.345678901234567", "\"zero_offset_deg\": -0.5"),
       IoErrc::kOutOfRange, "/calibration/zero_offset_deg: -0.5 is out of range [0, 360)"},
      {"direction", replace(v, "\"direction\": -1", "\"direction\": 0"), IoErrc::kOutOfRange,
       "/calibration/direction: must be 1 or -1"},
      {"direction fraction", replace(v, "\"direction\": -1", "\"direction\": 1.0"),
       IoErrc::kWrongType, "/calibration/direction: expected an integer"},
      {"mechanical name", replace(v, "\"mechanical\": \"harmonic\"", "\"mechanical\": \"lut\""),
       IoErrc::kInvalidValue, "/calibration/mechanical: \"lut\" is not one of"},
      {"orders not unique", replace(v, "\"order\": 8", "\"order\": 1"), IoErrc::kInvalidValue,
       "/calibration/harmonics/2/order: order 1 appears twice (also /calibration/harmonics/0)"},
      {"order zero", replace(v, "\"order\": 8", "\"order\": 0"), IoErrc::kOutOfRange,
       "/calibration/harmonics/2/order: 0 is out of range [1, 64]"},
      {"order above the run-time limit", replace(v, "\"order\": 8", "\"order\": 65"),
       IoErrc::kOutOfRange, "/calibration/harmonics/2/order: 65 is out of range [1, 64]"},
      {"harmonic without orders", replace(v, "\"order\": 1,", ""), IoErrc::kMissingKey,
       "/calibration/harmonics/0: missing key \"order\""},
      {"table not ascending", replace(v, "\"measured_deg\": 60.1", "\"measured_deg\": 20.1"),
       IoErrc::kInvalidValue, "/calibration/table/2/measured_deg: 20.1 does not ascend from 30.1"},
      {"table spacing", replace(v, "\"measured_deg\": 60.1", "\"measured_deg\": 61.1"),
       IoErrc::kInvalidValue, "31 deg after the previous point: spacing above 30 deg is refused"},
      {"table wrap spacing", replace(v, "\"measured_deg\": 0.1", "\"measured_deg\": 5.1"),
       IoErrc::kInvalidValue,
       "/calibration/table/11: 35 deg from the last point round to the first"},
      {"table at 360", replace(v, "\"measured_deg\": 330.1", "\"measured_deg\": 360.0"),
       IoErrc::kOutOfRange, "/calibration/table/11/measured_deg: 360 is out of range [0, 360)"},
      {"harmonic mode without harmonics",
       R"({"format": "angle-calib-params", "version": 1, "calibration": {"calibrated": true,
        "electrical": {"offset_sin_v": 0, "offset_cos_v": 0, "amplitude_sin_v": 1.98,
        "amplitude_cos_v": 1.98, "beta_rad": 0}, "mechanical": "harmonic", "harmonics": [],
        "table": [], "zero_offset_deg": 0, "direction": 1}})",
       IoErrc::kInvalidValue,
       "/calibration/harmonics: mechanical is \"harmonic\" but there are no"},
      {"fit report not an object", replace(v, "\"fit_report\": {}", "\"fit_report\": 3"),
       IoErrc::kWrongType, "/fit_report: expected an object"},
  };
  TempDir dir;
  for (const auto& c : cases) {
    const auto p = dir.write("p.json", c.text);
    const auto r = read_params_json(p);
    ASSERT_FALSE(r) << c.what;
    EXPECT_EQ(r.error().code, make_error_code(c.code)) << c.what << ": " << r.error().to_string();
    const std::string text = r.error().to_string();
    EXPECT_TRUE(text.starts_with(p.string() + ":")) << c.what << ": " << text;
    EXPECT_GT(r.error().line, 0u) << c.what << ": " << text;
    EXPECT_NE(text.find(c.message), std::string::npos) << c.what << ": " << text;
  }
}

TEST(ParamsJson, PositionsPointAtTheOffendingKey) {
  const std::string v = replace(valid_text(), "\"order\": 8", "\"order\": 1");
  const auto r = parse_params_json(v, "p.json");
  ASSERT_FALSE(r);
  // The line of the third "order" in the pretty-printed text.
  std::size_t at = 0;
  for (int k = 0; k < 3; ++k)
    at = v.find("\"order\"", at + 1);
  const std::size_t line =
      1 + static_cast<std::size_t>(std::count(v.begin(), v.begin() + at, '\n'));
  const std::size_t col = at - v.rfind('\n', at);
  EXPECT_EQ(r.error().line, line);
  EXPECT_EQ(r.error().column, col);
}

}  // namespace
}  // namespace agw::calib::io
