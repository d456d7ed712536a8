// calib/tools/src/report_svg.cpp — error curves and the hand-written SVG of the report.
#include "calib/tools/report_svg.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace agw::calib::tools {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double wrap360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0.0) w += 360.0;
  return w >= 360.0 ? 0.0 : w;
}

std::string xml_escape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

/// A 1-2-5 step giving about `n` intervals over `range`.
double nice_step(double range, int n) {
  if (!(range > 0.0)) return 1.0;
  const double raw = range / n;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * p) return m * p;
  return 10.0 * p;
}

std::string tick_label(double v, double step) {
  if (std::abs(v) < step * 1e-6) return "0";
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  return fmt::format("{:.{}f}", v, decimals);
}

class Svg {
 public:
  Svg(double width, double height) {
    out_ = fmt::format(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" "
        "viewBox=\"0 0 {0} {1}\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n"
        "<rect width=\"{0}\" height=\"{1}\" fill=\"#ffffff\"/>\n",
        width, height);
  }
  void rect(double x, double y, double w, double h, std::string_view fill,
            std::string_view stroke = "none", double sw = 1.0) {
    out_ += fmt::format(
        "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\" "
        "stroke=\"{}\" stroke-width=\"{}\"/>\n",
        x, y, w, h, fill, stroke, sw);
  }
  void line(double x1, double y1, double x2, double y2, std::string_view stroke, double sw = 1.0,
            std::string_view dash = "") {
    out_ += fmt::format(
        "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" "
        "stroke-width=\"{}\"{}/>\n",
        x1, y1, x2, y2, stroke, sw,
        dash.empty() ? std::string() : fmt::format(" stroke-dasharray=\"{}\"", dash));
  }
  void polyline(const std::vector<std::pair<double, double>>& pts, std::string_view stroke,
                double sw, std::string_view dash = "") {
    if (pts.size() < 2) return;
    out_ += "<polyline fill=\"none\" stroke-linejoin=\"round\" points=\"";
    for (const auto& [x, y] : pts)
      out_ += fmt::format("{:.1f},{:.1f} ", x, y);
    out_ +=
        fmt::format("\" stroke=\"{}\" stroke-width=\"{}\"{}/>\n", stroke, sw,
                    dash.empty() ? std::string() : fmt::format(" stroke-dasharray=\"{}\"", dash));
  }
  void polygon(const std::vector<std::pair<double, double>>& pts, std::string_view fill,
               double opacity) {
    if (pts.size() < 3) return;
    out_ += "<polygon points=\"";
    for (const auto& [x, y] : pts)
      out_ += fmt::format("{:.1f},{:.1f} ", x, y);
    out_ += fmt::format("\" fill=\"{}\" fill-opacity=\"{}\" stroke=\"none\"/>\n", fill, opacity);
  }
  /// Many small dots as one path (round caps of zero-length segments): compact and fast.
  void dots(const std::vector<std::pair<double, double>>& pts, std::string_view colour, double size,
            double opacity) {
    if (pts.empty()) return;
    out_ += "<path d=\"";
    for (const auto& [x, y] : pts)
      out_ += fmt::format("M{:.1f} {:.1f}h0", x, y);
    out_ += fmt::format(
        "\" stroke=\"{}\" stroke-width=\"{}\" stroke-linecap=\"round\" stroke-opacity=\"{}\" "
        "fill=\"none\"/>\n",
        colour, size, opacity);
  }
  void text(double x, double y, std::string_view s, double size = 12,
            std::string_view anchor = "start", std::string_view fill = "#222222",
            std::string_view weight = "normal") {
    out_ += fmt::format(
        "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"{}\" text-anchor=\"{}\" fill=\"{}\" "
        "font-weight=\"{}\" xml:space=\"preserve\">{}</text>\n",
        x, y, size, anchor, fill, weight, xml_escape(s));
  }
  void vertical_text(double x, double y, std::string_view s, double size = 12) {
    out_ += fmt::format(
        "<text x=\"{0:.1f}\" y=\"{1:.1f}\" font-size=\"{2}\" text-anchor=\"middle\" "
        "fill=\"#444444\" transform=\"rotate(-90 {0:.1f} {1:.1f})\">{3}</text>\n",
        x, y, size, xml_escape(s));
  }
  std::string finish() { return out_ + "</svg>\n"; }

