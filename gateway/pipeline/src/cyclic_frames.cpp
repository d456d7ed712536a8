// CyclicFrameEncoder: see cyclic_frames.hpp.
#include "gateway/pipeline/cyclic_frames.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "protocol/e2e_dbc.hpp"

namespace agw::gateway::pipeline {
namespace dbc = protocol::dbc;
namespace {

/// What the gateway needs a signal to hold.
struct Need {
  std::string_view name;
  double lo = 0.0;  ///< physical values the gateway writes
  double hi = 0.0;
  bool integer_scale = false;  ///< enums and flags: factor 1, offset 0
};

struct Choice {
  std::string_view text;
  std::int64_t value;
};

/// An integer message attribute (BA_, else the BA_DEF_DEF_ default); nullopt when neither
/// exists or the value is not an integer.
std::optional<std::int64_t> integer_attribute(const dbc::Database& db, const dbc::Message& m,
                                              std::string_view name) {
  const auto v = dbc::message_attribute(db, m, name);
  if (!v) return std::nullopt;
  if (const auto* i = std::get_if<std::int64_t>(&*v)) return *i;
  if (const auto* d = std::get_if<double>(&*v); d && std::isfinite(*d) && std::floor(*d) == *d)
    return static_cast<std::int64_t>(*d);
  return std::nullopt;
}

/// Physical range the signal's bits can hold.
std::pair<double, double> bit_range(const dbc::Signal& s) {
  double raw_lo = 0.0, raw_hi = 0.0;
  if (s.is_signed) {
    raw_lo = -std::ldexp(1.0, static_cast<int>(s.length) - 1);
    raw_hi = std::ldexp(1.0, static_cast<int>(s.length) - 1) - 1.0;
  } else {
    raw_hi = std::ldexp(1.0, static_cast<int>(s.length)) - 1.0;
  }
  double a = raw_lo * s.factor + s.offset;
  double b = raw_hi * s.factor + s.offset;
  if (a > b) std::swap(a, b);
  return {a, b};
}

class Binder {
 public:
  Binder(const dbc::Database& db, const CyclicFrameOptions& options) : db_(db), options_(options) {}

  std::string error;

  /// Finds and checks one message; fills the codec, size, id, period and E2E.
  std::optional<protocol::MessageCodec> message(std::string_view name,
                                                std::chrono::milliseconds override_cycle,
                                                std::string_view config_key, std::uint8_t& size,
                                                std::uint32_t& id, bool& extended,
                                                std::chrono::nanoseconds& period,
                                                protocol::E2EConfig& e2e) {
    const dbc::Message* m = db_.find_message(name);
    if (m == nullptr) {
      fail(fmt::format("{}: no message '{}' (the gateway sends it)", options_.source_name, name));
      return std::nullopt;
    }
    msg_ = m;
    auto codec = protocol::MessageCodec::build(*m);
    if (!codec) {
      fail(fmt::format("{}: message '{}': {}", options_.source_name, name,
                       protocol::to_string(codec.error().code)));
      return std::nullopt;
    }
    const unsigned max_len = options_.fd ? protocol::kFdMaxLen : protocol::kClassicMaxLen;
    if (m->size < 2 || m->size > max_len ||
        (options_.fd && !protocol::is_valid_fd_length(m->size))) {
      fail(fmt::format("{}: message '{}' is {} bytes long; the gateway needs 2..{} ({})",
                       options_.source_name, name, m->size, max_len,
                       options_.fd ? "a valid CAN FD length" : "classic CAN; set can.fd for more"));
      return std::nullopt;
    }
    size = static_cast<std::uint8_t>(m->size);
    id = m->id;
    extended = m->extended;

    std::int64_t cycle_ms = override_cycle.count();
    if (cycle_ms == 0) {
      cycle_ms = integer_attribute(db_, *m, "GenMsgCycleTime").value_or(0);
      if (cycle_ms <= 0) {
        fail(
            fmt::format("{}: message '{}' has no GenMsgCycleTime and the configuration sets "
                        "none ({})",
                        options_.source_name, name, config_key));
        return std::nullopt;
      }
    }
    if (cycle_ms < 1 || cycle_ms > 65535) {
      fail(fmt::format("{}: message '{}': cycle time {} ms outside 1..65535 ms",
                       options_.source_name, name, cycle_ms));
      return std::nullopt;
    }
    period = std::chrono::milliseconds(cycle_ms);

