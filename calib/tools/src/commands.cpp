// calib/tools/src/commands.cpp — simulate, fit, apply, report (see commands.hpp).
#include "calib/tools/src/commands.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <utility>
#include <vector>

#include "calib/angle_processor.hpp"
#include "calib/calibrate.hpp"
#include "calib/electrical.hpp"
#include "calib/io/angles_csv.hpp"
#include "calib/io/params_json.hpp"
#include "calib/io/samples_csv.hpp"
#include "calib/io/scenario_toml.hpp"
#include "calib/motion_model.hpp"
#include "calib/sim/scenarios.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/tools/report_svg.hpp"

#include "common/text_file.hpp"

namespace agw::calib::tools {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr const char* kToolVersion = "angle-calib 0.1.0";

int fail(int status, const std::string& message) {
  std::fprintf(stderr, "angle-calib: %s\n", message.c_str());
  return status;
}

int bad_input(const io::IoError& e) {
  return fail(kExitBadInput, e.to_string());
}

/// Errors while writing an output: the input was fine, the environment is not.
int output_failed(const io::IoError& e) {
  return fail(kExitOutputFailed, e.to_string());
}

struct Reference {
  enum class Kind { kNone, kConstantSpeed, kColumn, kAuto } kind = Kind::kNone;
  std::string column;
};

std::optional<Reference> parse_reference(const std::string& text, bool allow_auto) {
  if (text == "none") return Reference{Reference::Kind::kNone, {}};
  if (text == "constant-speed") return Reference{Reference::Kind::kConstantSpeed, {}};
  if (allow_auto && text == "auto") return Reference{Reference::Kind::kAuto, {}};
  constexpr std::string_view kColumn = "column:";
  if (text.starts_with(kColumn) && text.size() > kColumn.size())
    return Reference{Reference::Kind::kColumn, text.substr(kColumn.size())};
  return std::nullopt;
}

/// "file:first-last" of the rows a fit used.
std::string rows_of(const std::string& file, const io::SampleTable& t) {
  return fmt::format("{}:{}-{}", file, t.first_data_line, t.last_data_line);
}

/// `--motion spline:K | polynomial:D | line`.
std::optional<MotionModelOptions> parse_motion(const std::string& text) {
  MotionModelOptions m;
  if (text == "line") return MotionModelOptions::constant_speed();
  auto number = [&](std::string_view prefix) -> std::optional<double> {
    if (!text.starts_with(prefix)) return std::nullopt;
    const std::string rest = text.substr(prefix.size());
    char* end = nullptr;
    const double v = std::strtod(rest.c_str(), &end);
    if (rest.empty() || end != rest.c_str() + rest.size() || !std::isfinite(v)) return std::nullopt;
    return v;
  };
  if (const auto k = number("spline:")) {
    if (*k < 1.0) return std::nullopt;
    m.spline_knot_revolutions = *k;
    return m;
  }
  if (const auto d = number("polynomial:")) {
    if (*d < 1.0 || *d > kMaxTrendDegree || *d != std::floor(*d)) return std::nullopt;
    m.spline_knot_revolutions = 0.0;
    m.trend_degree = static_cast<unsigned>(*d);
    return m;
  }
  return std::nullopt;
}

std::string warning_names(std::uint32_t w) {
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
      {motion_warning::kUnexplainedResidual, "unexplained residual"},
      {motion_warning::kToneLimitReached, "more ripple than tones"},
      {motion_warning::kSynchronousResidual, "residual at whole orders"},
      {motion_warning::kFewRevolutions, "fewer than 3 revolutions"}};
  std::string out;
  for (const auto& [bit, name] : kNames)
    if (w & bit) out += fmt::format("{}{}", out.empty() ? "" : ", ", name);
  return out.empty() ? "none" : out;
}

