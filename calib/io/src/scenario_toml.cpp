// calib/io/src/scenario_toml.cpp — scenario files with toml++ (which gives every key and value its
// source position). Exceptions from toml++ are caught here; nothing throws past this file.
#include "calib/io/scenario_toml.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <system_error>
#include <utility>
#include <vector>

#include "calib/io/toml_reader.hpp"
#include "calib/sim/scenarios.hpp"

namespace agw::calib::io {
namespace {

using namespace agw::calib::sim;

constexpr double kInf = std::numeric_limits<double>::infinity();

constexpr TomlChoice<SweepShape> kShapes[] = {{"sine", SweepShape::kSine},
                                              {"triangle", SweepShape::kTriangle}};
constexpr TomlChoice<HallFaultMode> kHallModes[] = {{"stuck", HallFaultMode::kStuck},
                                                    {"inverted", HallFaultMode::kInverted},
                                                    {"shifted", HallFaultMode::kShifted}};
constexpr TomlChoice<HallLatch> kLatches[] = {
    {"q0", HallLatch::kQ0}, {"q1", HallLatch::kQ1}, {"both", HallLatch::kBoth}};
constexpr TomlChoice<Band> kBands[] = {{"low", Band::kLow}, {"high", Band::kHigh}};
constexpr TomlChoice<Output> kOutputs[] = {{"sin_p", Output::kSinP},
                                           {"sin_n", Output::kSinN},
                                           {"cos_p", Output::kCosP},
                                           {"cos_n", Output::kCosN}};
constexpr TomlChoice<Rail> kRails[] = {{"low", Rail::kLow}, {"high", Rail::kHigh}};
constexpr TomlChoice<SleepMode> kSleepModes[] = {{"fixed", SleepMode::kFixedInterval},
                                                 {"active-turns", SleepMode::kActiveTurns},
                                                 {"low-power", SleepMode::kLowPower}};

template <class E, std::size_t N>
std::string_view name_of(const TomlChoice<E> (&choices)[N], E value) {
  for (const auto& c : choices)
    if (c.value == value) return c.name;
  return "?";
}

// ---------------------------------------------------------------------------------------------

std::string unknown_key(std::string_view key, const std::string& path, std::string_view known) {
  const std::string where = path.empty() ? "at the top level" : "in " + path;
  return fmt::format("unknown key '{}' {} (known: {})", key, where, known);
}

constexpr TomlReader::Wording kScenarioWording{unknown_key, "is out of range", "true or false",
                                               false};

/// Reads a toml::table into a Scenario; the first problem is kept in `error`.
class ScenarioReader : public TomlReader {
 public:
  explicit ScenarioReader(std::string source) : TomlReader(std::move(source), kScenarioWording) {}

  /// A time that may be `inf` (a fault that never ends).
  Read end_time(double& out) {
    return [this, &out](const toml::node& n, const std::string& path) {
      if (const auto* f = n.as_floating_point(); f != nullptr && f->get() == kInf) {
        out = kInf;
        return true;
      }
      return number(out)(n, path);
    };
  }

  /// The required `type` of a segment or fault.
  std::optional<std::string> type_of(const toml::table& t, const std::string& path) {
    const toml::node* n = t.get("type");
    if (n == nullptr) {
      fail(IoErrc::kMissingKey, t.source(), fmt::format("{}: missing key 'type'", path));
      return std::nullopt;
    }
    std::string s;
    if (!text(s)(*n, path + ".type")) return std::nullopt;
    return s;
  }

