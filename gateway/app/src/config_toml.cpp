// parse_config: the TOML file into a GatewayConfig, one function per section, with the tree's one
// TOML reader (calib/io/toml_reader.hpp). Every key is documented in gateway/CONFIG.md.
#include <fmt/format.h>
#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <utility>

#include "calib/io/toml_reader.hpp"
#include "calib/sim/scenarios.hpp"
#include "gateway/app/config.hpp"

namespace agw::gateway::app {
namespace {

using calib::io::IoErrc;
using Read = calib::io::TomlReader::Read;
using Bias = source::hw::LineRequest::Bias;

std::string unknown_key(std::string_view key, const std::string& path, std::string_view known) {
  const std::string sub = path.empty() ? std::string(key) : path + "." + std::string(key);
  return fmt::format("unknown key '{}' (known {}: {})", sub,
                     path.empty() ? "sections" : "keys of [" + path + "]", known);
}

constexpr calib::io::TomlReader::Wording kConfigWording{unknown_key, "is outside",
                                                        "a boolean (true or false)", true};

/// The shared reader plus what only the configuration has: paths relative to the file,
/// durations in the unit of the key name, integer lists.
class ConfigReader : public calib::io::TomlReader {
 public:
  ConfigReader(std::string file, std::string dir)
      : TomlReader(std::move(file), kConfigWording), dir_(std::move(dir)) {}

  template <class Duration>
  Read millis(Duration& out, std::int64_t lo, std::int64_t hi) {
    return [this, &out, lo, hi](const toml::node& n, const std::string& path) {
      const auto* i = n.as_integer();
      if (i == nullptr) return wrong_type(n, path, "an integer (milliseconds)");
      const std::int64_t v = i->get();
      if (v < lo || v > hi)
        return fail(IoErrc::kOutOfRange, n.source(),
                    fmt::format("{}: {} ms is outside [{}, {}] ms", path, v, lo, hi));
      out = std::chrono::duration_cast<Duration>(std::chrono::milliseconds(v));
      return true;
    };
  }

  /// Whole microseconds in [lo, hi].
  Read micros(std::chrono::microseconds& out, std::int64_t lo, std::int64_t hi) {
    return [this, &out, lo, hi](const toml::node& n, const std::string& path) {
      std::int64_t us = 0;
      if (!integer(us, lo, hi)(n, path)) return false;
      out = std::chrono::microseconds(us);
      return true;
    };
  }

  /// A duration in a unit given by the key name, as a number (fractions allowed).
  Read nanos(std::chrono::nanoseconds& out, double unit_ns, double lo, double hi) {
    return [this, &out, unit_ns, lo, hi](const toml::node& n, const std::string& path) {
      double v = 0.0;
      if (!number(v, lo, hi)(n, path)) return false;
      out = std::chrono::nanoseconds(static_cast<std::int64_t>(std::llround(v * unit_ns)));
      return true;
    };
  }

  /// A file path; relative ones are taken from the configuration file's directory.
  Read path(std::string& out, bool allow_empty = false) {
    return [this, &out, allow_empty](const toml::node& n, const std::string& key) {
      std::string v;
      if (!text(v, !allow_empty)(n, key)) return false;
      out = resolve(v);
      return true;
    };
  }

  std::string resolve(const std::string& v) const {
    if (v.empty() || v.front() == '/' || dir_.empty()) return v;
    return (std::filesystem::path(dir_) / v).lexically_normal().string();
  }

  Read int_list(std::vector<int>& out, int lo, int hi) {
    return [this, &out, lo, hi](const toml::node& n, const std::string& path) {
      const auto* a = n.as_array();
      if (a == nullptr) return wrong_type(n, path, "an array of integers");
      std::vector<int> values;
      for (std::size_t i = 0; i < a->size(); ++i) {
        int v = 0;
        if (!integer(v, lo, hi)(*a->get(i), fmt::format("{}[{}]", path, i))) return false;
        values.push_back(v);
      }
      out = std::move(values);
      return true;
    };
  }

 private:
  std::string dir_;
};

// ---- one function per section ----------------------------------------------------------------

Read can_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"interface", r.text(c.interface, true)},
      {"fd", r.boolean(c.can_fd)},
      {"fd_brs", r.boolean(c.can_fd_brs)},
      {"send_buffer", r.integer(c.send_buffer, 0, 1 << 24)},
  });
}