nlohmann::ordered_json motion_json(const MotionFitQuality& m) {
  nlohmann::ordered_json tones = nlohmann::ordered_json::array();
  for (std::size_t j = 0; j < m.tone_count; ++j) {
    const RippleTone& t = m.tones[j];
    tones.push_back({{"frequency_hz", t.frequency_hz},
                     {"order", t.order},
                     {"amplitude_deg", t.amplitude_deg},
                     {"speed_ripple_percent", 100.0 * t.speed_fraction},
                     {"amplitude_change", t.amplitude_change},
                     {"independence", t.independence}});
  }
  std::vector<double> t_s(m.profile_t_s.begin(), m.profile_t_s.end());
  std::vector<double> v(m.profile_speed_dps.begin(), m.profile_speed_dps.end());
  return {{"trend", m.spline_intervals > 0
                        ? fmt::format("cubic spline, {} intervals", m.spline_intervals)
                        : fmt::format("polynomial, degree {}", m.trend_terms - 1)},
          {"duration_s", m.duration_s},
          {"revolutions", m.revolutions},
          {"mean_speed_dps", m.mean_speed_dps},
          {"start_speed_dps", m.start_speed_dps},
          {"end_speed_dps", m.end_speed_dps},
          {"min_speed_dps", m.min_speed_dps},
          {"max_speed_dps", m.max_speed_dps},
          {"ripple_tones", std::move(tones)},
          {"noise_rms_deg", m.noise_rms_deg},
          {"unexplained_rms_deg", m.unexplained_rms_deg},
          {"unexplained_periodic_rms_deg", m.unexplained_periodic_rms_deg},
          {"leakage_estimate_deg", m.leakage_estimate_deg},
          {"min_harmonic_independence", m.min_harmonic_independence},
          {"largest_unmodelled_peak_hz", m.largest_unmodelled_peak_hz},
          {"largest_unmodelled_peak_deg", m.largest_unmodelled_peak_deg},
          {"warnings", warning_names(m.warnings)},
          {"speed_profile", {{"t_s", std::move(t_s)}, {"speed_dps", std::move(v)}}}};
}

/// The motion figures in a few lines (stdout after a fit, stderr after a refusal).
std::string motion_lines(const MotionFitQuality& m) {
  std::string out = fmt::format(
      "  motion: {:.2f} revolutions in {:.3f} s, speed {:.1f} -> {:.1f} deg/s (mean {:.1f}, "
      "min {:.1f}, max {:.1f})\n",
      m.revolutions, m.duration_s, m.start_speed_dps, m.end_speed_dps, m.mean_speed_dps,
      m.min_speed_dps, m.max_speed_dps);
  for (std::size_t j = 0; j < m.tone_count; ++j) {
    const RippleTone& t = m.tones[j];
    out += fmt::format("  ripple: {:.3f} Hz (order {:.3f}), {:.3f} % of the speed, {:.4f} deg\n",
                       t.frequency_hz, t.order, 100.0 * t.speed_fraction, t.amplitude_deg);
  }
  out += fmt::format(
      "  residual: noise {:.4f} deg RMS, unexplained motion {:.4f} deg RMS, periodic {:.4f} deg "
      "RMS, expected error from it {:.4f} deg; warnings: {}\n",
      m.noise_rms_deg, m.unexplained_rms_deg, m.unexplained_periodic_rms_deg,
      m.leakage_estimate_deg, warning_names(m.warnings));
  if (m.largest_unmodelled_peak_deg > 0.0)
    out += fmt::format("  largest residual peak not modelled: {:.3f} Hz, {:.4f} deg\n",
                       m.largest_unmodelled_peak_hz, m.largest_unmodelled_peak_deg);
  return out;
}

/// Why a self-calibration was refused, in figures: the run's scan, and the fit with its limits
/// relaxed when it gets that far.
std::string refusal_figures(std::span<const Sample> samples, const CalibrationRequest& request,
                            const ElectricalParams& electrical) {
  std::string out;
  if (const auto scan = assess_motion(samples, electrical)) {
    out += fmt::format(
        "  run: {:.2f} revolutions in {:.3f} s (range {:.2f}), mean {:.1f} deg/s, slowest "
        "{:.1f} deg/s at t = {:.3f} s, fastest {:.1f} deg/s\n",
        scan->revolutions, scan->duration_s, scan->range_revolutions, scan->mean_speed_dps,
        scan->min_speed_dps, scan->min_speed_at_s, scan->max_speed_dps);
  }
  CalibrationRequest relaxed = request;
  relaxed.motion = request.motion.without_residual_limits();
  if (const auto r = calibrate(samples, relaxed); r && r->mechanical.motion.modelled)
    out += motion_lines(r->mechanical.motion);
  return out;
}