 private:
  std::string out_;
};

/// A plot area: data ranges mapped onto a pixel rectangle (y up).
struct Axes {
  double px, py, pw, ph;
  double x0, x1, y0, y1;
  [[nodiscard]] double X(double x) const { return px + (x - x0) / (x1 - x0) * pw; }
  [[nodiscard]] double Y(double y) const { return py + ph - (y - y0) / (y1 - y0) * ph; }
  [[nodiscard]] double clampY(double y) const { return Y(std::clamp(y, y0, y1)); }
};

void frame(Svg& svg, const Axes& a, std::string_view title, std::string_view xlabel,
           std::string_view ylabel, double xstep, double ystep, bool log_y = false) {
  svg.text(a.px, a.py - 10, title, 14, "start", "#111111", "bold");
  svg.rect(a.px, a.py, a.pw, a.ph, "#fbfbfd", "#c8c8d0");
  const double xs = std::ceil(a.x0 / xstep - 1e-9) * xstep;
  for (double x = xs; x <= a.x1 + 1e-9 * xstep; x += xstep) {
    svg.line(a.X(x), a.py, a.X(x), a.py + a.ph, "#e6e6ee");
    svg.text(a.X(x), a.py + a.ph + 15, tick_label(x, xstep), 10, "middle", "#555555");
  }
  if (log_y) {
    for (double e = a.y0; e <= a.y1 + 1e-9; e += 1.0) {
      svg.line(a.px, a.Y(e), a.px + a.pw, a.Y(e), "#e6e6ee");
      svg.text(a.px - 6, a.Y(e) + 4, fmt::format("1e{}", static_cast<int>(e)), 10, "end",
               "#555555");
    }
  } else {
    const double ys = std::ceil(a.y0 / ystep - 1e-9) * ystep;
    for (double y = ys; y <= a.y1 + 1e-9 * ystep; y += ystep) {
      svg.line(a.px, a.Y(y), a.px + a.pw, a.Y(y), std::abs(y) < 1e-12 ? "#b0b0bb" : "#e6e6ee");
      svg.text(a.px - 6, a.Y(y) + 4, tick_label(y, ystep), 10, "end", "#555555");
    }
  }
  svg.text(a.px + a.pw / 2, a.py + a.ph + 32, xlabel, 11, "middle", "#444444");
  svg.vertical_text(a.px - 44, a.py + a.ph / 2, ylabel, 11);
}

std::vector<std::pair<double, double>> decimate(const std::vector<std::pair<double, double>>& p,
                                                std::size_t max_points) {
  if (p.size() <= max_points) return p;
  std::vector<std::pair<double, double>> out;
  const double step = static_cast<double>(p.size()) / static_cast<double>(max_points);
  for (std::size_t k = 0; k < max_points; ++k)
    out.push_back(p[static_cast<std::size_t>(k * step)]);
  return out;
}

void raw_lissajous(Svg& svg, const ReportData& d, double x, double y, double size) {
  double r = 0.1;
  for (const auto& [c, s] : d.raw_points)
    r = std::max({r, std::abs(c), std::abs(s)});
  r *= 1.12;
  const double step = nice_step(2 * r, 6);
  const Axes a{x, y, size, size, -r, r, -r, r};
  frame(svg, a, "Raw Lissajous", "cos_p − cos_n (V)", "sin_p − sin_n (V)", step, step);
  std::vector<std::pair<double, double>> px;
  for (const auto& [c, s] : decimate(d.raw_points, 4000))
    px.emplace_back(a.X(c), a.Y(s));
  svg.dots(px, "#3465a4", 2.2, 0.35);
  // The fitted ellipse of the calibration (the model of calib/electrical.hpp).
  const auto& e = d.calibration.electrical;
  std::vector<std::pair<double, double>> ellipse;
  for (int k = 0; k <= 180; ++k) {
    const double phi = 2.0 * k * kDeg;
    ellipse.emplace_back(a.X(e.offset_cos + e.amplitude_cos * std::cos(phi)),
                         a.Y(e.offset_sin + e.amplitude_sin * std::sin(phi + e.beta_rad)));
  }
  svg.polyline(ellipse, "#cc0000", 1.2, "5 4");
  svg.line(a.X(e.offset_cos) - 6, a.Y(e.offset_sin), a.X(e.offset_cos) + 6, a.Y(e.offset_sin),
           "#cc0000", 1.4);
  svg.line(a.X(e.offset_cos), a.Y(e.offset_sin) - 6, a.X(e.offset_cos), a.Y(e.offset_sin) + 6,
           "#cc0000", 1.4);
  svg.text(x + 8, y + 18, "• samples", 11, "start", "#3465a4");
  svg.text(x + 8, y + 33, "— fitted ellipse, + centre (offsets)", 11, "start", "#cc0000");
}