    codec_ = &*codec;

    // E2E: AUTOSAR Profile 11 as the DBC declares it (E2E attributes, Crc / AliveCounter).
    auto bound = protocol::bind_e2e(db_, *codec);
    if (!bound) {
      fail(fmt::format("{}: {}", options_.source_name, bound.error()));
      return std::nullopt;
    }
    if (!*bound) {
      fail(
          fmt::format("{}: message '{}' is not E2E protected (E2EProfile); the gateway sends it "
                      "with AUTOSAR E2E Profile 11 (E2EProfile \"P11\")",
                      options_.source_name, name));
      return std::nullopt;
    }
    e2e = (*bound)->config;
    return std::move(*codec);
  }

  /// A signal of the current message that the gateway writes, checked against `need`.
  std::optional<protocol::SignalHandle> signal(const Need& need) {
    auto h = find(need.name);
    if (!h) return std::nullopt;
    const dbc::Signal& s = codec_->signal(*h);
    if (s.value_type != dbc::ValueType::kInteger) {
      fail(where(need.name, "must be an integer signal, not a float"));
      return std::nullopt;
    }
    if (need.integer_scale && (s.factor != 1.0 || s.offset != 0.0)) {
      fail(where(need.name, "must have factor 1 and offset 0"));
      return std::nullopt;
    }
    const auto [lo, hi] = bit_range(s);
    const bool has_range = !(s.minimum == 0.0 && s.maximum == 0.0);
    const double slack = std::abs(s.factor) / 2.0;
    if (has_range && (s.minimum < lo - slack || s.maximum > hi + slack)) {
      fail(where(need.name, fmt::format("its range [{}, {}] does not fit its {} bits (they hold "
                                        "[{}, {}])",
                                        s.minimum, s.maximum, s.length, lo, hi)));
      return std::nullopt;
    }
    const double dlo = has_range ? std::max(lo, s.minimum) : lo;
    const double dhi = has_range ? std::min(hi, s.maximum) : hi;
    if (need.lo < dlo - slack || need.hi > dhi + slack) {
      fail(where(need.name, fmt::format("too narrow: the gateway sends [{}, {}], the signal "
                                        "holds [{}, {}] ({} bits{})",
                                        need.lo, need.hi, dlo, dhi, s.length,
                                        s.is_signed ? ", signed" : ", unsigned")));
      return std::nullopt;
    }
    return h;
  }

  /// Value-table names must give the gateway's numbers (when the signal has a table).
  bool choices(protocol::SignalHandle h, std::span<const Choice> expected) {
    const dbc::Signal& s = codec_->signal(h);
    if (s.choices.empty()) return true;
    for (const Choice& c : expected) {
      const auto raw = codec_->find_choice(h, c.text);
      if (!raw || *raw != static_cast<std::uint64_t>(c.value)) {
        fail(where(s.name, fmt::format("value table must map \"{}\" to {}", c.text, c.value)));
        return false;
      }
    }
    return true;
  }

  /// No two signals of the message share a bit, and every used signal lies in the frame.
  bool layout(std::uint8_t size) {
    std::array<std::int16_t, 512> owner{};
    owner.fill(-1);
    for (std::size_t i = 0; i < codec_->signal_count(); ++i) {
      const protocol::SignalHandle h = codec_->handle_at(i);
      const dbc::Signal& s = codec_->signal(h);
      if (s.mux_role == dbc::MuxRole::kMultiplexed ||
          s.mux_role == dbc::MuxRole::kMultiplexedMultiplexor)
        continue;
      for (std::uint32_t bit : codec_->signal_bits(h)) {
        if (bit / 8 >= size) {
          fail(where(s.name,
                     fmt::format("bit {} lies beyond the {} bytes of the message", bit, size)));
          return false;
        }
        if (owner[bit] >= 0) {
          const dbc::Signal& other = codec_->signal(codec_->handle_at(owner[bit]));
          fail(fmt::format("{}: message '{}': signals '{}' and '{}' overlap (bit {})",
                           options_.source_name, msg_->name, other.name, s.name, bit));
          return false;
        }
        owner[bit] = static_cast<std::int16_t>(i);
      }
    }
    return true;
  }