  // ---- the scenario
  bool magnet(const toml::table& t, const std::string& p, MagnetParams& m) {
    const Field f[] = {{"field_x_mT", number(m.field_x_mT)},
                       {"field_y_mT", number(m.field_y_mT)},
                       {"eccentricity_deg", number(m.eccentricity_deg)},
                       {"eccentricity_phase_deg", number(m.eccentricity_phase_deg)},
                       {"mount_offset_deg", number(m.mount_offset_deg)}};
    return fields(t, p, f);
  }
  bool bridge(const toml::table& t, const std::string& p, BridgeParams& b) {
    const Field f[] = {{"vcc_v", number(b.vcc_v)},
                       {"agc_ratio", number(b.agc_ratio)},
                       {"offset_sin_v", number(b.offset_sin_v)},
                       {"offset_cos_v", number(b.offset_cos_v)},
                       {"amplitude_mismatch", number(b.amplitude_mismatch)},
                       {"beta_deg", number(b.beta_deg)},
                       {"harmonic3", number(b.harmonic3)},
                       {"offset_drift_sin_v_per_s", number(b.offset_drift_sin_v_per_s)},
                       {"offset_drift_cos_v_per_s", number(b.offset_drift_cos_v_per_s)},
                       {"noise_rms_v", number(b.noise_rms_v)},
                       {"adc_bits", integer(b.adc_bits, 0, 24)},
                       {"adc_ref_v", number(b.adc_ref_v)}};
    return fields(t, p, f);
  }
  bool hall(const toml::table& t, const std::string& p, HallParams& h) {
    const Field f[] = {{"misalignment_deg", number(h.misalignment_deg)},
                       {"hysteresis_deg", number(h.hysteresis_deg)}};
    return fields(t, p, f);
  }
  bool counter(const toml::table& t, const std::string& p, CounterParams& c) {
    const Field f[] = {{"enabled", boolean(c.enabled)},
                       {"initial", integer(c.initial, -1024, 1023)}};
    return fields(t, p, f);
  }

  bool segment(const toml::table& t, const std::string& p, MotionSegment& out) {
    const auto type = type_of(t, p);
    if (!type) return false;
    if (*type == "constant") {
      if (t.contains("speed_dps") && t.contains("speed_rpm"))
        return fail(IoErrc::kInvalidValue, t.get("speed_rpm")->source(),
                    fmt::format("{}: give speed_dps or speed_rpm, not both", p));
      ConstantSpeed m;
      const Field f[] = {{"type", ignore()},
                         {"duration_s", number(m.duration_s)},
                         {"speed_dps", number(m.speed_dps)},
                         {"speed_rpm", number(m.speed_dps, 6.0)}};
      if (!fields(t, p, f)) return false;
      out = m;
    } else if (*type == "sweep") {
      Sweep m;
      const Field f[] = {{"type", ignore()},
                         {"amplitude_deg", number(m.amplitude_deg)},
                         {"period_s", number(m.period_s)},
                         {"cycles", number(m.cycles)},
                         {"shape", choice(m.shape, kShapes)}};
      if (!fields(t, p, f)) return false;
      out = m;
    } else if (*type == "random") {
      RandomMotion m;
      const Field f[] = {{"type", ignore()},
                         {"duration_s", number(m.duration_s)},
                         {"max_speed_dps", number(m.max_speed_dps)},
                         {"bandwidth_hz", number(m.bandwidth_hz)}};
      if (!fields(t, p, f)) return false;
      out = m;
    } else if (*type == "stairs") {
      Stairs m;
      const Field f[] = {{"type", ignore()},
                         {"steps", integer(m.steps, 1, 1000000)},
                         {"step_deg", number(m.step_deg)},
                         {"hold_s", number(m.hold_s)},
                         {"move_s", number(m.move_s)}};
      if (!fields(t, p, f)) return false;
      out = m;
    } else if (*type == "hold") {
      Hold m;
      const Field f[] = {{"type", ignore()}, {"duration_s", number(m.duration_s)}};
      if (!fields(t, p, f)) return false;
      out = m;
    } else if (*type == "drive") {
      Drive m;
      const Field f[] = {
          {"type", ignore()},
          {"duration_s", number(m.duration_s)},
          {"start_speed_dps", number(m.start_speed_dps)},
          {"end_speed_dps", number(m.end_speed_dps)},
          {"ripple", array_of_tables([&](const toml::table& e, const std::string& ep, std::size_t) {
             SpeedRipple r;
             const Field rf[] = {{"fraction", number(r.fraction)},
                                 {"frequency_hz", number(r.frequency_hz)},
                                 {"order", number(r.order)},
                                 {"phase_deg", number(r.phase_deg)}};
             if (!fields(e, ep, rf)) return false;
             m.ripple.push_back(r);
             return true;
           })}};
      if (!fields(t, p, f)) return false;
      out = m;
    } else if (*type == "hand-turned") {
      HandTurned m;
      const Field f[] = {{"type", ignore()},
                         {"duration_s", number(m.duration_s)},
                         {"mean_speed_dps", number(m.mean_speed_dps)},
                         {"variation", number(m.variation)},
                         {"period_s", number(m.period_s)}};
      if (!fields(t, p, f)) return false;
      out = m;
    } else {
      return fail(IoErrc::kInvalidValue, t.get("type")->source(),
                  fmt::format("{}.type: \"{}\" is not one of \"constant\", \"sweep\", "
                              "\"random\", \"stairs\", \"hold\", \"drive\", "
                              "\"hand-turned\"",
                              p, *type));
    }
    return true;
  }