Read dbc_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"path", r.path(c.dbc_path)},
      {"strict", r.boolean(c.dbc_strict)},
  });
}

Read frames_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"angle_data_cycle_ms", r.millis(c.angle_data_cycle, 0, 65535)},
      {"diagnostics_cycle_ms", r.millis(c.diagnostics_cycle, 0, 65535)},
  });
}

Read source_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"kind", r.choice<SourceKind>(c.source, {{"sim", SourceKind::kSim},
                                               {"replay", SourceKind::kReplay},
                                               {"hw", SourceKind::kHw}})},
      {"tick_us", r.micros(c.tick_period, 100, 1'000'000)},
      {"stale_timeout_ms", r.millis(c.stale_timeout, 1, 60'000)},
      {"max_samples_per_tick", r.integer(c.max_samples_per_tick, 1, 1'000'000)},
  });
}

Read sim_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"scenario",
       [&](const toml::node& n, const std::string& path) {
         std::string v;
         if (!r.text(v, true)(n, path)) return false;
         // A built-in name stays a name; anything else is a file path.
         c.sim_scenario = calib::sim::named_scenario(v) ? v : r.resolve(v);
         return true;
       }},
      {"max_lag_ms", r.millis(c.sim_max_lag, 1, 60'000)},
  });
}

Read replay_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"path", r.path(c.replay.path)},
      {"loop", r.boolean(c.replay.loop)},
      {"on_end", r.choice<source::replay::ReplayEnd>(c.replay.on_end,
                                                     {{"stop", source::replay::ReplayEnd::kStop},
                                                      {"hold", source::replay::ReplayEnd::kHold}})},
      {"speed", r.number(c.replay.speed, 0.0, 1000.0, true)},
  });
}

Read gpio_line(ConfigReader& r, source::hw::GpioLineConfig& line) {
  return r.section({
      {"offset", r.integer(line.offset, -1, 4095)},
      {"active_low", r.boolean(line.active_low)},
      {"bias", r.choice<Bias>(line.bias, {{"as-is", Bias::kAsIs},
                                          {"disable", Bias::kDisable},
                                          {"pull-up", Bias::kPullUp},
                                          {"pull-down", Bias::kPullDown}})},
  });
}