void corrected_lissajous(Svg& svg, const ReportData& d, double x, double y, double size) {
  double worst = 0.0;
  for (const auto& [c, s] : d.corrected_points)
    worst = std::max(worst, std::abs(std::hypot(c, s) - 1));
  // Magnify the radial error so that the worst point sits 15 % off the circle.
  double magnify = 1.0;
  if (worst > 0.0) {
    magnify = std::clamp(0.15 / worst, 1.0, 1e5);
    const double p = std::pow(10.0, std::floor(std::log10(magnify)));
    magnify = magnify >= 5 * p ? 5 * p : magnify >= 2 * p ? 2 * p : p;
  }
  const Axes a{x, y, size, size, -1.3, 1.3, -1.3, 1.3};
  frame(svg, a, "Corrected Lissajous", "cos 2θ", "sin 2θ", 0.5, 0.5);
  std::vector<std::pair<double, double>> circle;
  for (int k = 0; k <= 180; ++k)
    circle.emplace_back(a.X(std::cos(2.0 * k * kDeg)), a.Y(std::sin(2.0 * k * kDeg)));
  std::vector<std::pair<double, double>> px;
  for (const auto& [c, s] : decimate(d.corrected_points, 4000)) {
    const double r = std::hypot(c, s);
    if (!(r > 0.0)) continue;
    const double shown = 1.0 + (r - 1.0) * magnify;
    px.emplace_back(a.X(c / r * shown), a.Y(s / r * shown));
  }
  svg.dots(px, "#4e9a06", 2.2, 0.35);
  svg.polyline(circle, "#555555", 1.0);
  svg.text(x + 8, y + 18, fmt::format("radial error shown ×{:g}", magnify), 11, "start", "#4e9a06");
  svg.text(x + 8, y + 33, fmt::format("worst |r − 1| = {:.3g}", worst), 11, "start", "#555555");
}

void spectrum(Svg& svg, const ReportData& d, double x, double y, double w, double h) {
  const Axes a{x, y, w, h, 0.5, kSpectrumOrders + 0.5, -5.0, 1.0};
  frame(svg, a, "Error harmonics (amplitude, deg)", "harmonic order of the mechanical angle",
        "amplitude (deg, log)", 1.0, 1.0, true);
  if (!d.has_error_curves || !d.before.has_spectrum || !d.after.has_spectrum) {
    svg.text(x + w / 2, y + h / 2, "needs a reference and all 360 one-degree bins", 12, "middle",
             "#888888");
    return;
  }
  const double bar = w / kSpectrumOrders * 0.36;
  for (std::size_t k = 1; k <= kSpectrumOrders; ++k) {
    const double b = std::log10(std::max(d.before.harmonic_amplitude_deg[k], 1e-5));
    const double f = std::log10(std::max(d.after.harmonic_amplitude_deg[k], 1e-5));
    const double xc = a.X(static_cast<double>(k));
    svg.rect(xc - bar, a.clampY(b), bar, a.Y(-5.0) - a.clampY(b), "#ef2929");
    svg.rect(xc, a.clampY(f), bar, a.Y(-5.0) - a.clampY(f), "#4e9a06");
  }
  svg.rect(x + w - 150, y + 8, 10, 10, "#ef2929");
  svg.text(x + w - 135, y + 17, "before calibration", 11);
  svg.rect(x + w - 150, y + 24, 10, 10, "#4e9a06");
  svg.text(x + w - 135, y + 33, "after calibration", 11);
}

