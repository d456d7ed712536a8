// apply_realtime: see realtime.hpp.
#include "gateway/app/realtime.hpp"

#include <fmt/ranges.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <system_error>

namespace agw::gateway::app {

bool apply_realtime(const GatewayConfig& c, const Logger& log) {
  bool ok = true;
  const auto failed = [&](std::string_view what, int err) {
    const std::error_code ec(err, std::system_category());
    if (c.realtime_required) {
      log.error("{} failed: {} (process.realtime_required is set)", what, ec.message());
      ok = false;
    } else {
      log.warning("{} failed: {} (continuing without it)", what, ec.message());
    }
  };
  if (!c.cpu_affinity.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int cpu : c.cpu_affinity)
      CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) != 0)
      failed(fmt::format("CPU affinity {}", c.cpu_affinity), errno);
    else
      log.info("event loop pinned to CPU {}", fmt::join(c.cpu_affinity, ","));
  }
  if (c.sched_priority > 0) {
    sched_param p{};
    p.sched_priority = c.sched_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
      failed(fmt::format("SCHED_FIFO priority {}", c.sched_priority), errno);
    else
      log.info("event loop runs SCHED_FIFO priority {}", c.sched_priority);
  }
  if (c.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
      failed("mlockall", errno);
    else
      log.info("memory locked (mlockall)");
  }
  return ok;
}

}  // namespace agw::gateway::app