  bool motion(const toml::table& t, const std::string& p, MotionPlan& m) {
    std::vector<MotionSegment> segments;
    bool have_segments = false;
    const Field f[] = {
        {"start_deg", number(m.start_deg)},
        {"repeat", boolean(m.repeat)},
        {"segments", array_of_tables([&](const toml::table& e, const std::string& ep, std::size_t) {
           have_segments = true;
           MotionSegment s;
           if (!segment(e, ep, s)) return false;
           segments.push_back(s);
           return true;
         })}};
    if (!fields(t, p, f)) return false;
    if (have_segments || t.contains("segments")) m.segments = std::move(segments);
    return true;
  }

  bool fault(const toml::table& t, const std::string& p, Fault& out) {
    const auto type = type_of(t, p);
    if (!type) return false;
    out = Fault{0.0, kInf, {}};
    std::vector<Field> f = {
        {"type", ignore()}, {"start_s", number(out.start_s)}, {"end_s", end_time(out.end_s)}};
    if (*type == "radius-collapse") {
      out.action = RadiusCollapse{};
      auto& a = std::get<RadiusCollapse>(out.action);
      f.push_back({"scale", number(a.scale)});
    } else if (*type == "offset") {
      out.action = OffsetFault{};
      auto& a = std::get<OffsetFault>(out.action);
      f.push_back({"sin_v", number(a.sin_v)});
      f.push_back({"cos_v", number(a.cos_v)});
      f.push_back({"sin_v_per_s", number(a.sin_v_per_s)});
      f.push_back({"cos_v_per_s", number(a.cos_v_per_s)});
    } else if (*type == "hall") {
      out.action = HallFault{};
      auto& a = std::get<HallFault>(out.action);
      f.push_back({"mode", choice(a.mode, kHallModes)});
      f.push_back({"latch", choice(a.latch, kLatches)});
      f.push_back({"stuck_value", boolean(a.stuck_value)});
      f.push_back({"shift_deg", number(a.shift_deg)});
    } else if (*type == "stuck-signal") {
      out.action = StuckSignal{};
      f.push_back({"freeze_hall", boolean(std::get<StuckSignal>(out.action).freeze_hall)});
    } else if (*type == "diagnostic-band") {
      out.action = DiagnosticBandFault{};
      f.push_back({"band", choice(std::get<DiagnosticBandFault>(out.action).band, kBands)});
    } else if (*type == "saturation") {
      out.action = Saturation{};
      auto& a = std::get<Saturation>(out.action);
      f.push_back({"output", choice(a.output, kOutputs)});
      f.push_back({"rail", choice(a.rail, kRails)});
    } else {
      return fail(IoErrc::kInvalidValue, t.get("type")->source(),
                  fmt::format("{}.type: \"{}\" is not one of \"radius-collapse\", \"offset\", "
                              "\"hall\", \"stuck-signal\", \"diagnostic-band\", \"saturation\"",
                              p, *type));
    }
    return fields(t, p, f);
  }