void error_panel(Svg& svg, const ErrorCurve& e, std::string_view title, std::string_view colour,
                 std::string_view band, double x, double y, double w, double h) {
  double m = 1e-6;
  for (std::size_t b = 0; b < 360; ++b)
    if (e.count[b] > 0) m = std::max({m, std::abs(e.lo[b]), std::abs(e.hi[b])});
  m *= 1.1;
  const double step = nice_step(2 * m, 6);
  m = std::ceil(m / step) * step;
  const Axes a{x, y, w, h, 0.0, 360.0, -m, m};
  frame(svg, a, title, "true angle (deg)", "angle error (deg)", 45.0, step);
  // One band + line per run of covered bins.
  std::size_t b = 0;
  while (b < 360) {
    while (b < 360 && e.count[b] == 0)
      ++b;
    std::vector<std::pair<double, double>> upper, lower, mean;
    while (b < 360 && e.count[b] > 0) {
      const double xc = a.X(b + 0.5);
      upper.emplace_back(xc, a.Y(e.hi[b]));
      lower.emplace_back(xc, a.Y(e.lo[b]));
      mean.emplace_back(xc, a.Y(e.mean[b]));
      ++b;
    }
    std::vector<std::pair<double, double>> poly = upper;
    poly.insert(poly.end(), lower.rbegin(), lower.rend());
    svg.polygon(poly, band, 0.45);
    svg.polyline(mean, colour, 1.6);
  }
  svg.text(x + w - 8, y + 18,
           fmt::format("peak systematic {:.4g}°   RMS {:.4g}°", e.peak_deg, e.rms_deg), 12, "end",
           colour, "bold");
  svg.text(x + w - 8, y + 33, "line: mean per 1° bin (zero removed); band: min…max", 10, "end",
           "#666666");
}

void speed_panel(Svg& svg, const ReportData& d, double x, double y, double w, double h) {
  if (d.speed_profile.size() < 2) {
    svg.text(x, y - 10, "Fitted speed", 14, "start", "#111111", "bold");
    svg.rect(x, y, w, h, "#fbfbfd", "#c8c8d0");
    svg.text(x + w / 2, y + h / 2, "no motion model in the PARAMS file", 12, "middle", "#888888");
    svg.text(x + w / 2, y + h / 2 + 16, "(self-calibration: --reference constant-speed)", 11,
             "middle", "#888888");
    return;
  }
  double t0 = d.speed_profile.front().first, t1 = d.speed_profile.back().first;
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& [t, v] : d.speed_profile) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  const double mid = 0.5 * (lo + hi);
  const double half = std::max(0.5 * (hi - lo) * 1.15, 0.02 * std::fabs(mid) + 1e-3);
  if (!(t1 > t0)) t1 = t0 + 1.0;
  const Axes a{x, y, w, h, t0, t1, mid - half, mid + half};
  frame(svg, a, "Fitted speed (self-calibration)", "time (s)", "speed (deg/s)",
        nice_step(t1 - t0, 5), nice_step(2 * half, 5));
  std::vector<std::pair<double, double>> px;
  for (const auto& [t, v] : d.speed_profile)
    px.emplace_back(a.X(t), a.Y(v));
  svg.polyline(px, "#204a87", 1.6);
  if (!d.speed_caption.empty())
    svg.text(x + w - 8, y + 18, d.speed_caption, 11, "end", "#204a87", "bold");
}

/// key: value lines of a JSON object (nested keys joined with '.').
void flatten(const nlohmann::ordered_json& j, const std::string& prefix,
             std::vector<std::string>& out) {
  for (const auto& [k, v] : j.items()) {
    const std::string key = prefix.empty() ? k : prefix + "." + k;
    if (v.is_object()) {
      flatten(v, key, out);
    } else if (v.is_array()) {
      out.push_back(fmt::format("{}: [{} values]", key, v.size()));
    } else if (v.is_number_float()) {
      out.push_back(fmt::format("{}: {:.6g}", key, v.get<double>()));
    } else if (v.is_string()) {
      out.push_back(fmt::format("{}: {}", key, v.get<std::string>()));
    } else {
      out.push_back(fmt::format("{}: {}", key, v.dump()));
    }
  }
}

