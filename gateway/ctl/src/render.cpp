// What the ctl prints: result table, verdict, progress, parameters, status views.
#include "gateway/ctl/render.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <nlohmann/json.hpp>

#include "calib/fit_error.hpp"
#include "calib/motion_model.hpp"

namespace agw::gateway::ctl {
namespace {

using json = nlohmann::ordered_json;

/// A float as the JSON number that prints as float_text().
json float_json(float v) {
  if (!std::isfinite(v)) return json(float_text(v));  // JSON has no NaN/inf
  return json(std::stod(float_text(v)));
}

std::string figure_name(const Figure& f) {
  return f.name.empty() ? fmt::format("RESULT_{}", f.index) : std::string(f.name);
}

// ResultIndex QUALITY: the fit's verdict (the DBC comment of ResultIndex gives the codes).
constexpr std::string_view kQualityNames[] = {"GOOD", "WARNING", "REFUSED"};

std::string motion_warnings_text(std::uint32_t bits) {
  namespace mw = calib::motion_warning;
  std::vector<std::string> parts;
  if (bits & mw::kUnexplainedResidual) parts.emplace_back("motion the model does not explain");
  if (bits & mw::kToneLimitReached) parts.emplace_back("more speed-ripple tones than modelled");
  if (bits & mw::kSynchronousResidual)
    parts.emplace_back(
        "residual at whole multiples of the rotation (synchronous ripple or unfitted sensor "
        "error: not separable without a reference)");
  if (bits & mw::kFewRevolutions) parts.emplace_back("fewer than 3 revolutions");
  const std::uint32_t known = mw::kUnexplainedResidual | mw::kToneLimitReached |
                              mw::kSynchronousResidual | mw::kFewRevolutions;
  if (bits & ~known) parts.push_back(fmt::format("bits 0x{:X}", bits & ~known));
  std::string out;
  for (const auto& p : parts)
    out += (out.empty() ? "" : "; ") + p;
  return out;
}

std::string number_text(double v, int decimals, bool integer) {
  if (integer) return fmt::format("{}", static_cast<long long>(std::llround(v)));
  return fmt::format("{:.{}f}", v, decimals);
}

std::string time_of_day(WallTime t) {
  const auto secs = std::chrono::time_point_cast<std::chrono::seconds>(t);
  const std::time_t tt = std::chrono::system_clock::to_time_t(secs);
  std::tm tm{};
  localtime_r(&tt, &tm);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - secs).count();
  return fmt::format("{:02}:{:02}:{:02}.{:03}", tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
}

double seconds_since(WallTime now, WallTime then) {
  return std::chrono::duration<double>(now - then).count();
}

std::string e2e_counts_text(const MessageStatus& m) {
  const auto& c = m.tally.counts;
  return fmt::format(
      "{} frames: OK {}, OKSOMELOST {} ({} lost), REPEATED {}, WRONGSEQUENCE {}, ERROR {} (CRC "
      "{}, length {}, counter {}), NONEWDATA {}",
      m.tally.frames(), c.ok + m.tally.initial, c.ok_some_lost, c.lost_frames, c.repeated,
      c.wrong_sequence, c.errors(), c.wrong_crc + c.wrong_data_id_nibble, c.wrong_length,
      c.invalid_counter, c.no_new_data);
}

json e2e_json(const MessageStatus& m) {
  const auto& c = m.tally.counts;
  json j;
  j["frames"] = m.tally.frames();
  j["initial"] = m.tally.initial;
  j["ok"] = c.ok;
  j["ok_some_lost"] = c.ok_some_lost;
  j["lost_frames"] = c.lost_frames;
  j["repeated"] = c.repeated;
  j["wrong_sequence"] = c.wrong_sequence;
  j["error"] = c.errors();
  j["wrong_crc"] = c.wrong_crc;
  j["wrong_data_id_nibble"] = c.wrong_data_id_nibble;
  j["wrong_length"] = c.wrong_length;
  j["invalid_counter"] = c.invalid_counter;
  j["no_new_data"] = c.no_new_data;
  if (m.last_check) {
    j["last_status"] = std::string(to_string(m.last_check->status));
    j["last_counter"] = m.last_check->counter;
  }
  return j;
}

}  // namespace

std::string float_text(float value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return fmt::format("{}", value);
}

std::optional<float> FitResult::find(std::string_view name) const {
  for (const Figure& f : figures)
    if (f.name == name) return f.value;
  return std::nullopt;
}

std::optional<Verdict> FitResult::verdict() const {
  const auto q = find("QUALITY");
  if (!q) return std::nullopt;
  Verdict v;
  const float code = *q;
  if (code >= 0.0f && code < 3.0f && code == std::floor(code)) {
    v.level = static_cast<Verdict::Level>(static_cast<int>(code));
    v.name = kQualityNames[static_cast<int>(code)];
  } else {
    v.name = float_text(code);
  }
  if (const auto r = find("REFUSAL_REASON"); r && *r > 0)
    v.details = std::string(to_string(static_cast<calib::FitError>(static_cast<int>(*r))));
  if (const auto w = find("MOTION_WARNINGS"); w && *w > 0) {
    const std::string t = motion_warnings_text(static_cast<std::uint32_t>(*w));
    v.details += (v.details.empty() ? "" : "; ") + t;
  }
  return v;
}

std::string figure_note(const CalProtocol& protocol, const Figure& f) {
  const auto integral = [&]() -> std::optional<std::uint64_t> {
    if (!(f.value >= 0.0f) || f.value != std::floor(f.value) || f.value > 1e9f) return std::nullopt;
    return static_cast<std::uint64_t>(f.value);
  };
  if (f.name == "METHOD") {
    if (const auto v = integral()) return std::string(protocol.command_value_name("Method", *v));
  } else if (f.name == "QUALITY") {
    if (const auto v = integral(); v && *v < std::size(kQualityNames))
      return std::string(kQualityNames[*v]);
  } else if (f.name == "REFUSAL_REASON") {
    if (const auto v = integral(); v && *v > 0 && *v < 256)
      return std::string(to_string(static_cast<calib::FitError>(*v)));
  } else if (f.name == "MOTION_WARNINGS") {
    if (const auto v = integral())
      return *v == 0 ? "none" : motion_warnings_text(static_cast<std::uint32_t>(*v));
  }
  return {};
}

std::string result_table(const CalProtocol& protocol, const FitResult& r) {
  std::size_t width = 0;
  for (const Figure& f : r.figures)
    width = std::max(width, figure_name(f).size());
  std::string out;
  for (const Figure& f : r.figures) {
    const std::string note = figure_note(protocol, f);
    out += fmt::format("  {:<{}}  {:>12}{}\n", figure_name(f), width, float_text(f.value),
                       note.empty() ? "" : fmt::format("  ({})", note));
  }
  if (r.announced != r.figures.size())
    out += fmt::format("  ({} of the {} figures the gateway announced arrived)\n", r.figures.size(),
                       r.announced);
  if (const auto v = r.verdict())
    out += fmt::format("quality: {}{}\n", v->name, v->details.empty() ? "" : ": " + v->details);
  return out;
}

std::string result_json(const CalProtocol& protocol, const FitResult& r) {
  json j;
  j["event"] = "result";
  j["outcome"] = r.outcome;
  json figures = json::object();
  json notes = json::object();
  for (const Figure& f : r.figures) {
    figures[figure_name(f)] = float_json(f.value);
    if (const std::string n = figure_note(protocol, f); !n.empty()) notes[figure_name(f)] = n;
  }
  j["figures"] = figures;
  if (!notes.empty()) j["notes"] = notes;
  j["announced"] = r.announced;
  if (const auto v = r.verdict()) {
    j["quality"] = v->name;
    if (!v->details.empty()) j["quality_details"] = v->details;
  }
  return j.dump();
}

std::string progress_bar(const Progress& p, bool points, int width) {
  const double pct = std::clamp(p.percent, 0.0, 100.0);
  const int filled = static_cast<int>(std::lround(pct / 100.0 * width));
  std::string bar;
  for (int i = 0; i < width; ++i)
    bar += i < filled ? "#" : "-";
  return points ? fmt::format("[{}] {:3.0f} %  {} points", bar, pct, p.points)
                : fmt::format("[{}] {:3.0f} %  {:.2f} rev", bar, pct, p.revolutions);
}

std::string progress_line(const Progress& p, bool points) {
  return points ? fmt::format("progress {:.0f} % ({} points)", p.percent, p.points)
                : fmt::format("progress {:.0f} % ({:.2f} rev)", p.percent, p.revolutions);
}

std::string parameter_text(const ParameterReading& p) {
  if (const auto* i = std::get_if<std::uint32_t>(&p.value)) return fmt::format("{}", *i);
  return float_text(std::get<float>(p.value));
}

std::string parameters_table(const std::vector<ParameterRow>& rows) {
  std::size_t width = 0;
  for (const auto& r : rows)
    width = std::max(width, r.name.size());
  std::string out;
  for (const auto& r : rows)
    out += fmt::format("  {:>3}  {:<{}}  {}\n", r.index, r.name, width,
                       r.reading ? parameter_text(*r.reading) : "refused: " + r.error);
  return out;
}

std::string parameters_json(const std::vector<ParameterRow>& rows, std::string_view cal_state,
                            std::string_view security_state) {
  json params = json::object();
  json refused = json::object();
  for (const auto& r : rows) {
    if (!r.reading) {
      refused[r.name] = r.error;
    } else if (const auto* i = std::get_if<std::uint32_t>(&r.reading->value)) {
      params[r.name] = *i;
    } else {
      params[r.name] = float_json(std::get<float>(r.reading->value));
    }
  }
  json j;
  j["parameters"] = params;
  if (!refused.empty()) j["refused"] = refused;
  j["CalState"] = cal_state;
  j["SecurityState"] = security_state;
  return j.dump();
}

std::string signal_text(const SignalReading& s) {
  if (!s.choice.empty()) return s.choice;
  const std::string n = number_text(s.value, s.decimals, s.integer);
  return s.unit.empty() ? n : fmt::format("{} {}", n, s.unit);
}

std::string status_screen(const StatusSnapshot& s, std::string_view header) {
  std::string out = fmt::format("{}   {}\n", header, time_of_day(s.now));
  for (const MessageStatus& m : s.messages) {
    out += fmt::format("{} (0x{:03X})  {:.1f} frames/s (mean {:.1f}), {} frames{}\n", m.name, m.id,
                       m.rate_hz, m.mean_rate_hz, m.frames,
                       m.last ? fmt::format(", last {:.3f} s ago", seconds_since(s.now, *m.last))
                              : std::string(", none yet"));
    std::string values;
    for (const auto& sig : m.signals)
      values += fmt::format("  {} {}", sig.name, signal_text(sig));
    if (!values.empty()) out += " " + values + "\n";
    if (!m.flag_counts.empty()) {
      std::string now, counted;
      for (const auto& f : m.flags_set)
        now += (now.empty() ? "" : " ") + f;
      for (const auto& [name, n] : m.flag_counts)
        if (n > 0) counted += fmt::format("{}{} ×{}", counted.empty() ? "" : ", ", name, n);
      out += fmt::format("   flags now: {}; since start: {}\n", now.empty() ? "none" : now,
                         counted.empty() ? "none" : counted);
    }
    if (m.e2e)
      out += fmt::format("   E2E P11 (data id 0x{:04X}): {}\n", m.data_id, e2e_counts_text(m));
  }
  if (s.gateway.time)
    out += fmt::format("Gateway  CalState {}  SecurityState {}  (as of {:.1f} s ago)\n",
                       s.gateway.cal_state, s.gateway.security_state,
                       seconds_since(s.now, *s.gateway.time));
  else
    out += "Gateway  CalState ?  SecurityState ?  (no CalResponse seen)\n";
  out += fmt::format("frames the kernel dropped for this receiver: {}\n", s.kernel_drops);
  return out;
}

std::string status_line(const StatusSnapshot& s) {
  std::string out = time_of_day(s.now);
  for (const MessageStatus& m : s.messages) {
    out += fmt::format(" | {} {:.1f}/s", m.name, m.rate_hz);
    for (const auto& sig : m.signals)
      out += fmt::format(" {}={}", sig.name, signal_text(sig));
    if (!m.flag_counts.empty()) {
      std::string now;
      for (const auto& f : m.flags_set)
        now += (now.empty() ? "" : ",") + f;
      out += " flags=" + (now.empty() ? std::string("-") : now);
    }
    if (m.e2e) {
      const auto& c = m.tally.counts;
      out += fmt::format(" e2e frames={} ok={} lost={} repeated={} wrongseq={} crc={} nonewdata={}",
                         m.tally.frames(), c.ok + m.tally.initial, c.lost_frames, c.repeated,
                         c.wrong_sequence, c.wrong_crc + c.wrong_data_id_nibble, c.no_new_data);
    }
  }
  if (s.gateway.time)
    out += fmt::format(" | CalState={} SecurityState={}", s.gateway.cal_state,
                       s.gateway.security_state);
  if (s.kernel_drops > 0) out += fmt::format(" | kernel drops {}", s.kernel_drops);
  return out;
}

std::string status_json(const StatusSnapshot& s) {
  json j;
  j["time"] = std::chrono::duration<double>(s.now.time_since_epoch()).count();
  json messages = json::object();
  for (const MessageStatus& m : s.messages) {
    json mj;
    mj["frames"] = m.frames;
    mj["rate_hz"] = m.rate_hz;
    mj["mean_rate_hz"] = m.mean_rate_hz;
    if (m.first) mj["first_ns"] = m.first->time_since_epoch().count();
    if (m.last) mj["last_ns"] = m.last->time_since_epoch().count();
    json signals = json::object();
    json choices = json::object();
    for (const auto& sig : m.signals) {
      signals[sig.name] = sig.integer ? json(std::llround(sig.value)) : json(sig.value);
      if (!sig.choice.empty()) choices[sig.name] = sig.choice;
    }
    mj["signals"] = signals;
    if (!choices.empty()) mj["choices"] = choices;
    if (!m.flag_counts.empty()) {
      mj["flags"] = m.flags_set;
      json counts = json::object();
      for (const auto& [name, n] : m.flag_counts)
        counts[name] = n;
      mj["flag_counts"] = counts;
    }
    if (m.e2e) mj["e2e"] = e2e_json(m);
    messages[m.name] = mj;
  }
  j["messages"] = messages;
  if (s.gateway.time) {
    j["gateway"] = {{"CalState", s.gateway.cal_state},
                    {"SecurityState", s.gateway.security_state},
                    {"age_s", seconds_since(s.now, *s.gateway.time)}};
  }
  j["kernel_drops"] = s.kernel_drops;
  return j.dump();
}

namespace {

double ms_of(std::chrono::nanoseconds d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

}  // namespace

std::string timing_text(const SessionTiming& t) {
  std::string out;
  for (const auto& p : t.pieces)
    out += fmt::format("timing: {:<40} {:>10.3f} ms  [{}]\n", p.what, ms_of(p.length()),
                       p.ctl ? "ctl" : "gateway");
  out += fmt::format(
      "timing: session {:.3f} ms (main() to the end); beyond the collection and fit "
      "({:.3f} ms) it added {:.3f} ms: {:.3f} ms waiting for answers, {:.3f} ms the ctl's own\n",
      ms_of(t.session), ms_of(t.collection_and_fit), ms_of(t.added()), ms_of(t.round_trips),
      ms_of(t.ctl));
  return out;
}

std::string timing_json(const SessionTiming& t, std::chrono::nanoseconds realtime_offset) {
  const auto real_s = [&](SteadyTime at) {
    return std::chrono::duration<double>(at.time_since_epoch() + realtime_offset).count();
  };
  json pieces = json::array();
  for (const auto& p : t.pieces)
    pieces.push_back({{"what", p.what},
                      {"ctl", p.ctl},
                      {"ms", ms_of(p.length())},
                      {"from_s", real_s(p.from)},
                      {"to_s", real_s(p.to)}});
  json j;
  j["event"] = "timing";
  j["session_ms"] = ms_of(t.session);
  j["collection_and_fit_ms"] = ms_of(t.collection_and_fit);
  j["added_ms"] = ms_of(t.added());
  j["round_trips_ms"] = ms_of(t.round_trips);
  j["ctl_ms"] = ms_of(t.ctl);
  j["pieces"] = pieces;
  return j.dump();
}

}  // namespace agw::gateway::ctl