  bool sleep(const toml::table& t, const std::string& p, SleepWindow& w) {
    for (const char* required : {"start_s", "end_s"})
      if (!t.contains(required))
        return fail(IoErrc::kMissingKey, t.source(),
                    fmt::format("{}: missing key '{}'", p, required));
    const Field f[] = {{"start_s", number(w.start_s)},
                       {"end_s", number(w.end_s)},
                       {"mode", choice(w.mode, kSleepModes)},
                       {"interval_s", number(w.interval_s)}};
    return fields(t, p, f);
  }

  bool scenario(const toml::table& root, Scenario& sc) {
    std::vector<Fault> faults;
    std::vector<SleepWindow> windows;
    const Field f[] = {
        {"base", ignore()},
        {"name", text(sc.name)},
        {"description", text(sc.description)},
        {"seed", integer(sc.seed, 0, std::numeric_limits<std::int64_t>::max())},
        {"sample_rate_hz", number(sc.sample_rate_hz)},
        {"magnet", table([&](const toml::table& t, const std::string& p) {
           return magnet(t, p, sc.sensor.magnet);
         })},
        {"bridge", table([&](const toml::table& t, const std::string& p) {
           return bridge(t, p, sc.sensor.bridge);
         })},
        {"hall", table([&](const toml::table& t, const std::string& p) {
           return hall(t, p, sc.sensor.hall);
         })},
        {"counter", table([&](const toml::table& t, const std::string& p) {
           return counter(t, p, sc.sensor.counter);
         })},
        {"motion", table([&](const toml::table& t, const std::string& p) {
           return motion(t, p, sc.motion);
         })},
        {"faults", array_of_tables([&](const toml::table& t, const std::string& p, std::size_t) {
           Fault x;
           if (!fault(t, p, x)) return false;
           faults.push_back(x);
           return true;
         })},
        {"sleep", array_of_tables([&](const toml::table& t, const std::string& p, std::size_t) {
           SleepWindow w;
           if (!sleep(t, p, w)) return false;
           windows.push_back(w);
           return true;
         })},
    };
    if (!fields(root, "", f)) return false;
    if (root.contains("faults")) sc.faults = std::move(faults);
    if (root.contains("sleep")) sc.sleep = std::move(windows);
    return true;
  }
};

/// The node a validation error names ("motion.segments[2].duration_s"), or the nearest
/// ancestor present in the file.
const toml::node* locate(const toml::table& root, std::string path) {
  while (!path.empty()) {
    if (const toml::node* n = toml::at_path(root, path).node()) return n;
    const std::size_t cut = path.find_last_of(".[");
    if (cut == std::string::npos) break;
    path.resize(cut);
  }
  return nullptr;
}

}  // namespace

std::expected<Scenario, IoError> parse_scenario_toml(std::string_view text,
                                                     std::string_view source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return std::unexpected(IoError{make_error_code(IoErrc::kSyntax), std::string(source),
                                   e.source().begin.line, e.source().begin.column,
                                   std::string(e.description())});
  }
  ScenarioReader reader{std::string(source)};

  Scenario sc;
  if (const toml::node* base = root.get("base")) {
    std::string name;
    if (!reader.text(name)(*base, "base")) return std::unexpected(*reader.error);
    auto named = named_scenario(name);
    if (!named) {
      std::string list;
      for (const auto n : scenario_names())
        list += fmt::format("{}{}", list.empty() ? "" : ", ", n);
      return std::unexpected(
          IoError{make_error_code(IoErrc::kUnknownScenario), std::string(source),
                  base->source().begin.line, base->source().begin.column,
                  fmt::format("base: no built-in scenario \"{}\" (built-in: {})", name, list)});
    }
    sc = std::move(*named);
    sc.name.clear();
    sc.description = fmt::format("{} (from {})", sc.description, name);
  }
  if (!reader.scenario(root, sc)) return std::unexpected(*reader.error);
  if (sc.name.empty()) sc.name = std::filesystem::path(source).stem().string();