nlohmann::ordered_json electrical_json(const ElectricalParams& e) {
  return {{"offset_sin_mv", e.offset_sin * 1e3},
          {"offset_cos_mv", e.offset_cos * 1e3},
          {"amplitude_sin_v", e.amplitude_sin},
          {"amplitude_cos_v", e.amplitude_cos},
          {"amplitude_mismatch", 1.0 - e.amplitude_cos / e.amplitude_sin},
          {"beta_deg", e.beta_rad * kRadToDeg}};
}

}  // namespace

// ---------------------------------------------------------------------------------------------

void list_scenarios() {
  for (const auto name : sim::scenario_names()) {
    const auto sc = sim::named_scenario(name);
    std::printf("%-24.*s %s\n", static_cast<int>(name.size()), name.data(),
                sc ? sc->description.c_str() : "");
  }
}

int print_scenario(const std::string& scenario) {
  auto sc = io::load_scenario(scenario);
  if (!sc) return bad_input(sc.error());
  std::fputs(io::scenario_to_toml(*sc).c_str(), stdout);
  return kExitOk;
}

int run_simulate(const SimulateOptions& o) {
  auto scenario = io::load_scenario(o.scenario);
  if (!scenario) return bad_input(scenario.error());
  if (o.seed) scenario->seed = *o.seed;
  auto sim = sim::Simulator::create(*scenario);
  if (!sim) {
    return fail(kExitBadInput,
                fmt::format("{}: {}: {}", o.scenario, sim.error().field, sim.error().message));
  }
  io::SamplesCsvLayout layout;
  layout.quadrant_count = scenario->sensor.counter.enabled;
  if (o.truth) layout.extra_columns = {"shaft_deg", "field_deg", "shaft_velocity_dps", "faults"};
  auto writer = io::SamplesCsvWriter::create(o.out, layout);
  if (!writer) return output_failed(writer.error());
  calib::Sample s;
  sim::Truth t;
  for (std::size_t i = 0; i < sim->sample_count(); ++i) {
    sim->next(s, t);
    const double truth[] = {t.shaft_deg, t.field_deg, t.shaft_velocity_dps,
                            static_cast<double>(t.faults)};
    writer->write(s, o.truth ? std::span<const double>(truth) : std::span<const double>());
  }
  if (auto ok = writer->commit(); !ok) return output_failed(ok.error());
  std::printf("%s: %zu samples of scenario '%s' (%.3f s at %g Hz, seed %llu)\n", o.out.c_str(),
              sim->sample_count(), scenario->name.c_str(), sim->duration_s(),
              scenario->sample_rate_hz, static_cast<unsigned long long>(scenario->seed));
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------

int run_fit(const FitOptions& o) {
  const auto reference = parse_reference(o.reference, false);
  if (!reference)
    return fail(kExitBadInput, fmt::format("--reference: '{}' is not none, constant-speed or "
                                           "column:NAME",
                                           o.reference));
  CalibrationRequest request;
  if (o.method == "ellipse") {
    request.electrical = ElectricalMethod::kEllipse;
  } else if (o.method == "minmax") {
    request.electrical = ElectricalMethod::kMinMax;
  } else {
    return fail(kExitBadInput, fmt::format("--method: '{}' is not ellipse or minmax", o.method));
  }
  const bool with_reference = reference->kind != Reference::Kind::kNone;
  if (o.table && !o.harmonics.empty())
    return fail(kExitBadInput, "--table and --harmonics exclude each other");
  if (!with_reference && (o.table || !o.harmonics.empty()))
    return fail(kExitBadInput,
                "--harmonics and --table need a reference: --reference constant-speed or "
                "--reference column:NAME");
  if (!o.harmonics.empty()) {
    const auto orders = HarmonicOrders::parse(o.harmonics);
    if (!orders)
      return fail(kExitBadInput, fmt::format("--harmonics: '{}' is not a list of orders like 1-8 "
                                             "or 1,2,4,8 ({})",
                                             o.harmonics, to_string(orders.error())));
    request.orders = *orders;
  }
  if (with_reference) {
    request.mechanical = o.table ? MechanicalCorrection::kTable : MechanicalCorrection::kHarmonic;
    if (o.table) request.table_points = *o.table;
  }
  const auto motion = parse_motion(o.motion);
  if (!motion)
    return fail(kExitBadInput, fmt::format("--motion: '{}' is not spline:K (K >= 1), "
                                           "polynomial:D (D = 1..{}) or line",
                                           o.motion, kMaxTrendDegree));
  request.motion = *motion;
  if (o.ripple_tones) {
    if (*o.ripple_tones > kMaxRippleTones)
      return fail(kExitBadInput,
                  fmt::format("--ripple-tones: {} is above {}", *o.ripple_tones, kMaxRippleTones));
    request.motion.max_tones = *o.ripple_tones;
  }
  if (o.max_unexplained_deg) {
    if (!(*o.max_unexplained_deg > 0.0))
      return fail(kExitBadInput, "--max-unexplained: must be a positive angle (deg) or inf");
    request.motion.max_unexplained_rms_deg = *o.max_unexplained_deg;
  }

  io::SamplesReadOptions read;
  if (reference->kind == Reference::Kind::kColumn) read.columns = {reference->column};
  const auto table = io::read_samples_csv(o.in, read);
  if (!table) return bad_input(table.error());
  if (reference->kind == Reference::Kind::kColumn)
    request.reference = AngleReference::column(*table->column(reference->column));

  const auto result = calibrate(table->samples, request);
  if (!result) {
    const FitError e = result.error();
    const char* what = is_insufficient_data(e) ? "too little data or angular coverage for the "
                                                 "method"
                                               : "the fit is refused";
    std::string figures;
    if (reference->kind == Reference::Kind::kConstantSpeed) {
      const auto electrical = request.electrical == ElectricalMethod::kMinMax
                                  ? MinMaxEstimator(request.minmax).fit(table->samples)
                                  : EllipseFit(request.ellipse).fit(table->samples);
      if (electrical) figures = refusal_figures(table->samples, request, electrical->params);
    }
    if (!figures.empty() && figures.back() == '\n') figures.pop_back();
    return fail(kExitBadInput, fmt::format("{}: {} ({} {}{}): {}{}{}", rows_of(o.in, *table), what,
                                           o.method, with_reference ? "+ " : "",
                                           with_reference ? (o.table ? "table" : "harmonics") : "",
                                           to_string(e), figures.empty() ? "" : "\n", figures));
  }

  io::ParamsFile params;
  params.calibration = result->calibration;
  auto& report = params.fit_report;
  report["tool"] = kToolVersion;
  report["input"] = o.in;
  report["samples"] = table->samples.size();
  report["method"] = o.method;
  report["reference"] = o.reference;
  report["electrical"] = electrical_json(result->calibration.electrical);
  report["electrical_quality"] = {
      {"arc_coverage_deg", result->electrical.arc_coverage_deg},
      {"rms_radial_residual_mv", result->electrical.rms_radial_residual_v * 1e3},
      {"peak_radial_residual_mv", result->electrical.peak_radial_residual_v * 1e3}};
  if (with_reference) {
    const auto& m = result->mechanical;
    nlohmann::ordered_json mech = {{"correction", o.table ? "table" : "harmonics"},
                                   {"coverage_deg", m.coverage_deg},
                                   {"turns", m.turns},
                                   {"rms_residual_deg", m.rms_residual_deg},
                                   {"peak_residual_deg", m.peak_residual_deg}};
    if (reference->kind == Reference::Kind::kConstantSpeed) mech["speed_dps"] = m.speed_dps;
    if (o.table) mech["points"] = m.point_count;
    report["mechanical_quality"] = std::move(mech);
    if (m.motion.modelled) report["motion"] = motion_json(m.motion);
  }
  if (auto ok = io::write_params_json(o.out, params); !ok) return output_failed(ok.error());
  std::printf("%s: %s fit of %zu samples, RMS radial residual %.3g mV", o.out.c_str(),
              o.method.c_str(), table->samples.size(),
              result->electrical.rms_radial_residual_v * 1e3);
  if (with_reference)
    std::printf(", mechanical RMS residual %.4g deg", result->mechanical.rms_residual_deg);
  std::printf("\n");
  if (result->mechanical.motion.modelled)
    std::fputs(motion_lines(result->mechanical.motion).c_str(), stdout);
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------

int run_apply(const ApplyOptions& o) {
  const auto table = io::read_samples_csv(o.in);
  if (!table) return bad_input(table.error());
  const auto params = io::read_params_json(o.params);
  if (!params) return bad_input(params.error());
  AngleProcessorConfig config;
  config.vcc_v = o.vcc_v;
  AngleProcessor processor(params->calibration, config);
  auto writer = io::AnglesCsvWriter::create(o.out);
  if (!writer) return output_failed(writer.error());
  std::uint32_t flags = 0;
  std::size_t invalid = 0;
  for (const auto& s : table->samples) {
    const AngleOutput out = processor.process(s);
    flags |= out.flags;
    invalid += out.valid ? 0 : 1;
    writer->write(out);
  }
  if (auto ok = writer->commit(); !ok) return output_failed(ok.error());
  std::printf("%s: %zu angles, %zu invalid, flags seen 0x%x\n", o.out.c_str(),
              table->samples.size(), invalid, flags);
  return kExitOk;
}

// ---------------------------------------------------------------------------------------------

namespace {

/// Positions of one pipeline (invalid samples as NaN) and the OR of its flags.
struct Pipeline {
  std::vector<double> position_deg;
  std::uint32_t flags = 0;
  std::size_t invalid = 0;
};

Pipeline run_pipeline(std::span<const calib::Sample> samples, const Calibration& calibration,
                      const AngleProcessorConfig& config) {
  AngleProcessor processor(calibration, config);
  Pipeline p;
  p.position_deg.reserve(samples.size());
  for (const auto& s : samples) {
    const AngleOutput out = processor.process(s);
    p.flags |= out.flags;
    p.invalid += out.valid ? 0 : 1;
    p.position_deg.push_back(out.valid ? out.position_deg : std::nan(""));
  }
  return p;
}

/// The unwrapped reference column (degrees, any wrap in the file).
std::vector<double> unwrap(const std::vector<double>& deg) {
  std::vector<double> out(deg.size());
  double acc = 0.0;
  for (std::size_t i = 0; i < deg.size(); ++i) {
    if (i == 0) {
      acc = deg[0];
    } else {
      acc += std::remainder(deg[i] - deg[i - 1], 360.0);
    }
    out[i] = acc;
  }
  return out;
}

/// Least-squares line through position(t) over the valid samples: the constant-speed truth.
std::vector<double> constant_speed_truth(std::span<const calib::Sample> samples,
                                         const std::vector<double>& position) {
  double n = 0, st = 0, sp = 0, stt = 0, stp = 0;
  const double t0 = samples.empty() ? 0.0 : samples.front().t_s;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!std::isfinite(position[i])) continue;
    const double t = samples[i].t_s - t0;
    n += 1;
    st += t;
    sp += position[i];
    stt += t * t;
    stp += t * position[i];
  }
  const double den = n * stt - st * st;
  const double slope = den != 0.0 ? (n * stp - st * sp) / den : 0.0;
  const double icpt = n > 0 ? (sp - slope * st) / n : 0.0;
  std::vector<double> truth(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i)
    truth[i] = icpt + slope * (samples[i].t_s - t0);
  return truth;
}

ErrorCurve curve_of(const Pipeline& p, std::span<const calib::Sample> samples,
                    const std::vector<double>* column_truth, double direction) {
  const std::vector<double> truth =
      column_truth != nullptr ? *column_truth : constant_speed_truth(samples, p.position_deg);
  const double dir = column_truth != nullptr ? direction : 1.0;
  std::vector<double> x(samples.size()), err(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    x[i] = truth[i];
    err[i] = p.position_deg[i] - dir * truth[i];  // NaN for invalid samples: skipped
  }
  return error_curve(x, err);
}

}  // namespace

