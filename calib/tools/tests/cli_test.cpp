// angle-calib as a user runs it: every bad-input case of its contract (calib/tools/DESIGN.md,
// the file formats of calib/io/DESIGN.md) exits with status 2, says file:line and what is wrong,
// and writes no output; a simulate → fit → apply → report round trip works and is accurate.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "calib/io/angles_csv.hpp"
#include "calib/io/params_json.hpp"
#include "calib/io/samples_csv.hpp"

namespace {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "agw-cli-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) ADD_FAILURE() << "mkdtemp";
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  [[nodiscard]] std::string operator/(std::string_view name) const {
    return (path_ / name).string();
  }
  std::string write(std::string_view name, std::string_view text) const {
    std::ofstream(path_ / name, std::ios::binary) << text;
    return *this / name;
  }
  [[nodiscard]] std::size_t entries() const {
    return static_cast<std::size_t>(
        std::distance(fs::directory_iterator(path_), fs::directory_iterator()));
  }

 private:
  fs::path path_;
};

struct Result {
  int status = -1;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s)
    q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Runs angle-calib with `args` (already split), stdout/stderr captured in `dir`.
Result run(const TempDir& dir, std::initializer_list<std::string> args) {
  std::string cmd = quote(ANGLE_CALIB_EXE);
  for (const auto& a : args)
    cmd += " " + quote(a);
  const std::string out = dir / ".stdout", err = dir / ".stderr";
  cmd += " >" + quote(out) + " 2>" + quote(err);
  const int raw = std::system(cmd.c_str());
  Result r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

constexpr std::string_view kHeader = "t_s,sin_p,sin_n,cos_p,cos_n,q0,q1\n";

/// A small valid samples file body: one turn of an ideal sensor, 720 rows.
std::string good_rows(std::size_t rows = 720) {
  std::string s;
  for (std::size_t i = 0; i < rows; ++i) {
    const double th = 360.0 * i / rows * std::numbers::pi / 180.0;
    const double sd = 1.98 * std::sin(2 * th), cd = 1.98 * std::cos(2 * th);
    s += std::to_string(i * 1e-3) + "," + std::to_string(1.65 + sd / 2) + "," +
         std::to_string(1.65 - sd / 2) + "," + std::to_string(1.65 + cd / 2) + "," +
         std::to_string(1.65 - cd / 2) + "," + (std::sin(th) < 0 ? "1" : "0") + "," +
         (std::cos(th) < 0 ? "1" : "0") + "\n";
  }
  return s;
}

struct BadInput {
  const char* what;
  std::string file_text;  ///< written as in.csv
  std::vector<std::string> extra_args;
  std::string where;    ///< expected "in.csv:LINE[:COL]" part of the message
  std::string message;  ///< expected part of the message
};

TEST(AngleCalibCli, EveryBadSamplesFileExitsTwoWithFileLineAndMessageAndWritesNothing) {
  const std::string h(kHeader);
  const std::string body = good_rows();
  const BadInput cases[] = {
      {"missing column",
       "t_s,sin_p,sin_n,cos_p,cos_n,q0\n0,1,1,1,1,0\n",
       {},
       "in.csv:1:",
       "missing column 'q1'"},
      {"non-number",
       h + "0,1,1,1,1,0,0\n0.001,1,x1,1,1,0,0\n",
       {},
       "in.csv:3:9",
       "column sin_n: 'x1' is not a number"},
      {"NaN",
       h + "0,1,1,1,1,0,0\n0.001,1,1,NaN,1,0,0\n",
       {},
       "in.csv:3:11",
       "column cos_p: 'NaN' is not a finite number"},
      {"t_s not increasing",
       h + "0,1,1,1,1,0,0\n0.002,1,1,1,1,0,0\n0.001,1,1,1,1,0,0\n",
       {},
       "in.csv:4:1",
       "t_s 0.001 is not greater than 0.002 on line 3"},
      {"empty file", "", {}, "in.csv:1:1", "empty file"},
      {"header only", h, {}, "in.csv:2:", "no data rows"},
      {"q0 not a bit", h + "0,1,1,1,1,7,0\n", {}, "in.csv:2:11", "must be 0 or 1"},
      {"wrong field count", h + "0,1,1,1,1,0\n", {}, "in.csv:2:", "expected 7 fields"},
      {"missing reference column",
       h + body,
       {"--reference", "column:encoder_deg"},
       "in.csv:1:",
       "missing column 'encoder_deg'"},
      {"too little arc for the ellipse",
       h + good_rows(720).substr(0, 0) +
           [] {
             std::string s;  // 20 samples over 2° of field angle: 4° electrical
             for (int i = 0; i < 20; ++i) {
               const double a = 2 * (0.1 * i) * std::numbers::pi / 180;
               s += std::to_string(i * 1e-3) + "," + std::to_string(1.65 + 0.99 * std::sin(a)) +
                    "," + std::to_string(1.65 - 0.99 * std::sin(a)) + "," +
                    std::to_string(1.65 + 0.99 * std::cos(a)) + "," +
                    std::to_string(1.65 - 0.99 * std::cos(a)) + ",0,0\n";
             }
             return s;
           }(),
       {},
       "in.csv:2-21",
       "too little data or angular coverage for the method"},
      {"half a turn for harmonics",
       h + good_rows(720).substr(0, good_rows(720).size() / 2),
       {"--reference", "constant-speed"},
       "in.csv:2-",
       "too little data or angular coverage"},
  };
  for (const auto& c : cases) {
    TempDir dir;
    const std::string in = dir.write("in.csv", c.file_text);
    std::vector<std::string> args = {"fit", "--in", in, "--out", dir / "p.json"};
    args.insert(args.end(), c.extra_args.begin(), c.extra_args.end());
    std::string cmd;
    Result r;
    switch (args.size()) {  // initializer_list needs a fixed arity
      case 5:
        r = run(dir, {args[0], args[1], args[2], args[3], args[4]});
        break;
      case 7:
        r = run(dir, {args[0], args[1], args[2], args[3], args[4], args[5], args[6]});
        break;
      default:
        FAIL() << "arity";
    }
    EXPECT_EQ(r.status, 2) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find(dir / c.where), std::string::npos) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.what << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir / "p.json")) << c.what;
    EXPECT_EQ(dir.entries(), 1u) << c.what << ": only in.csv, no temporary left";
  }
}