  const protocol::MessageCodec* codec_ = nullptr;

 private:
  std::optional<protocol::SignalHandle> find(std::string_view name) {
    auto h = codec_->find_signal(name);
    if (!h) {
      fail(fmt::format("{}: message '{}' has no signal '{}' (the gateway writes it)",
                       options_.source_name, msg_->name, name));
      return std::nullopt;
    }
    const dbc::Signal& s = codec_->signal(*h);
    if (s.mux_role != dbc::MuxRole::kNone || !s.extended_mux.empty()) {
      fail(where(name, "must not be multiplexed"));
      return std::nullopt;
    }
    return *h;
  }
  std::string where(std::string_view signal, std::string_view what) const {
    return fmt::format("{}: message '{}', signal '{}': {}", options_.source_name, msg_->name,
                       signal, what);
  }
  void fail(std::string message) {
    if (error.empty()) error = std::move(message);
  }

  const dbc::Database& db_;
  const CyclicFrameOptions& options_;
  const dbc::Message* msg_ = nullptr;
};

constexpr Choice kStatusChoices[] = {
    {"OK", 0}, {"NOT_CALIBRATED", 1}, {"CALIBRATING", 2}, {"DEGRADED", 3}, {"FAULT", 4}};
constexpr Choice kCanStateChoices[] = {
    {"ERROR_ACTIVE", 0}, {"ERROR_WARNING", 1}, {"ERROR_PASSIVE", 2}, {"BUS_OFF", 3}};

struct Meta {
  std::uint8_t size = 8;
  std::uint32_t id = 0;
  bool extended = false;
  std::chrono::nanoseconds period{0};
};

}  // namespace

std::string_view to_string(AngleStatus s) noexcept {
  switch (s) {
    case AngleStatus::kOk:
      return "OK";
    case AngleStatus::kNotCalibrated:
      return "NOT_CALIBRATED";
    case AngleStatus::kCalibrating:
      return "CALIBRATING";
    case AngleStatus::kDegraded:
      return "DEGRADED";
    case AngleStatus::kFault:
      return "FAULT";
  }
  return "?";
}

std::expected<CyclicFrameEncoder, std::string> CyclicFrameEncoder::create(
    const dbc::Database& database, const CyclicFrameOptions& options) {
  Binder b(database, options);

  // ---- AngleData
  Meta angle{};
  protocol::E2EConfig angle_e2e{};
  auto angle_codec =
      b.message(kAngleDataMessage, options.angle_data_cycle, "frames.angle_data_cycle_ms",
                angle.size, angle.id, angle.extended, angle.period, angle_e2e);
  if (!angle_codec) return std::unexpected(b.error);
  b.codec_ = &*angle_codec;
  AngleSignals a{};
  const auto status = b.signal({"Status", 0, 4, true});
  const auto security = b.signal({"SecurityDisabled", 0, 1, true});
  std::optional<protocol::SignalHandle> angle_sig;
  if (status && security) {
    const auto probe = angle_codec->find_signal("Angle");
    const double factor = probe ? std::abs(angle_codec->signal(*probe).factor) : 0.01;
    angle_sig = b.signal({"Angle", 0.0, 360.0 - factor, false});
  }
  const auto turns = angle_sig ? b.signal({"Turns", -1, 1, false}) : std::nullopt;
  const auto velocity = turns ? b.signal({"Velocity", -1, 1, false}) : std::nullopt;
  if (!velocity) return std::unexpected(b.error);
  if (!b.choices(*status, kStatusChoices) || !b.layout(angle.size)) return std::unexpected(b.error);
  a = AngleSignals{*status, *security, *angle_sig, *turns, *velocity};

  // The SNA raw value, looked up once here (the per-frame path only copies it): the VAL_ "SNA"
  // entry, else all ones.
  const dbc::Signal& angle_def = angle_codec->signal(a.angle);
  const auto sna_choice = angle_codec->find_choice(a.angle, "SNA");
  const std::uint64_t sna = sna_choice               ? *sna_choice
                            : angle_def.length >= 64 ? ~std::uint64_t{0}
                                                     : (std::uint64_t{1} << angle_def.length) - 1;
  const double step = std::abs(angle_def.factor);
  const double max_deg = 360.0 - step;
  const auto max_raw = angle_codec->to_raw(a.angle, max_deg, protocol::RangePolicy::kClamp);
  if (!max_raw || sna <= *max_raw) {
    return std::unexpected(fmt::format(
        "{}: message 'AngleData', signal 'Angle': the SNA value {} collides with valid angles "
        "(0..{} deg)",
        options.source_name, sna, max_deg));
  }

  // ---- Diagnostics
  Meta diag{};
  protocol::E2EConfig diag_e2e{};
  auto diag_codec =
      b.message(kDiagnosticsMessage, options.diagnostics_cycle, "frames.diagnostics_cycle_ms",
                diag.size, diag.id, diag.extended, diag.period, diag_e2e);
  if (!diag_codec) return std::unexpected(b.error);
  b.codec_ = &*diag_codec;
  DiagnosticsSignals d{};
  const std::pair<std::string_view, protocol::SignalHandle*> flags[] = {
      {"RadiusOutOfRange", &d.radius_out_of_range},
      {"OffsetDrift", &d.offset_drift},
      {"HallMismatch", &d.hall_mismatch},
      {"Saturated", &d.saturated},
      {"SensorStale", &d.sensor_stale},
      {"CalibrationInvalid", &d.calibration_invalid},
      {"TxOverflow", &d.tx_overflow},
      {"DiagnosticBand", &d.diagnostic_band},
      {"SignalStuck", &d.signal_stuck}};
  for (const auto& [name, handle] : flags) {
    const auto h = b.signal({name, 0, 1, true});
    if (!h) return std::unexpected(b.error);
    *handle = *h;
  }
  const auto can_state = b.signal({"CanErrorState", 0, 3, true});
  const auto radius = can_state ? b.signal({"Radius", 0, 100, false}) : std::nullopt;
  const auto drift_sin = radius ? b.signal({"OffsetDriftSin", -1, 1, false}) : std::nullopt;
  const auto drift_cos = drift_sin ? b.signal({"OffsetDriftCos", -1, 1, false}) : std::nullopt;
  if (!drift_cos) return std::unexpected(b.error);
  if (!b.choices(*can_state, kCanStateChoices) || !b.layout(diag.size))
    return std::unexpected(b.error);
  d.can_error_state = *can_state;
  d.radius = *radius;
  d.offset_drift_sin = *drift_sin;
  d.offset_drift_cos = *drift_cos;

  Bound angle_bound{std::move(*angle_codec),
                    protocol::E2EProtector(angle_e2e),
                    angle.id,
                    angle.extended,
                    angle.size,
                    angle.period};
  Bound diag_bound{std::move(*diag_codec),
                   protocol::E2EProtector(diag_e2e),
                   diag.id,
                   diag.extended,
                   diag.size,
                   diag.period};
  CyclicFrameEncoder enc(std::move(angle_bound), std::move(diag_bound));
  enc.a_ = a;
  enc.d_ = d;
  enc.angle_sna_raw_ = sna;
  enc.angle_step_deg_ = step;
  enc.angle_max_deg_ = max_deg;
  enc.fd_ = options.fd;
  enc.brs_ = options.brs;
  return enc;
}

void CyclicFrameEncoder::begin(const Bound& b, protocol::CanFrame& out) const noexcept {
  out.id = b.id;
  out.extended = b.extended;
  out.fd = fd_;
  out.fd_flags = (fd_ && brs_) ? protocol::kFdFlagBrs : std::uint8_t{0};
  out.remote = false;
  out.error = false;
  out.len = b.size;
  std::fill_n(out.data.begin(), b.size, std::uint8_t{0});
}

void CyclicFrameEncoder::put_raw(const Bound& b, protocol::SignalHandle h, std::uint64_t raw,
                                 protocol::CanFrame& out) noexcept {
  const auto r = b.codec.encode_raw(h, raw, std::span<std::uint8_t>(out.data.data(), b.size),
                                    protocol::RangePolicy::kClamp);
  if (!r)
    ++counters_.encode_errors;
  else if (*r == protocol::EncodeStatus::kClamped)
    ++counters_.clamped;
}

void CyclicFrameEncoder::put(const Bound& b, protocol::SignalHandle h, double value,
                             protocol::CanFrame& out) noexcept {
  const auto r = b.codec.encode_physical(h, value, std::span<std::uint8_t>(out.data.data(), b.size),
                                         protocol::RangePolicy::kClamp);
  if (!r)
    ++counters_.encode_errors;
  else if (*r == protocol::EncodeStatus::kClamped)
    ++counters_.clamped;
}

std::uint8_t CyclicFrameEncoder::finish(Bound& b, protocol::CanFrame& out) noexcept {
  const std::uint8_t counter = b.e2e.next_counter();
  if (!b.e2e.protect(std::span<std::uint8_t>(out.data.data(), b.size))) ++counters_.encode_errors;
  return counter;  // the counter written (protect only fails on a bug: counted above)
}

std::uint8_t CyclicFrameEncoder::encode(const AngleDataValues& v,
                                        protocol::CanFrame& out) noexcept {
  begin(angle_, out);
  put_raw(angle_, a_.status, static_cast<std::uint64_t>(v.status), out);
  put_raw(angle_, a_.security_disabled, v.security_disabled ? 1u : 0u, out);
  double turns = static_cast<double>(v.turns);
  if (v.angle_valid && std::isfinite(v.angle_deg)) {
    double deg = v.angle_deg;
    // 359.996 rounds to 360.00 (above the DBC maximum): that is 0.00 of the next turn, so that
    // 360·Turns + Angle stays the position.
    if (deg > angle_max_deg_ + angle_step_deg_ / 2.0) {
      deg = 0.0;
      turns += 1.0;
    } else if (deg < 0.0) {
      deg = 0.0;
    }
    put(angle_, a_.angle, deg, out);
  } else {
    put_raw(angle_, a_.angle, angle_sna_raw_, out);
  }
  put(angle_, a_.turns, turns, out);
  put(angle_, a_.velocity, std::isfinite(v.velocity_dps) ? v.velocity_dps : 0.0, out);
  ++counters_.angle_frames;
  return finish(angle_, out);
}

std::uint8_t CyclicFrameEncoder::encode(const DiagnosticsValues& v,
                                        protocol::CanFrame& out) noexcept {
  namespace h = calib::health;
  begin(diag_, out);
  const auto flag = [&](protocol::SignalHandle s, bool on) {
    put_raw(diag_, s, on ? 1u : 0u, out);
  };
  flag(d_.radius_out_of_range, (v.health & h::kRadiusOutOfRange) != 0);
  flag(d_.offset_drift, (v.health & h::kOffsetDrift) != 0);
  flag(d_.hall_mismatch, (v.health & h::kHallMismatch) != 0);
  flag(d_.saturated, (v.health & h::kSaturated) != 0);
  flag(d_.sensor_stale, v.sensor_stale);
  flag(d_.calibration_invalid, v.calibration_invalid);
  flag(d_.tx_overflow, v.tx_overflow);
  flag(d_.diagnostic_band, (v.health & h::kDiagnosticBand) != 0);
  flag(d_.signal_stuck, (v.health & h::kSignalStuck) != 0);
  put_raw(diag_, d_.can_error_state, static_cast<std::uint64_t>(v.can_state), out);
  const auto finite = [](double x) { return std::isfinite(x) ? x : 0.0; };
  put(diag_, d_.radius, finite(v.radius_percent), out);
  put(diag_, d_.offset_drift_sin, finite(v.offset_drift_sin_mv), out);
  put(diag_, d_.offset_drift_cos, finite(v.offset_drift_cos_mv), out);
  ++counters_.diagnostics_frames;
  return finish(diag_, out);
}

}  // namespace agw::gateway::pipeline