std::string flag_names(std::uint32_t f) {
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
      {calib::health::kRadiusOutOfRange, "radius"},
      {calib::health::kOffsetDrift, "offset-drift"},
      {calib::health::kHallMismatch, "hall"},
      {calib::health::kSaturated, "saturated"},
      {calib::health::kDiagnosticBand, "diag-band"},
      {calib::health::kSignalStuck, "stuck"},
      {calib::health::kNotCalibrated, "not-calibrated"}};
  std::string out;
  for (const auto& [bit, name] : kNames)
    if (f & bit) out += fmt::format("{}{}", out.empty() ? "" : ", ", name);
  return out.empty() ? "none" : out;
}

void text_column(Svg& svg, double x, double y, std::string_view title,
                 const std::vector<std::string>& lines, std::size_t max_lines = 13) {
  svg.text(x, y, title, 14, "start", "#111111", "bold");
  for (std::size_t k = 0; k < lines.size() && k < max_lines; ++k)
    svg.text(x, y + 20 + 16.0 * static_cast<double>(k), lines[k], 11.5, "start", "#333333");
  if (lines.size() > max_lines)
    svg.text(x, y + 20 + 16.0 * static_cast<double>(max_lines),
             fmt::format("… {} more in the PARAMS file", lines.size() - max_lines), 11, "start",
             "#888888");
}

}  // namespace

ErrorCurve error_curve(std::span<const double> true_deg, std::span<const double> error_deg) {
  ErrorCurve e;
  std::array<double, 360> sum{};
  e.lo.fill(std::numeric_limits<double>::infinity());
  e.hi.fill(-std::numeric_limits<double>::infinity());
  const std::size_t n = std::min(true_deg.size(), error_deg.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(true_deg[i]) || !std::isfinite(error_deg[i])) continue;
    const auto b = std::min<std::size_t>(359, static_cast<std::size_t>(wrap360(true_deg[i])));
    sum[b] += error_deg[i];
    e.lo[b] = std::min(e.lo[b], error_deg[i]);
    e.hi[b] = std::max(e.hi[b], error_deg[i]);
    ++e.count[b];
    ++e.samples;
  }
  double total = 0.0;
  for (std::size_t b = 0; b < 360; ++b) {
    if (e.count[b] == 0) {
      e.lo[b] = e.hi[b] = 0.0;
      continue;
    }
    e.mean[b] = sum[b] / e.count[b];
    total += e.mean[b];
    ++e.covered_bins;
  }
  if (e.covered_bins == 0) return e;
  e.constant_deg = total / static_cast<double>(e.covered_bins);
  for (std::size_t b = 0; b < 360; ++b) {
    if (e.count[b] == 0) continue;
    e.mean[b] -= e.constant_deg;
    e.lo[b] -= e.constant_deg;
    e.hi[b] -= e.constant_deg;
    e.peak_deg = std::max(e.peak_deg, std::abs(e.mean[b]));
  }
  double sq = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(true_deg[i]) || !std::isfinite(error_deg[i])) continue;
    const double r = error_deg[i] - e.constant_deg;
    sq += r * r;
  }
  e.rms_deg = std::sqrt(sq / static_cast<double>(e.samples));
  if (e.covered_bins == 360) {
    e.has_spectrum = true;
    for (std::size_t k = 1; k <= kSpectrumOrders; ++k) {
      double c = 0.0, s = 0.0;
      for (std::size_t b = 0; b < 360; ++b) {
        const double ang = static_cast<double>(k) * (b + 0.5) * kDeg;
        c += e.mean[b] * std::cos(ang);
        s += e.mean[b] * std::sin(ang);
      }
      e.harmonic_amplitude_deg[k] = std::hypot(c, s) * 2.0 / 360.0;
    }
  }
  return e;
}

