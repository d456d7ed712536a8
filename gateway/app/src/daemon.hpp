// gateway/app/src/daemon.hpp — the angle-gateway process: builds every part from the configuration
// and runs them on one event loop (threads, data flow, failure behaviour: gateway/DESIGN.md).
//
// Contract:
//  - create() performs every start-up check (DBC binding, command frames, source start, key
//    file, CAN socket) and returns a message naming what is wrong; nothing is left running.
//    SIGTERM/SIGINT are blocked before the calibration worker thread exists.
//  - run() sends READY=1 to systemd (when started with Type=notify), dispatches until
//    SIGTERM/SIGINT or the end of a replay (on_end = stop), then returns the exit status (0).
//    The time from the signal to run() returning is one callback at most (well under 100 ms).
//  - job_running(): a fit or save is still on the worker; the caller may exit without waiting
//    (the store is crash-safe: the file is old or new, never broken).
#pragma once

#include <cstdint>
#include <expected>
#include <memory>
#include <string>

#include "gateway/app/config.hpp"
#include "gateway/app/log.hpp"

namespace agw::gateway::app {

class GatewayDaemon {
 public:
  [[nodiscard]] static std::expected<std::unique_ptr<GatewayDaemon>, std::string> create(
      const GatewayConfig& config, const Logger& log);
  ~GatewayDaemon();
  GatewayDaemon(const GatewayDaemon&) = delete;
  GatewayDaemon& operator=(const GatewayDaemon&) = delete;

  int run();
  [[nodiscard]] bool job_running() const;
  /// CLOCK_MONOTONIC (ns) at which run()'s loop returned (the signal was taken), for the
  /// "stopped in N ms" log line; 0 before.
  [[nodiscard]] std::int64_t stop_started_ns() const;

  struct Parts;  // everything the daemon owns (daemon.cpp)

 private:
  explicit GatewayDaemon(std::unique_ptr<Parts> parts);
  std::unique_ptr<Parts> p_;
};

}  // namespace agw::gateway::app