  if (auto ok = sim::validate(sc); !ok) {
    const toml::node* n = locate(root, ok.error().field);
    const std::string where =
        n == nullptr && root.contains("base")
            ? fmt::format(" (value from base \"{}\")", root["base"].value_or(std::string_view{}))
            : std::string();
    return std::unexpected(IoError{
        make_error_code(IoErrc::kOutOfRange), std::string(source),
        n != nullptr ? n->source().begin.line : 0, n != nullptr ? n->source().begin.column : 0,
        fmt::format("{}: {}{}", ok.error().field, ok.error().message, where)});
  }
  return sc;
}

std::expected<Scenario, IoError> read_scenario_toml(const std::filesystem::path& path) {
  auto text = common::read_text_file(path);
  if (!text) return std::unexpected(to_io_error(std::move(text.error())));
  return parse_scenario_toml(*text, path.string());
}

std::expected<Scenario, IoError> load_scenario(std::string_view file_or_name) {
  if (auto named = named_scenario(file_or_name)) return std::move(*named);
  std::error_code ec;
  const std::filesystem::path path(file_or_name);
  if (std::filesystem::is_regular_file(path, ec)) return read_scenario_toml(path);
  std::string list;
  for (const auto n : scenario_names())
    list += fmt::format("{}{}", list.empty() ? "" : ", ", n);
  return std::unexpected(
      IoError{make_error_code(IoErrc::kUnknownScenario), std::string(file_or_name), 0, 0,
              fmt::format("neither a scenario file nor a built-in scenario (built-in: {})", list)});
}

// ---------------------------------------------------------------------------------------------

