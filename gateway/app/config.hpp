// gateway/app/config.hpp — the daemon's configuration: one TOML file (every key, its default and
// meaning: gateway/CONFIG.md) plus command-line overrides.
//
// Contract:
//  - load_config() reads the file with toml++; a syntax error, an unknown key (with the list of
//    the known ones), a value of the wrong type or outside its range is an error
//    "FILE:LINE:COL: message". A missing file is an error naming it. Keys left out keep their
//    defaults (the values below).
//  - Relative paths in the file (dbc.path, store.path, security.key_file, replay.path,
//    sim.scenario when it names a file, timing.record_file) are relative to the file's
//    directory; relative paths on the command line are relative to the working directory.
//  - parse_source_spec() reads `--source sim[:SCENARIO] | replay:PATH | hw`.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <string>
#include <string_view>
#include <vector>

#include "calib/angle_processor.hpp"
#include "gateway/commands/calib_core_engine.hpp"
#include "gateway/source/hw/hw_config.hpp"
#include "gateway/source/replay/replay_source.hpp"

namespace agw::gateway::app {

enum class SourceKind : std::uint8_t { kSim, kReplay, kHw };
enum class LogFormat : std::uint8_t { kAuto, kJournal, kPlain };
/// syslog priorities (the `<N>` prefix journald understands).
enum class LogLevel : std::uint8_t { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

[[nodiscard]] std::string_view to_string(SourceKind kind) noexcept;

struct GatewayConfig {
  std::string file;  ///< the configuration file read ("" = built-in defaults)

  // [can]
  std::string interface = "can0";
  bool can_fd = false;
  bool can_fd_brs = false;
  int send_buffer = 0;  ///< SO_SNDBUF bytes, 0 = kernel default

  // [dbc]
  std::string dbc_path = "/usr/share/angle-gateway/angle_gateway.dbc";
  bool dbc_strict = true;

  // [frames]
  std::chrono::milliseconds angle_data_cycle{0};   ///< 0 = GenMsgCycleTime of the DBC
  std::chrono::milliseconds diagnostics_cycle{0};  ///< 0 = GenMsgCycleTime of the DBC

  // [source]
  SourceKind source = SourceKind::kSim;
  std::chrono::microseconds tick_period{1000};
  std::chrono::milliseconds stale_timeout{50};
  std::size_t max_samples_per_tick = 4096;

  // [sim]
  std::string sim_scenario = "demo";
  std::chrono::milliseconds sim_max_lag{200};

  // [replay]
  source::replay::ReplayOptions replay{};

  // [hw] (+ subtables)
  source::hw::HwSourceConfig hw{};

  // [processing]
  calib::AngleProcessorConfig processor{};

  // [calibration]
  commands::CalibCoreEngineConfig engine{};
  std::chrono::milliseconds progress_interval{50};
  std::chrono::milliseconds response_max_age{1000};
  std::chrono::milliseconds command_poll_interval{10};

  // [store]
  std::string store_path = "/var/lib/angle-gateway/calibration.json";

  // [security]
  bool security_enabled = true;
  std::string key_file = "/etc/angle-gateway/key";

  // [process]
  int sched_priority = 0;  ///< SCHED_FIFO priority 1..99 of the event-loop thread; 0 = off
  std::vector<int> cpu_affinity;
  bool lock_memory = false;  ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  bool realtime_required = false;
  bool sd_notify = true;

  // [log]
  LogFormat log_format = LogFormat::kAuto;
  LogLevel log_level = LogLevel::kInfo;
  std::chrono::milliseconds status_interval{0};  ///< periodic status line; 0 = off

  // [timing]
  std::string timing_file;  ///< "" = off
  std::size_t timing_capacity = 200'000;

  // [debug] — test-only knobs, off by default; never set them in a vehicle.
  /// Sleep this long in every sample tick, between the wake-up and the frames: a gateway made
  /// slow on its own path, for the tests that show the timing checks catch it.
  std::chrono::microseconds debug_tick_delay{0};
};

/// Reads `path` over the defaults.
[[nodiscard]] std::expected<GatewayConfig, std::string> load_config(const std::string& path);

/// Same, from text; `name` is used in messages and as the base for relative paths.
[[nodiscard]] std::expected<GatewayConfig, std::string> parse_config(std::string_view text,
                                                                     const std::string& name);

/// Applies `--source SPEC` (sim, sim:SCENARIO, replay:PATH, hw).
[[nodiscard]] std::expected<void, std::string> apply_source_spec(GatewayConfig& config,
                                                                 std::string_view spec);

/// Checks what can be checked without I/O across sections (e.g. the hw section when the
/// source is hw). Empty when fine.
[[nodiscard]] std::string validate(const GatewayConfig& config);

}  // namespace agw::gateway::app