std::string render_report_svg(const ReportData& d) {
  constexpr double W = 1290, H = 1040;
  Svg svg(W, H);
  svg.text(40, 38, "angle-calib report", 24, "start", "#111111", "bold");
  svg.text(290, 38, fmt::format("{}  ·  {}", d.samples_name, d.params_name), 14, "start",
           "#444444");
  svg.text(40, 62,
           fmt::format("{} samples over {:.3f} s  ·  true angle: {}  ·  flags after calibration: "
                       "{}  ·  invalid samples: {}",
                       d.sample_count, d.duration_s, d.reference_label, flag_names(d.flags_seen),
                       d.invalid_samples),
           12, "start", "#555555");

  raw_lissajous(svg, d, 80, 110, 340);
  corrected_lissajous(svg, d, 500, 110, 340);
  spectrum(svg, d, 920, 110, 330, 340);

  if (d.has_error_curves) {
    error_panel(svg, d.before, "Angle error before calibration", "#cc0000", "#ef2929", 80, 530, 360,
                220);
    error_panel(svg, d.after, "Angle error after calibration", "#2e7d06", "#8ae234", 500, 530, 360,
                220);
  } else {
    svg.text(470, 640, "no true angle (reference none): angle error panels left out", 14, "middle",
             "#888888");
  }
  speed_panel(svg, d, 920, 530, 330, 220);

  std::vector<std::string> accuracy;
  if (d.has_error_curves) {
    accuracy.push_back("peak systematic error (max |mean| in 1° bins):");
    accuracy.push_back(fmt::format("  before calibration     {:.4g}°", d.before.peak_deg));
    accuracy.push_back(fmt::format("  electrical only        {:.4g}°", d.electrical_only.peak_deg));
    accuracy.push_back(fmt::format("  full calibration       {:.4g}°", d.after.peak_deg));
    accuracy.push_back("RMS error per sample:");
    accuracy.push_back(fmt::format("  before {:.4g}°  ·  electrical {:.4g}°  ·  full {:.4g}°",
                                   d.before.rms_deg, d.electrical_only.rms_deg, d.after.rms_deg));
    accuracy.push_back(fmt::format("bins covered: {} of 360", d.after.covered_bins));
    accuracy.push_back(fmt::format("zero offset left (after, removed): {:.4g}°",
                                   std::remainder(d.after.constant_deg, 360.0)));
  } else {
    accuracy.push_back("no true angle given (reference none)");
  }

  const auto& c = d.calibration;
  const auto& e = c.electrical;
  std::vector<std::string> cal = {
      fmt::format("calibrated: {}", c.calibrated ? "yes" : "no (defaults)"),
      fmt::format("offset sin {:+.3f} mV   cos {:+.3f} mV", e.offset_sin * 1e3, e.offset_cos * 1e3),
      fmt::format("amplitude sin {:.5f} V   cos {:.5f} V", e.amplitude_sin, e.amplitude_cos),
      fmt::format("mismatch k = 1 − Acos/Asin = {:+.3f} %",
                  100.0 * (1.0 - e.amplitude_cos / e.amplitude_sin)),
      fmt::format("phase error β = {:+.4f}°", e.beta_rad / kDeg),
      fmt::format("zero offset {:.4f}°   direction {:+d}", c.zero_offset_deg,
                  static_cast<int>(c.direction)),
  };
  if (c.mechanical == calib::MechanicalCorrection::kHarmonic) {
    cal.push_back(fmt::format("mechanical: {} harmonics", c.harmonics.count));
    std::string row;
    for (std::size_t k = 0; k < c.harmonics.count; ++k) {
      row += fmt::format("{}H{} {:.4f}°", row.empty() ? "  " : "  ", c.harmonics.order[k],
                         std::hypot(c.harmonics.cos_coef[k], c.harmonics.sin_coef[k]));
      if ((k + 1) % 3 == 0 || k + 1 == c.harmonics.count) {
        cal.push_back(row);
        row.clear();
      }
    }
  } else if (c.mechanical == calib::MechanicalCorrection::kTable) {
    double peak = 0.0;
    for (std::size_t k = 0; k < c.table.count; ++k)
      peak = std::max(peak, std::abs(c.table.error_deg[k]));
    cal.push_back(
        fmt::format("mechanical: {}-point table, |error| ≤ {:.4f}°", c.table.count, peak));
  } else {
    cal.push_back("mechanical: none (electrical only)");
  }

  std::vector<std::string> fit;
  flatten(d.fit_report, "", fit);
  if (fit.empty()) fit.push_back("(no fit report in the PARAMS file)");

  text_column(svg, 80, 810, "Accuracy", accuracy);
  text_column(svg, 500, 810, "Calibration", cal);
  text_column(svg, 900, 810, "Fit report", fit);
  return svg.finish();
}

}  // namespace agw::calib::tools
