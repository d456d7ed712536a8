// The report's error figures: peak systematic error, RMS and harmonic amplitudes of a known
// error curve.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "calib/tools/report_svg.hpp"

namespace agw::calib::tools {
namespace {

TEST(ErrorCurve, RecoversAKnownHarmonicAndRemovesTheConstant) {
  std::vector<double> x, e;
  for (int i = 0; i < 36000; ++i) {
    const double a = i * 0.01;  // uniform over one turn
    x.push_back(a + 720.0);     // any wrap
    e.push_back(5.0 + 0.3 * std::sin(2 * a * std::numbers::pi / 180) +
                0.01 * std::cos(8 * a * std::numbers::pi / 180));
  }
  const auto c = error_curve(x, e);
  EXPECT_EQ(c.covered_bins, 360u);
  EXPECT_NEAR(c.constant_deg, 5.0, 1e-9);
  // 1° bins average the sine over the bin: amplitude × sinc(order·0.5°) ≈ 1 − 1e-5 for order 2.
  EXPECT_NEAR(c.peak_deg, 0.31, 0.005);
  ASSERT_TRUE(c.has_spectrum);
  EXPECT_NEAR(c.harmonic_amplitude_deg[2], 0.3, 1e-4);
  EXPECT_NEAR(c.harmonic_amplitude_deg[8], 0.01, 1e-4);
  EXPECT_NEAR(c.harmonic_amplitude_deg[3], 0.0, 1e-6);
  EXPECT_NEAR(c.rms_deg, std::sqrt(0.3 * 0.3 / 2 + 0.01 * 0.01 / 2), 1e-4);
}

TEST(ErrorCurve, PartialCoverageHasNoSpectrumAndSkipsNaN) {
  std::vector<double> x = {10.2, 10.7, 20.5, std::nan("")}, e = {1.0, 3.0, 2.0, 1.0};
  const auto c = error_curve(x, e);
  EXPECT_EQ(c.covered_bins, 2u);
  EXPECT_EQ(c.samples, 3u);
  EXPECT_FALSE(c.has_spectrum);
  EXPECT_NEAR(c.constant_deg, 2.0, 1e-12);  // mean of the bin means (2 and 2)
  EXPECT_NEAR(c.peak_deg, 0.0, 1e-12);
}

TEST(ReportSvg, IsOneSvgDocumentWithEveryPanelAndEscapedText) {
  ReportData d;
  d.samples_name = "a<b>&c.csv";
  d.params_name = "p.json";
  d.reference_label = "none";
  d.sample_count = 3;
  d.raw_points = {{1.98, 0.0}, {0.0, 1.98}, {-1.98, 0.0}};
  d.corrected_points = {{1.0, 0.0}, {0.0, 1.001}, {-1.0, 0.0}};
  const std::string svg = render_report_svg(d);
  EXPECT_TRUE(svg.starts_with("<svg "));
  EXPECT_TRUE(svg.ends_with("</svg>\n"));
  EXPECT_NE(svg.find("a&lt;b&gt;&amp;c.csv"), std::string::npos);
  EXPECT_EQ(svg.find("a<b>"), std::string::npos);
  EXPECT_NE(svg.find("Raw Lissajous"), std::string::npos);
  EXPECT_NE(svg.find("no true angle"), std::string::npos);
}

}  // namespace
}  // namespace agw::calib::tools
