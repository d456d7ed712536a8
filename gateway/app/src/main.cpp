// angle-gateway — the daemon's entry point: command line (CLI11), configuration, start-up,
// run. Exit status: 0 after SIGTERM/SIGINT or the end of a replay; 1 start-up or run-time
// failure; 2 command-line or configuration error (systemd: RestartPreventExitStatus=2).
// CLI11 2.1 inlined here trips GCC 12's -Wnull-dereference (a false positive inside
// std::string's move in CLI::detail::split); the warning is off for this file only.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "gateway/app/config.hpp"
#include "gateway/app/log.hpp"
#include "gateway/app/src/daemon.hpp"

#include "common/clock.hpp"

namespace {

constexpr int kExitFailure = 1;

constexpr int kExitConfig = 2;

}  // namespace

int main(int argc, char** argv) {
  using namespace agw::gateway;
  CLI::App app{
      "angle-gateway — TMAG6180/6181 angle sensor to CAN: samples the sensor (or a simulation "
      "or recording), calibrates, sends AngleData/Diagnostics as defined by the DBC and answers "
      "calibration commands (CalCommand → CalResponse) over SocketCAN.\n"
      "Configuration keys: gateway/CONFIG.md. Stops cleanly on SIGTERM/SIGINT.",
      "angle-gateway"};
  std::string config_file, interface, source, store, dbc;
  bool insecure = false, check = false;
  app.add_option("-c,--config", config_file, "TOML configuration file (default: built-in defaults)")
      ->check(CLI::ExistingFile);
  app.add_option("-i,--interface", interface, "CAN interface, overrides can.interface");
  app.add_option("-s,--source", source,
                 "sample source, overrides source.kind: sim, sim:SCENARIO (name or TOML file), "
                 "replay:PATH (samples CSV) or hw");
  app.add_option("--store", store, "calibration file, overrides store.path");
  app.add_option("--dbc", dbc, "DBC file, overrides dbc.path");
  app.add_flag("--insecure", insecure,
               "bench mode: no seed/key for calibration commands (security.enabled = false); "
               "logged loudly and signalled in AngleData.SecurityDisabled");
  app.add_flag("--check", check,
               "check the configuration, the DBC binding, the key file and the source, then exit");
  app.set_version_flag("--version", "angle-gateway 0.1.0");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitConfig;
  }

  app::Logger log;
  app::GatewayConfig config;
  if (!config_file.empty()) {
    auto loaded = app::load_config(config_file);
    if (!loaded) {
      log.error("{}", loaded.error());
      return kExitConfig;
    }
    config = std::move(*loaded);
  }
  if (!interface.empty()) config.interface = interface;
  if (!store.empty()) config.store_path = store;
  if (!dbc.empty()) config.dbc_path = dbc;
  if (insecure) config.security_enabled = false;
  if (!source.empty()) {
    if (auto applied = app::apply_source_spec(config, source); !applied) {
      log.error("{}", applied.error());
      return kExitConfig;
    }
  }
  log.configure(config.log_format, config.log_level);
  if (const std::string why = validate(config); !why.empty()) {
    log.error("{}{}", config.file.empty() ? "" : config.file + ": ", why);
    return kExitConfig;
  }

  auto daemon = app::GatewayDaemon::create(config, log);
  if (!daemon) {
    log.error("{}", daemon.error());
    log.error("start-up failed");
    return kExitFailure;
  }
  if (check) {
    log.notice("configuration OK");
    return 0;
  }
  const int status = (*daemon)->run();
  const std::int64_t stop_ns = (*daemon)->stop_started_ns();
  const auto stopped = [&] {
    log.notice("stopped (exit status {}), {:.1f} ms after the stop request", status,
               static_cast<double>(agw::common::monotonic_ns() - stop_ns) * 1e-6);
  };
  if ((*daemon)->job_running()) {
    // A fit or save is still running on the worker: do not wait for it (the store is
    // crash-safe: the file is old or new), so that a stop takes well under 100 ms.
    log.notice("a calibration job is still running: exiting without waiting for it");
    stopped();
    std::fflush(nullptr);
    std::_Exit(status);
  }
  daemon->reset();
  stopped();
  return status;
}