int run_report(const ReportOptions& o) {
  const auto reference = parse_reference(o.reference, true);
  if (!reference)
    return fail(kExitBadInput, fmt::format("--reference: '{}' is not auto, none, constant-speed "
                                           "or column:NAME",
                                           o.reference));
  io::SamplesReadOptions read;
  if (reference->kind == Reference::Kind::kColumn) read.columns = {reference->column};
  if (reference->kind == Reference::Kind::kAuto) read.optional_columns = {"shaft_deg"};
  const auto table = io::read_samples_csv(o.in, read);
  if (!table) return bad_input(table.error());
  const auto params = io::read_params_json(o.params);
  if (!params) return bad_input(params.error());
  const auto& samples = table->samples;
  const Calibration& cal = params->calibration;

  ReportData d;
  d.samples_name = o.in;
  d.params_name = o.params;
  d.sample_count = samples.size();
  d.duration_s = samples.back().t_s - samples.front().t_s;
  d.calibration = cal;
  d.fit_report = params->fit_report;
  if (const auto m = d.fit_report.find("motion");
      m != d.fit_report.end() && m->is_object() && m->contains("speed_profile")) {
    const auto& p = (*m)["speed_profile"];
    if (p.is_object() && p.contains("t_s") && p.contains("speed_dps") && p["t_s"].is_array() &&
        p["speed_dps"].is_array() && p["t_s"].size() == p["speed_dps"].size()) {
      for (std::size_t k = 0; k < p["t_s"].size(); ++k) {
        if (p["t_s"][k].is_number() && p["speed_dps"][k].is_number())
          d.speed_profile.emplace_back(p["t_s"][k].get<double>(), p["speed_dps"][k].get<double>());
      }
    }
    if (m->contains("ripple_tones") && (*m)["ripple_tones"].is_array()) {
      for (const auto& t : (*m)["ripple_tones"]) {
        if (t.is_object() && t.contains("frequency_hz") && t.contains("speed_ripple_percent") &&
            t["frequency_hz"].is_number() && t["speed_ripple_percent"].is_number())
          d.speed_caption +=
              fmt::format("{}ripple {:.2f} Hz ±{:.2f} %", d.speed_caption.empty() ? "" : ", ",
                          t["frequency_hz"].get<double>(), t["speed_ripple_percent"].get<double>());
      }
    }
  }
  const ElectricalCorrection correction(is_valid(cal.electrical) ? cal.electrical
                                                                 : ElectricalParams{});
  for (const auto& s : samples) {
    d.raw_points.emplace_back(s.cos_diff(), s.sin_diff());
    const auto p = correction.apply(s);
    d.corrected_points.emplace_back(p.c, p.s);
  }

  AngleProcessorConfig config;
  config.vcc_v = o.vcc_v;
  Calibration electrical_only = cal;
  electrical_only.mechanical = MechanicalCorrection::kNone;
  const Pipeline before = run_pipeline(samples, Calibration{}, config);
  const Pipeline elec = run_pipeline(samples, electrical_only, config);
  const Pipeline after = run_pipeline(samples, cal, config);
  d.flags_seen = after.flags;
  d.invalid_samples = after.invalid;

  std::optional<std::vector<double>> column;
  Reference::Kind kind = reference->kind;
  if (kind == Reference::Kind::kAuto)
    kind = table->column("shaft_deg") != nullptr ? Reference::Kind::kColumn
                                                 : Reference::Kind::kConstantSpeed;
  if (kind == Reference::Kind::kColumn) {
    const std::string name =
        reference->kind == Reference::Kind::kColumn ? reference->column : "shaft_deg";
    column = unwrap(*table->column(name));
    d.reference_label = fmt::format("column {}", name);
  } else if (kind == Reference::Kind::kConstantSpeed) {
    d.reference_label = "constant speed (line fitted to each result)";
  } else {
    d.reference_label = "none";
  }
  if (kind != Reference::Kind::kNone) {
    const std::vector<double>* truth = column ? &*column : nullptr;
    d.has_error_curves = true;
    d.before = curve_of(before, samples, truth, 1.0);
    d.electrical_only = curve_of(elec, samples, truth, cal.direction);
    d.after = curve_of(after, samples, truth, cal.direction);
  }

  auto file = common::AtomicTextFile::create(o.out);
  if (!file) return output_failed(io::to_io_error(file.error()));
  file->write(render_report_svg(d));
  if (auto ok = file->commit(); !ok) return output_failed(io::to_io_error(ok.error()));
  if (d.has_error_curves) {
    std::printf(
        "%s: peak systematic error %.4g deg before, %.4g deg electrical only, %.4g deg "
        "after (%s)\n",
        o.out.c_str(), d.before.peak_deg, d.electrical_only.peak_deg, d.after.peak_deg,
        d.reference_label.c_str());
  } else {
    std::printf("%s: written (no reference: no angle error)\n", o.out.c_str());
  }
  return kExitOk;
}

}  // namespace agw::calib::tools