Read turns_section(ConfigReader& r, source::hw::TurnsConfig& t) {
  return r.section({
      {"enabled", r.boolean(t.enabled)},
      {"at_start",
       r.choice<source::hw::TurnsStartAction>(
           t.at_start, {{"none", source::hw::TurnsStartAction::kNone},
                        {"enable-if-no-carrier", source::hw::TurnsStartAction::kEnableIfNoCarrier},
                        {"enable", source::hw::TurnsStartAction::kEnable},
                        {"reset-and-enable", source::hw::TurnsStartAction::kResetAndEnable}})},
      {"restart_delay_ms", r.nanos(t.restart_delay, 1e6, 0, 60'000)},
      {"line", gpio_line(r, t.line)},
      {"drive", gpio_line(r, t.drive)},
      {"pwm", r.section({
                  {"carrier_hz", r.number(t.pwm.carrier_hz, 0, 1e7, true)},
                  {"period_tolerance", r.number(t.pwm.period_tolerance, 0, 1)},
                  {"duty_at_zero", r.number(t.pwm.duty_at_zero, 0, 1)},
                  {"duty_per_count", r.number(t.pwm.duty_per_count, -1, 1)},
                  {"min_pulse_ns", r.integer(t.pwm.min_pulse_ns, 0, 1'000'000'000)},
                  {"average_periods", r.integer(t.pwm.average_periods, 1, 64)},
                  {"confirm_periods", r.integer(t.pwm.confirm_periods, 1, 1000)},
                  {"lost_after_periods", r.integer(t.pwm.lost_after_periods, 2, 100000)},
                  {"max_fraction", r.number(t.pwm.max_fraction, 0, 0.5, true)},
              })},
      {"timing", r.section({
                     {"enable_low_ns", r.integer(t.timing.enable_low_ns, 0, 1'000'000'000)},
                     {"reset_low_ns", r.integer(t.timing.reset_low_ns, 0, 1'000'000'000)},
                     {"gap_ns", r.integer(t.timing.gap_ns, 0, 1'000'000'000)},
                 })},
  });
}

Read hw_section(ConfigReader& r, source::hw::HwSourceConfig& h) {
  return r.section({
      {"sysfs_root", r.text(h.sysfs_root, true)},
      {"dev_dir", r.text(h.dev_dir, true)},
      {"device", r.text(h.device)},
      {"capture", r.choice<source::hw::CaptureMode>(h.capture, {{"buffered", source::hw::CaptureMode::kBuffered},
                                                        {"polled", source::hw::CaptureMode::kPolledRaw}})},
      {"sampling_frequency_hz", r.number(h.sampling_frequency_hz, 0.0, 1e7)},
      {"trigger", r.text(h.trigger)},
      {"buffer_length", r.integer(h.buffer_length, 0, 1 << 24)},
      {"watermark", r.integer(h.watermark, 0, 1 << 24)},
      {"read_block_records", r.integer(h.read_block_records, 1, 1 << 20)},
      {"use_timestamp", r.boolean(h.use_timestamp)},
      {"timestamp_clock", r.text(h.timestamp_clock)},
      {"gpio_chip", r.text(h.gpio_chip)},
      {"latch_mode", r.choice<source::hw::LatchMode>(h.latch_mode, {{"edges", source::hw::LatchMode::kEdges},
                                                            {"level", source::hw::LatchMode::kLevel}})},
      {"orientation",
       r.choice<source::hw::Orientation>(h.orientation, {{"mirrored", source::hw::Orientation::kMirrored},
                                                 {"ti-measured", source::hw::Orientation::kTiMeasured}})},
      {"counter_direction",
       [&](const toml::node& n, const std::string& path) {
         int v = 0;
         if (!r.integer(v, -1, 1)(n, path)) return false;
         if (v == 0) return r.fail(IoErrc::kOutOfRange, n.source(), path + ": must be +1 or -1");
         h.counter_direction = v;
         return true;
       }},
      {"data_timeout_ms", r.nanos(h.data_timeout, 1e6, 1, 600'000)},
      {"reconnect_interval_ms", r.nanos(h.reconnect_interval, 1e6, 1, 600'000)},
      {"watchdog_interval_ms", r.nanos(h.watchdog_interval, 1e6, 1, 600'000)},
      {"wake_settle_ms", r.nanos(h.wake_settle, 1e6, 0, 60'000)},
      {"overrun_gap_factor", r.number(h.overrun_gap_factor, 1.0, 100.0, true)},
      {"edge_queue_capacity", r.integer(h.edge_queue_capacity, 16, 1 << 20)},
      {"channels", r.section({
                       {"sin_p", r.text(h.channels.sin_p, true)},
                       {"sin_n", r.text(h.channels.sin_n)},
                       {"cos_p", r.text(h.channels.cos_p, true)},
                       {"cos_n", r.text(h.channels.cos_n)},
                   })},
      {"q0", gpio_line(r, h.q0)},
      {"q1", gpio_line(r, h.q1)},
      {"sleep", gpio_line(r, h.sleep)},
      {"turns", turns_section(r, h.turns)},
  });
}

Read processing_section(ConfigReader& r, calib::AngleProcessorConfig& p) {
  return r.section({
      {"vcc_v", r.number(p.vcc_v, 0.5, 10.0)},
      {"radius_min", r.number(p.radius_min, 0.0, 10.0)},
      {"radius_max", r.number(p.radius_max, 0.0, 10.0, true)},
      {"offset_drift_limit_v", r.number(p.offset_drift_limit_v, 0.0, 10.0, true)},
      {"offset_time_constant_s", r.number(p.offset_time_constant_s, 0.0, 3600.0, true)},
      {"hall_tolerance_deg", r.number(p.hall_tolerance_deg, 0.0, 90.0, true)},
      {"hall_mismatch_samples", r.integer(p.hall_mismatch_samples, 1, 1'000'000)},
      {"rail_margin_fraction", r.number(p.rail_margin_fraction, 0.0, 0.5)},
      {"diag_band_low_fraction", r.number(p.diag_band_low_fraction, 0.0, 0.5)},
      {"diag_band_high_fraction", r.number(p.diag_band_high_fraction, 0.5, 1.0)},
      {"stuck_timeout_s", r.number(p.stuck_timeout_s, 0.0, 3600.0, true)},
      {"stuck_epsilon_v", r.number(p.stuck_epsilon_v, 0.0, 1.0)},
      {"velocity_bandwidth_hz", r.number(p.velocity_bandwidth_hz, 0.0, 10'000.0, true)},
      {"max_gap_s", r.number(p.max_gap_s, 0.0, 3600.0, true)},
      {"use_quadrant_counter", r.boolean(p.use_quadrant_counter)},
  });
}

Read calibration_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"max_samples", r.integer(c.engine.capacity, 1024, 50'000'000)},
      {"progress_interval_ms", r.millis(c.progress_interval, 1, 60'000)},
      {"response_max_age_ms", r.millis(c.response_max_age, 1, 600'000)},
      {"poll_interval_ms", r.millis(c.command_poll_interval, 1, 1000)},
  });
}

Read security_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"enabled", r.boolean(c.security_enabled)},
      {"key_file", r.path(c.key_file)},
  });
}

Read process_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"sched_priority", r.integer(c.sched_priority, 0, 99)},
      {"cpu_affinity", r.int_list(c.cpu_affinity, 0, 1023)},
      {"lock_memory", r.boolean(c.lock_memory)},
      {"realtime_required", r.boolean(c.realtime_required)},
      {"sd_notify", r.boolean(c.sd_notify)},
  });
}

Read log_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"format", r.choice<LogFormat>(c.log_format, {{"auto", LogFormat::kAuto},
                                                    {"journal", LogFormat::kJournal},
                                                    {"plain", LogFormat::kPlain}})},
      {"level", r.choice<LogLevel>(c.log_level, {{"error", LogLevel::kError},
                                                 {"warning", LogLevel::kWarning},
                                                 {"notice", LogLevel::kNotice},
                                                 {"info", LogLevel::kInfo},
                                                 {"debug", LogLevel::kDebug}})},
      {"status_interval_ms", r.millis(c.status_interval, 0, 3'600'000)},
  });
}

Read timing_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({
      {"record_file", r.path(c.timing_file, true)},
      {"record_capacity", r.integer(c.timing_capacity, 1, 100'000'000)},
  });
}

Read debug_section(ConfigReader& r, GatewayConfig& c) {
  return r.section({{"tick_delay_us", r.micros(c.debug_tick_delay, 0, 1'000'000)}});
}

bool read_document(ConfigReader& r, const toml::table& root, GatewayConfig& c) {
  return r.fields(root, "",
                  {
                      {"can", can_section(r, c)},
                      {"dbc", dbc_section(r, c)},
                      {"frames", frames_section(r, c)},
                      {"source", source_section(r, c)},
                      {"sim", sim_section(r, c)},
                      {"replay", replay_section(r, c)},
                      {"hw", hw_section(r, c.hw)},
                      {"processing", processing_section(r, c.processor)},
                      {"calibration", calibration_section(r, c)},
                      {"store", r.section({{"path", r.path(c.store_path)}})},
                      {"security", security_section(r, c)},
                      {"process", process_section(r, c)},
                      {"log", log_section(r, c)},
                      {"timing", timing_section(r, c)},
                      {"debug", debug_section(r, c)},
                  });
}

}  // namespace

std::expected<GatewayConfig, std::string> parse_config(std::string_view text,
                                                       const std::string& name) {
  GatewayConfig c;
  c.file = name;
  const std::string dir = std::filesystem::path(name).parent_path().string();
  ConfigReader r(name, dir.empty() ? "." : dir);
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    return std::unexpected(fmt::format("{}:{}:{}: {}", name, e.source().begin.line,
                                       e.source().begin.column, e.description()));
  }
  if (!read_document(r, root, c)) return std::unexpected(r.error->to_string());
  if (c.processor.radius_min >= c.processor.radius_max)
    return std::unexpected(
        fmt::format("{}: processing.radius_min ({}) must be below "
                    "processing.radius_max ({})",
                    name, c.processor.radius_min, c.processor.radius_max));
  return c;
}

}  // namespace agw::gateway::app