namespace {

std::string num(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
  std::string s(buffer, r.ptr);
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";  // stays a TOML float
  return s;
}

std::string toml_string(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string scenario_to_toml(const Scenario& sc) {
  std::string o;
  auto line = [&](std::string_view key, const std::string& value) {
    o += fmt::format("{} = {}\n", key, value);
  };
  line("name", toml_string(sc.name));
  line("description", toml_string(sc.description));
  line("seed", std::to_string(sc.seed));
  line("sample_rate_hz", num(sc.sample_rate_hz));

  const auto& m = sc.sensor.magnet;
  o += "\n[magnet]\n";
  line("field_x_mT", num(m.field_x_mT));
  line("field_y_mT", num(m.field_y_mT));
  line("eccentricity_deg", num(m.eccentricity_deg));
  line("eccentricity_phase_deg", num(m.eccentricity_phase_deg));
  line("mount_offset_deg", num(m.mount_offset_deg));

  const auto& b = sc.sensor.bridge;
  o += "\n[bridge]\n";
  line("vcc_v", num(b.vcc_v));
  line("agc_ratio", num(b.agc_ratio));
  line("offset_sin_v", num(b.offset_sin_v));
  line("offset_cos_v", num(b.offset_cos_v));
  line("amplitude_mismatch", num(b.amplitude_mismatch));
  line("beta_deg", num(b.beta_deg));
  line("harmonic3", num(b.harmonic3));
  line("offset_drift_sin_v_per_s", num(b.offset_drift_sin_v_per_s));
  line("offset_drift_cos_v_per_s", num(b.offset_drift_cos_v_per_s));
  line("noise_rms_v", num(b.noise_rms_v));
  line("adc_bits", std::to_string(b.adc_bits));
  line("adc_ref_v", num(b.adc_ref_v));

  o += "\n[hall]\n";
  line("misalignment_deg", num(sc.sensor.hall.misalignment_deg));
  line("hysteresis_deg", num(sc.sensor.hall.hysteresis_deg));

  o += "\n[counter]\n";
  line("enabled", sc.sensor.counter.enabled ? "true" : "false");
  line("initial", std::to_string(sc.sensor.counter.initial));

  o += "\n[motion]\n";
  line("start_deg", num(sc.motion.start_deg));
  line("repeat", sc.motion.repeat ? "true" : "false");
  for (const auto& segment : sc.motion.segments) {
    o += "\n[[motion.segments]]\n";
    if (const auto* c = std::get_if<ConstantSpeed>(&segment)) {
      line("type", "\"constant\"");
      line("duration_s", num(c->duration_s));
      line("speed_dps", num(c->speed_dps));
    } else if (const auto* w = std::get_if<Sweep>(&segment)) {
      line("type", "\"sweep\"");
      line("amplitude_deg", num(w->amplitude_deg));
      line("period_s", num(w->period_s));
      line("cycles", num(w->cycles));
      line("shape", toml_string(name_of(kShapes, w->shape)));
    } else if (const auto* r = std::get_if<RandomMotion>(&segment)) {
      line("type", "\"random\"");
      line("duration_s", num(r->duration_s));
      line("max_speed_dps", num(r->max_speed_dps));
      line("bandwidth_hz", num(r->bandwidth_hz));
    } else if (const auto* s = std::get_if<Stairs>(&segment)) {
      line("type", "\"stairs\"");
      line("steps", std::to_string(s->steps));
      line("step_deg", num(s->step_deg));
      line("hold_s", num(s->hold_s));
      line("move_s", num(s->move_s));
    } else if (const auto* h = std::get_if<Hold>(&segment)) {
      line("type", "\"hold\"");
      line("duration_s", num(h->duration_s));
    } else if (const auto* d = std::get_if<Drive>(&segment)) {
      line("type", "\"drive\"");
      line("duration_s", num(d->duration_s));
      line("start_speed_dps", num(d->start_speed_dps));
      line("end_speed_dps", num(d->end_speed_dps));
      std::string tones;
      for (const SpeedRipple& x : d->ripple)
        tones += fmt::format("{}{{fraction = {}, frequency_hz = {}, order = {}, phase_deg = {}}}",
                             tones.empty() ? "" : ", ", num(x.fraction), num(x.frequency_hz),
                             num(x.order), num(x.phase_deg));
      line("ripple", "[" + tones + "]");
    } else if (const auto* k = std::get_if<HandTurned>(&segment)) {
      line("type", "\"hand-turned\"");
      line("duration_s", num(k->duration_s));
      line("mean_speed_dps", num(k->mean_speed_dps));
      line("variation", num(k->variation));
      line("period_s", num(k->period_s));
    }
  }
  for (const auto& f : sc.faults) {
    o += "\n[[faults]]\n";
    struct Visitor {
      decltype(line)& put;
      void operator()(const RadiusCollapse& a) const {
        put("type", "\"radius-collapse\"");
        put("scale", num(a.scale));
      }
      void operator()(const OffsetFault& a) const {
        put("type", "\"offset\"");
        put("sin_v", num(a.sin_v));
        put("cos_v", num(a.cos_v));
        put("sin_v_per_s", num(a.sin_v_per_s));
        put("cos_v_per_s", num(a.cos_v_per_s));
      }
      void operator()(const HallFault& a) const {
        put("type", "\"hall\"");
        put("mode", toml_string(name_of(kHallModes, a.mode)));
        put("latch", toml_string(name_of(kLatches, a.latch)));
        put("stuck_value", a.stuck_value ? "true" : "false");
        put("shift_deg", num(a.shift_deg));
      }
      void operator()(const StuckSignal& a) const {
        put("type", "\"stuck-signal\"");
        put("freeze_hall", a.freeze_hall ? "true" : "false");
      }
      void operator()(const DiagnosticBandFault& a) const {
        put("type", "\"diagnostic-band\"");
        put("band", toml_string(name_of(kBands, a.band)));
      }
      void operator()(const Saturation& a) const {
        put("type", "\"saturation\"");
        put("output", toml_string(name_of(kOutputs, a.output)));
        put("rail", toml_string(name_of(kRails, a.rail)));
      }
    };
    std::visit(Visitor{line}, f.action);
    line("start_s", num(f.start_s));
    line("end_s", num(f.end_s));
  }
  for (const auto& w : sc.sleep) {
    o += "\n[[sleep]]\n";
    line("start_s", num(w.start_s));
    line("end_s", num(w.end_s));
    line("mode", toml_string(name_of(kSleepModes, w.mode)));
    line("interval_s", num(w.interval_s));
  }
  return o;
}

}  // namespace agw::calib::io