TEST(AngleCalibCli, ApplyAndReportRefuseBadInputTooAndWriteNothing) {
  TempDir dir;
  const std::string good = dir.write("good.csv", std::string(kHeader) + good_rows());
  const std::string bad =
      dir.write("bad.csv", std::string(kHeader) + "0,1,1,1,1,0,0\n0,1,1,1,1,0,0\n");
  ASSERT_EQ(run(dir, {"fit", "--in", good, "--out", dir / "p.json"}).status, 0);
  const std::string params = slurp(dir / "p.json");
  std::string dup = params;
  const auto at = dup.find("\"calibrated\": true");
  ASSERT_NE(at, std::string::npos);
  dup.replace(at, 18, "\"calibrated\": \"yes\"");
  const std::string bad_params = dir.write("bad.json", dup);

  for (const std::string cmd : {"apply", "report"}) {
    const std::string out = dir / (cmd == "apply" ? "a.csv" : "r.svg");
    auto r = run(dir, {cmd, "--in", bad, "--params", dir / "p.json", "--out", out});
    EXPECT_EQ(r.status, 2) << cmd;
    EXPECT_NE(r.err.find(bad + ":3:1: t_s 0 is not greater than 0"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    r = run(dir, {cmd, "--in", good, "--params", bad_params, "--out", out});
    EXPECT_EQ(r.status, 2) << cmd;
    EXPECT_NE(r.err.find(bad_params + ":"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("/calibration/calibrated: expected true or false"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(out));
    r = run(dir, {cmd, "--in", good, "--params", dir / "missing.json", "--out", out});
    EXPECT_EQ(r.status, 2) << cmd;
    EXPECT_NE(r.err.find("missing.json: cannot open: No such file or directory"), std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(AngleCalibCli, UsageErrorsExitTwo) {
  TempDir dir;
  const std::string good = dir.write("good.csv", std::string(kHeader) + good_rows());
  const std::string p = dir / "p.json";
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const Case cases[] = {
      {{"fit", "--in", good}, "--out is required"},
      {{"fit", "--in", good, "--out", p, "--method", "lsq"},
       "--method: 'lsq' is not ellipse or minmax"},
      {{"fit", "--in", good, "--out", p, "--reference", "encoder"}, "--reference: 'encoder'"},
      {{"fit", "--in", good, "--out", p, "--harmonics", "1-8"}, "need a reference"},
      {{"fit", "--in", good, "--out", p, "--reference", "constant-speed", "--harmonics", "0-3"},
       "--harmonics: '0-3' is not a list of orders"},
      {{"fit", "--in", good, "--out", p, "--reference", "constant-speed", "--harmonics", "1-8",
        "--table", "36"},
       "exclude each other"},
      {{"fit", "--in", good, "--out", p, "--reference", "constant-speed", "--motion", "spline:0.5"},
       "--motion: 'spline:0.5' is not spline:K (K >= 1)"},
      {{"fit", "--in", good, "--out", p, "--reference", "constant-speed", "--motion", "cubic"},
       "--motion: 'cubic'"},
      {{"fit", "--in", good, "--out", p, "--reference", "constant-speed", "--ripple-tones", "4"},
       "--ripple-tones: 4 is above 3"},
      {{"fit", "--in", good, "--out", p, "--reference", "constant-speed", "--max-unexplained",
        "-1"},
       "--max-unexplained: must be a positive angle"},
      {{"simulate", "--scenario", "no-such-scenario", "--out", dir / "s.csv"},
       "no-such-scenario: neither a scenario file nor a built-in scenario"},
      {{"simulate", "--scenario", "app-note"}, "--out is required"},
      {{"frobnicate"}, "A subcommand is required"},
  };
  for (const auto& c : cases) {
    std::string cmd = quote(ANGLE_CALIB_EXE);
    for (const auto& a : c.args)
      cmd += " " + quote(a);
    cmd += " >/dev/null 2>" + quote(dir / "err");
    const int raw = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(raw));
    EXPECT_EQ(WEXITSTATUS(raw), 2) << c.args[0];
    const std::string err = slurp(dir / "err");
    EXPECT_NE(err.find(c.message), std::string::npos) << c.message << " in: " << err;
    EXPECT_FALSE(fs::exists(p));
    EXPECT_FALSE(fs::exists(dir / "s.csv"));
  }
}

TEST(AngleCalibCli, ScenarioFileErrorsNameTheLine) {
  TempDir dir;
  const std::string sc = dir.write("s.toml", "base = \"app-note\"\n[bridge]\nofset_sin_v = 0.1\n");
  const auto r = run(dir, {"simulate", "--scenario", sc, "--out", dir / "s.csv"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find(sc + ":3:1: unknown key 'ofset_sin_v' in bridge"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "s.csv"));
}

/// Peak of |mean error| over 1° bins of the true angle, mean removed (the accuracy metric of
/// calib/bench/accuracy.hpp).
double peak_systematic_error(const std::vector<agw::calib::AngleOutput>& angles,
                             const std::vector<double>& shaft_deg) {
  std::array<double, 360> sum{};
  std::array<int, 360> n{};
  for (std::size_t i = 0; i < angles.size(); ++i) {
    const double e = angles[i].position_deg - shaft_deg[i];
    double w = std::fmod(shaft_deg[i], 360.0);
    if (w < 0) w += 360.0;
    const auto b = std::min<std::size_t>(359, static_cast<std::size_t>(w));
    sum[b] += e;
    ++n[b];
  }
  double mean = 0.0;
  for (std::size_t b = 0; b < 360; ++b) {
    EXPECT_GT(n[b], 0) << "bin " << b << " not covered";
    mean += sum[b] / std::max(1, n[b]) / 360.0;
  }
  double peak = 0.0;
  for (std::size_t b = 0; b < 360; ++b)
    peak = std::max(peak, std::abs(sum[b] / std::max(1, n[b]) - mean));
  return peak;
}

TEST(AngleCalibCli, SimulateFitApplyReportRoundTrip) {
  TempDir dir;
  const std::string cal = dir / "cal.csv", eval = dir / "eval.csv", params = dir / "p.json",
                    angles = dir / "angles.csv", report = dir / "report.svg";
  auto r = run(dir, {"simulate", "--scenario", "app-note", "--out", cal});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("30000 samples"), std::string::npos) << r.out;
  r = run(dir, {"simulate", "--scenario", "app-note-eval", "--out", eval});
  ASSERT_EQ(r.status, 0) << r.err;
  r = run(dir, {"fit", "--in", cal, "--out", params, "--reference", "constant-speed"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto p = agw::calib::io::read_params_json(params);
  ASSERT_TRUE(p) << p.error().to_string();
  EXPECT_TRUE(p->calibration.calibrated);
  EXPECT_EQ(p->calibration.mechanical, agw::calib::MechanicalCorrection::kHarmonic);
  EXPECT_EQ(p->calibration.harmonics.count, 8);  // default orders 1-8
  // The simulated offsets come back (0.5 mV: 30 000 samples of 0.7 mV noise, ellipse fit).
  EXPECT_NEAR(p->calibration.electrical.offset_sin, 0.030, 0.5e-3);
  EXPECT_NEAR(p->calibration.electrical.offset_cos, -0.020, 0.5e-3);

  r = run(dir, {"apply", "--in", eval, "--params", params, "--out", angles});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto a = agw::calib::io::read_angles_csv(angles);
  ASSERT_TRUE(a) << a.error().to_string();
  agw::calib::io::SamplesReadOptions opt;
  opt.columns = {"shaft_deg"};
  const auto truth = agw::calib::io::read_samples_csv(eval, opt);
  ASSERT_TRUE(truth);
  ASSERT_EQ(a->size(), truth->samples.size());
  const auto& shaft = *truth->column("shaft_deg");
  // No 180° flip and no lost turn anywhere: every sample within 0.2° of the truth (after the
  // constant zero offset of the constant-speed calibration).
  const double zero = (*a)[0].position_deg - shaft[0];
  double worst = 0.0;
  for (std::size_t i = 0; i < a->size(); ++i) {
    worst = std::max(worst, std::abs((*a)[i].position_deg - shaft[i] - zero));
    ASSERT_EQ((*a)[i].flags, 0u) << i;
  }
  EXPECT_LT(worst, 0.2);
  // The accuracy target: ≤ 0.01° peak systematic error for ellipse + harmonics.
  EXPECT_LT(peak_systematic_error(*a, shaft), 0.01);

  r = run(dir, {"report", "--in", eval, "--params", params, "--out", report});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string svg = slurp(report);
  EXPECT_TRUE(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
  EXPECT_TRUE(svg.ends_with("</svg>\n"));
  for (const char* panel :
       {"Raw Lissajous", "Corrected Lissajous", "Error harmonics", "Angle error before calibration",
        "Angle error after calibration", "Fit report", "column shaft_deg"})
    EXPECT_NE(svg.find(panel), std::string::npos) << panel;
}

TEST(AngleCalibCli, TableAndMinMaxAndColumnReferenceWork) {
  TempDir dir;
  const std::string cal = dir / "cal.csv", params = dir / "p.json";
  ASSERT_EQ(run(dir, {"simulate", "--scenario", "app-note", "--out", cal, "--seed", "7"}).status,
            0);
  auto r = run(dir, {"fit", "--in", cal, "--out", params, "--method", "minmax", "--reference",
                     "column:shaft_deg", "--table", "36"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto p = agw::calib::io::read_params_json(params);
  ASSERT_TRUE(p) << p.error().to_string();
  EXPECT_EQ(p->calibration.mechanical, agw::calib::MechanicalCorrection::kTable);
  EXPECT_EQ(p->calibration.table.count, 36);
  EXPECT_EQ(p->fit_report["method"], "minmax");
  r = run(dir, {"fit", "--in", cal, "--out", params, "--reference", "none"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(agw::calib::io::read_params_json(params)->calibration.mechanical,
            agw::calib::MechanicalCorrection::kNone);
}

TEST(AngleCalibCli, SelfCalibrationOnADriveShowsTheMotionAndTheReportPlotsTheSpeed) {
  TempDir dir;
  const std::string cal = dir / "drive.csv", params = dir / "p.json", report = dir / "r.svg";
  ASSERT_EQ(run(dir, {"simulate", "--scenario", "drive-ramp-ripple", "--out", cal}).status, 0);
  auto r = run(dir, {"fit", "--in", cal, "--out", params, "--reference", "constant-speed"});
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* line : {"motion: 5.00 revolutions", "ripple: 7.300 Hz", "4.99", "residual:"})
    EXPECT_NE(r.out.find(line), std::string::npos) << line << " in: " << r.out;
  const auto p = agw::calib::io::read_params_json(params);
  ASSERT_TRUE(p) << p.error().to_string();
  const auto& m = p->fit_report["motion"];
  ASSERT_TRUE(m.is_object());
  EXPECT_NEAR(m["start_speed_dps"].get<double>(), 648.0, 5.0);
  EXPECT_NEAR(m["ripple_tones"][0]["frequency_hz"].get<double>(), 7.3, 0.01);
  EXPECT_EQ(m["speed_profile"]["t_s"].size(), agw::calib::kSpeedProfilePoints);
  EXPECT_EQ(m["warnings"], "none");
  r = run(dir, {"report", "--in", cal, "--params", params, "--out", report});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string svg = slurp(report);
  EXPECT_NE(svg.find("Fitted speed (self-calibration)"), std::string::npos);
  EXPECT_NE(svg.find("ripple 7.30 Hz"), std::string::npos);
  // A report of a calibration without the motion model says so in the speed panel.
  ASSERT_EQ(
      run(dir, {"fit", "--in", cal, "--out", params, "--reference", "column:shaft_deg"}).status, 0);
  ASSERT_EQ(run(dir, {"report", "--in", cal, "--params", params, "--out", report}).status, 0);
  EXPECT_NE(slurp(report).find("no motion model in the PARAMS file"), std::string::npos);
}

TEST(AngleCalibCli, SelfCalibrationRefusalsNameWhatIsMissingAndWriteNothing) {
  TempDir dir;
  struct Case {
    const char* scenario;
    const char* message;
    const char* figures;
  };
  const Case cases[] = {
      {"drive-stop", "the shaft stopped", "slowest"},
      {"drive-reversal", "the shaft turned backwards", "range"},
  };
  for (const auto& c : cases) {
    const std::string cal = dir / (std::string(c.scenario) + ".csv");
    ASSERT_EQ(run(dir, {"simulate", "--scenario", c.scenario, "--out", cal}).status, 0);
    const auto r =
        run(dir, {"fit", "--in", cal, "--out", dir / "p.json", "--reference", "constant-speed"});
    EXPECT_EQ(r.status, 2) << c.scenario;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.figures), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(":2-"), std::string::npos) << r.err;  // the rows used
    EXPECT_FALSE(fs::exists(dir / "p.json"));
  }
  // The same stop with the old model (--motion line) is refused too: a stop is never a
  // constant speed.
  const auto line = run(dir, {"fit", "--in", dir / "drive-stop.csv", "--out", dir / "p.json",
                              "--reference", "constant-speed", "--motion", "line"});
  EXPECT_EQ(line.status, 2);
}

TEST(AngleCalibCli, SimulateListsAndPrintsScenarios) {
  TempDir dir;
  auto r = run(dir, {"simulate", "--list"});
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("app-note-eval"), std::string::npos);
  EXPECT_NE(r.out.find("fault-saturation"), std::string::npos);
  r = run(dir, {"simulate", "--scenario", "fault-hall-stuck", "--print-scenario"});
  EXPECT_EQ(r.status, 0);
  const std::string toml = dir.write("x.toml", r.out);
  r = run(dir, {"simulate", "--scenario", toml, "--out", dir / "x.csv", "--no-truth"});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string csv = slurp(dir / "x.csv");
  EXPECT_TRUE(csv.starts_with("t_s,sin_p,sin_n,cos_p,cos_n,q0,q1\n"));
}

}  // namespace
