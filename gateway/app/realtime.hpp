// gateway/app/realtime.hpp — optional real-time settings of the event-loop thread: SCHED_FIFO
// priority, CPU affinity (both for the calling thread only: the calibration worker, created
// before, keeps the normal policy so a long fit never competes with sampling), and mlockall
// (process-wide). Each failure is one log line; with realtime_required it stops start-up.
#pragma once

#include "gateway/app/config.hpp"
#include "gateway/app/log.hpp"

namespace agw::gateway::app {

/// Returns false when a requested setting failed and config.realtime_required is set.
[[nodiscard]] bool apply_realtime(const GatewayConfig& config, const Logger& log);

}  // namespace agw::gateway::app
