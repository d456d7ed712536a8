// GatewayDaemon: see daemon.hpp and gateway/DESIGN.md.
#include "gateway/app/src/daemon.hpp"

#include <fmt/format.h>
#include <string.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <climits>
#include <optional>
#include <utility>

#include "calib/io/scenario_toml.hpp"
#include "gateway/app/realtime.hpp"
#include "gateway/app/sd_notify.hpp"
#include "gateway/can/can_socket.hpp"
#include "gateway/can/interface_monitor.hpp"
#include "gateway/commands/calib_core_engine.hpp"
#include "gateway/commands/command_frames.hpp"
#include "gateway/commands/command_state_machine.hpp"
#include "gateway/commands/job_runner.hpp"
#include "gateway/loop/event_loop.hpp"
#include "gateway/pipeline/can_transmitter.hpp"
#include "gateway/pipeline/cycle_clock.hpp"
#include "gateway/pipeline/cyclic_frames.hpp"
#include "gateway/pipeline/frame_timing.hpp"
#include "gateway/pipeline/pipeline.hpp"
#include "gateway/pipeline/response_queue.hpp"
#include "gateway/security/security_session.hpp"
#include "gateway/source/hw/hw_source.hpp"
#include "gateway/source/replay/replay_source.hpp"
#include "gateway/source/sim/sim_source.hpp"
#include "gateway/store/calibration_store.hpp"
#include "protocol/dbc/parser.hpp"

#include "common/clock.hpp"

namespace agw::gateway::app {
namespace dbc = protocol::dbc;
namespace {

using common::monotonic_ns;

constexpr int kMaxFramesPerWakeup = 64;  // then the loop serves timers before more frames
constexpr int kErrorFrameLogsPerSecond = 10;

std::string_view link_words(can::LinkState s) {
  switch (s) {
    case can::LinkState::kUp:
      return "up";
    case can::LinkState::kDown:
      return "down (frames are dropped until it is up again)";
    case can::LinkState::kAbsent:
      return "absent (waiting for the interface; re-binding when it appears)";
    case can::LinkState::kClosed:
      return "closed";
  }
  return "?";
}

}  // namespace

struct GatewayDaemon::Parts {
  GatewayConfig config;
  const Logger* log = nullptr;

  std::unique_ptr<loop::EventLoop> loop;
  dbc::Database database;
  std::optional<pipeline::CyclicFrameEncoder> frames;
  std::optional<commands::CommandFrameCodec> commands;
  std::unique_ptr<source::SampleSource> source;
  can::CanSocket socket;
  can::InterfaceMonitor monitor;
  bool monitor_failed = false;  ///< its socket failed: housekeeping polls the link instead
  std::unique_ptr<pipeline::SocketTransmitter> tx;
  security::SteadyClock clock;
  security::SystemRandom random;
  store::PosixFileSystem fs;
  std::unique_ptr<store::CalibrationStore> store;
  store::LoadResult loaded;
  std::optional<security::SecuritySession> security;
  std::unique_ptr<commands::CalibCoreEngine> engine;
  std::unique_ptr<pipeline::ResponseQueue> responses;
  std::unique_ptr<commands::WorkerThread> worker;  // after engine and store: joined before they go
  int wake_fd = -1;
  std::unique_ptr<commands::CommandStateMachine> machine;
  std::unique_ptr<pipeline::FrameTimingRecorder> timing;
  std::unique_ptr<pipeline::Pipeline> pipeline;
  SystemdNotifier notifier;

  // run-time bookkeeping (event-loop thread)
  loop::EntryId sample_timer;
  // Slow work rides on the sample ticks (one timerfd for everything periodic): deadlines on
  // the tick's clock.
  std::int64_t next_poll_ns = 0, next_housekeeping_ns = 0, next_watchdog_ns = 0;
  std::int64_t watchdog_interval_ns = 0;
  std::uint64_t own_clock_reads = 0;  ///< calibration of the cycle counter, once a second
  bool cycles_invariant = pipeline::cycle_counter_invariant();
  pipeline::CycleCalibration tick_clock;  ///< the sample tick's time before the timerfd is read
  std::int64_t first_tick_ns = 0, tick_ns = 0;
  std::uint64_t cycle_ticks = 0;  ///< ticks timed by the cycle counter
  bool end_of_stream = false;
  std::int64_t stop_ns = 0;  ///< CLOCK_MONOTONIC when the loop returned (signal or end)
  can::LinkState logged_link = can::LinkState::kClosed;
  int error_frame_logs = 0;
  std::uint64_t error_frames_suppressed = 0;
  std::uint64_t watchdog_ticks = 0;
  std::int64_t next_status_ns = 0;
  struct Seen {
    std::uint64_t tx_overflow = 0, tx_errors = 0, rx_overflow = 0;
    std::uint64_t source_errors = 0, stale_periods = 0, overruns = 0, late_frames = 0;
    std::uint64_t expired = 0, overflowed = 0, backlog_ticks = 0, rebinds = 0;
  } seen;
  bool was_stale = false;

  ~Parts() {
    if (wake_fd >= 0) ::close(wake_fd);
  }

  /// The sample timer (registered read-after: this runs as soon as the timerfd is readable).
  /// The tick's time is the timer deadline it serves. Once the cycle counter is calibrated
  /// that deadline comes from the grid and the counter — the latest deadline not after now,
  /// and at least one after the previous tick's — so the frames leave without a system call
  /// before them and the loop reads the timerfd afterwards (exact, it re-arms the timer);
  /// until then the timerfd is read first. The wake-up time is taken only for a tick that
  /// records an AngleData frame.
  void on_sample_timer() {
    std::int64_t due = 0, now = 0;
    const loop::TimerStats before = loop->timer_stats(sample_timer);
    if (tick_clock.usable()) {
      now = tick_clock.to_mono_ns(pipeline::read_cycles());
      const std::int64_t previous = before.last_deadline_ns;
      const std::int64_t first = previous != 0 ? previous : first_tick_ns;
      const std::int64_t next = previous != 0 ? previous + tick_ns : first_tick_ns;
      const std::int64_t k = now >= first ? (now - first) / tick_ns : 0;
      due = std::max(next, first + k * tick_ns);
      ++cycle_ticks;
    } else {
      loop->read_timer(sample_timer);
      due = loop->timer_stats(sample_timer).last_deadline_ns;
    }
    const bool measure = timing != nullptr && pipeline->angle_data_due(due);
    if (measure && now == 0) now = timing->now_ns();
    // The process cannot have woken before the deadline that woke it: a counter reading below
    // it is the calibration's error (about half a clock read), not a time.
    tick(pipeline::TickTime{due, measure ? std::max(now, due) : due});
  }

  void tick(const pipeline::TickTime& t) {
    if (config.debug_tick_delay.count() > 0) {
      // Test-only (debug.tick_delay_us): the gateway made slow on its own path, between the
      // wake-up and the send, so that the tests can show their timing checks catch it.
      const auto d = std::chrono::nanoseconds(config.debug_tick_delay).count();
      const timespec ts{static_cast<time_t>(d / 1'000'000'000),
                        static_cast<long>(d % 1'000'000'000)};
      ::nanosleep(&ts, nullptr);
    }
    if (pipeline->tick(t) == pipeline::TickOutcome::kEndOfStream && !end_of_stream) {
      end_of_stream = true;
      log->notice("{}: end of the recording (replay.on_end = \"stop\"): stopping", source->name());
      loop->stop();
    }
    slow_work(t.due_ns);
  }

  /// The command machine's poll, the housekeeping and the systemd watchdog, on the tick's clock
  /// (no timer of their own: no extra wake-up, timerfd read or clock read).
  void slow_work(std::int64_t now) {
    if (now >= next_poll_ns) {
      next_poll_ns = now + std::chrono::nanoseconds(config.command_poll_interval).count();
      machine->poll();
    }
    if (now >= next_housekeeping_ns) {
      next_housekeeping_ns = now + 1'000'000'000;
      housekeeping();
    }
    if (config.status_interval.count() > 0 && now >= next_status_ns) {
      next_status_ns = now + std::chrono::nanoseconds(config.status_interval).count();
      status_line();
    }
    if (watchdog_interval_ns > 0 && now >= next_watchdog_ns) {
      next_watchdog_ns = now + watchdog_interval_ns;
      watchdog();
    }
  }

  /// The clocks, once a second: a calibration point of the cycle counter for the tick and the
  /// timing record (one clock read between two cycle reads), and for the timing record
  /// CLOCK_REALTIME − CLOCK_MONOTONIC from a realtime read bracketed by two monotonic ones, up
  /// to three times until the bracket is under 1 ms (a preemption in between would skew every
  /// record of the next second; the narrowest wins).
  void calibrate_clocks() {
    if (!cycles_invariant) return;
    pipeline::CyclePoint point;
    point.cycles_before = pipeline::read_cycles();
    point.mono_ns = monotonic_ns();
    point.cycles_after = pipeline::read_cycles();
    ++own_clock_reads;
    tick_clock.add(point);
    if (!timing) return;
    timing->calibrate(point);
    std::int64_t best_width = INT64_MAX, best_offset = 0;
    for (int attempt = 0; attempt < 3 && best_width > 1'000'000; ++attempt) {
      const std::int64_t before = monotonic_ns();
      const std::int64_t real = common::realtime_ns();
      const std::int64_t after = monotonic_ns();
      own_clock_reads += 3;
      if (after - before < best_width) {
        best_width = after - before;
        best_offset = real - (before + (after - before) / 2);
      }
    }
    timing->set_realtime_offset(best_offset);
  }

  void note_link() {
    const can::LinkState s = socket.link_state();
    if (s == logged_link) return;
    logged_link = s;
    if (s == can::LinkState::kUp)
      log->notice("CAN {}: up", config.interface);
    else
      log->warning("CAN {}: {}", config.interface, link_words(s));
  }

  void on_can_readable() {
    protocol::CanFrame frame;
    can::RxMetadata meta;
    for (int i = 0; i < kMaxFramesPerWakeup; ++i) {
      const auto got = socket.receive(frame, meta);
      if (got && *got) {
        if (frame.error) {
          if (const auto e = can::decode_error_frame(frame)) {
            if (error_frame_logs < kErrorFrameLogsPerSecond) {
              ++error_frame_logs;
              log->warning("CAN {}: error frame: {} (bus state {})", config.interface, *e,
                           socket.error_state());
            } else {
              ++error_frames_suppressed;
            }
          }
          continue;
        }
        if (frame.id == commands->command_id() && frame.extended == commands->command_extended())
          commands::dispatch_frame(*commands, *machine, frame);
        continue;
      }
      if (got) break;  // nothing more to read (after a consumed error: read on)
    }
    note_link();
  }

  void on_wake() {
    std::uint64_t v = 0;
    [[maybe_unused]] const ssize_t n = ::read(wake_fd, &v, sizeof v);
    machine->poll();
  }

  void housekeeping() {
    calibrate_clocks();
    // The netlink monitor reports link changes (lost notifications included, as a resync), and
    // the socket applies up/down without asking the kernel. Only without a working monitor is
    // the interface polled here: each poll is an RTM_GETLINK, which waits for the kernel's rtnl
    // lock, and `ip link` holds that lock for tens of milliseconds.
    if ((!monitor.is_open() || monitor_failed) && socket.link_state() != can::LinkState::kUp)
      socket.refresh_link();
    note_link();
    if (error_frames_suppressed > 0) {
      log->warning("CAN {}: {} more error frames in the last second (not logged one by one)",
                   config.interface, error_frames_suppressed);
      error_frames_suppressed = 0;
    }
    error_frame_logs = 0;

    const can::CanCounters& cc = socket.counters();
    if (cc.tx_overflow > seen.tx_overflow)
      log->warning("CAN {}: TX queue full: {} frames dropped (TxOverflow)", config.interface,
                   cc.tx_overflow - seen.tx_overflow);
    if (cc.rx_overflow > seen.rx_overflow)
      log->warning("CAN {}: the kernel dropped {} received frames (receive queue full)",
                   config.interface, cc.rx_overflow - seen.rx_overflow);
    if (cc.tx_errors > seen.tx_errors)
      log->warning("CAN {}: {} frames not sent (send errors)", config.interface,
                   cc.tx_errors - seen.tx_errors);
    if (cc.rebinds > seen.rebinds)
      log->notice("CAN {}: re-bound to the interface", config.interface);
    seen.tx_overflow = cc.tx_overflow;
    seen.rx_overflow = cc.rx_overflow;
    seen.tx_errors = cc.tx_errors;
    seen.rebinds = cc.rebinds;

    const pipeline::PipelineCounters& pc = pipeline->counters();
    if (pc.source_errors > seen.source_errors)
      log->warning("{}: {} read errors ({})", source->name(), pc.source_errors - seen.source_errors,
                   pipeline->last_source_error().message());
    if (pipeline->stale() != was_stale || pc.stale_periods > seen.stale_periods) {
      // A stale period that began and ended within this second is reported too.
      if (pipeline->stale() || (!was_stale && pc.stale_periods > seen.stale_periods))
        log->warning("{}: no samples for {} ms: SensorStale, Status FAULT", source->name(),
                     config.stale_timeout.count());
      if (!pipeline->stale()) log->notice("{}: samples again", source->name());
      was_stale = pipeline->stale();
    }
    if (pc.late_frames > seen.late_frames)
      log->warning("{} cyclic frames were more than one period late",
                   pc.late_frames - seen.late_frames);
    if (pc.backlog_ticks > seen.backlog_ticks)
      log->warning("{} ticks hit source.max_samples_per_tick (the pipeline falls behind)",
                   pc.backlog_ticks - seen.backlog_ticks);
    seen.source_errors = pc.source_errors;
    seen.stale_periods = pc.stale_periods;
    seen.late_frames = pc.late_frames;
    seen.backlog_ticks = pc.backlog_ticks;

    const source::SourceCounters sc = source->counters();
    if (sc.overruns > seen.overruns)
      log->warning("{}: {} samples lost or skipped (the process fell behind)", source->name(),
                   sc.overruns - seen.overruns);
    seen.overruns = sc.overruns;

    const pipeline::ResponseQueueCounters& rq = responses->counters();
    if (rq.expired > seen.expired || rq.overflowed > seen.overflowed)
      log->warning(
          "CalResponse frames dropped: {} not sendable within {} ms, {} for a full "
          "queue",
          rq.expired - seen.expired, config.response_max_age.count(),
          rq.overflowed - seen.overflowed);
    seen.expired = rq.expired;
    seen.overflowed = rq.overflowed;
  }

  /// The periodic status line (log.status_interval_ms), on the tick's clock.
  void status_line() {
    const pipeline::PipelineCounters& pc = pipeline->counters();
    const calib::AngleOutput& o = pipeline->last_output();
    log->info(
        "status {} angle {:.2f} deg turns {} velocity {:.1f} deg/s, cal {} security {}, "
        "{} samples, {} frames, work {} system calls in {} ticks",
        to_string(pipeline->last_status()), o.angle_deg, o.turns, o.velocity_dps,
        to_string(machine->state()), to_string(machine->security_state()), pc.samples,
        pc.angle_frames + pc.diagnostics_frames, counted_syscalls(), pc.ticks);
  }

  /// The hot path's system calls so far, by the gateway's own counters.
  std::uint64_t counted_syscalls() const {
    const loop::LoopCounters lc = loop->counters();
    const can::CanCounters& cc = socket.counters();
    return lc.epoll_waits + lc.fd_reads + lc.clock_reads + own_clock_reads +
           (timing ? timing->clock_reads() : 0) + cc.tx_calls + cc.rx_calls + log->writes();
  }

  /// One line at exit: the system calls the gateway made on its hot path, counted by its own
  /// counters (gateway/DESIGN.md, "Work per tick"); strace -c -f counts the same calls.
  void log_work() const {
    const loop::LoopCounters lc = loop->counters();
    const can::CanCounters& cc = socket.counters();
    const pipeline::PipelineCounters& pc = pipeline->counters();
    const std::uint64_t clocks =
        lc.clock_reads + own_clock_reads + (timing ? timing->clock_reads() : 0);
    const std::uint64_t total = counted_syscalls();
    const auto per = [](std::uint64_t n, std::uint64_t d) {
      return d == 0 ? 0.0 : static_cast<double>(n) / static_cast<double>(d);
    };
    log->info(
        "work: {} ticks, {} AngleData and {} Diagnostics frames, {} wake-ups; {} system calls "
        "({:.3f} per tick, {:.3f} per AngleData frame): epoll_wait {}, read {}, clock_gettime "
        "{}, send/sendmmsg {} (sendmmsg {}), recvmsg {}, write {} (log lines); late frames {}, "
        "skipped deadlines {}, missed ticks {}; {} ticks timed by the cycle counter",
        pc.ticks, pc.angle_frames, pc.diagnostics_frames, lc.wakeups, total, per(total, pc.ticks),
        per(total, pc.angle_frames), lc.epoll_waits, lc.fd_reads, clocks, cc.tx_calls,
        cc.tx_batches, cc.rx_calls, log->writes(), pc.late_frames, pc.skipped_deadlines,
        lc.missed_ticks, cycle_ticks);
  }

  void watchdog() {
    // Only while the sampling path is alive: a stuck tick makes systemd restart us.
    const std::uint64_t ticks = pipeline->counters().ticks;
    if (ticks != watchdog_ticks) notifier.notify("WATCHDOG=1");
    watchdog_ticks = ticks;
  }
};

GatewayDaemon::GatewayDaemon(std::unique_ptr<Parts> parts) : p_(std::move(parts)) {}
GatewayDaemon::~GatewayDaemon() = default;

std::int64_t GatewayDaemon::stop_started_ns() const {
  return p_->stop_ns;
}

bool GatewayDaemon::job_running() const {
  const commands::MachineSnapshot s = p_->machine->snapshot();
  return s.fit_running || s.save_running;
}

std::expected<std::unique_ptr<GatewayDaemon>, std::string> GatewayDaemon::create(
    const GatewayConfig& config, const Logger& log) {
  auto p = std::make_unique<Parts>();
  p->config = config;
  p->log = &log;
  const GatewayConfig& c = p->config;

  // ---- event loop first: SIGTERM/SIGINT blocked before any thread exists
  auto created = loop::EventLoop::create();
  if (!created) return std::unexpected(fmt::format("event loop: {}", created.error().message()));
  p->loop = std::move(*created);
  if (auto e = p->loop->stop_on_signals())
    return std::unexpected(fmt::format("signal handling: {}", e.message()));

  // ---- the DBC: frames bound by name
  {
    dbc::ParseResult parsed =
        dbc::parse_file(c.dbc_path, c.dbc_strict ? dbc::Mode::kStrict : dbc::Mode::kTolerant);
    if (!parsed.ok()) {
      std::string msg;
      std::size_t shown = 0;
      for (const dbc::Diagnostic& d : parsed.diagnostics) {
        if (d.severity != dbc::Severity::kError) continue;
        if (shown++ == 5) {
          msg += "\n  …";
          break;
        }
        msg += (msg.empty() ? "" : "\n  ") + dbc::format(d);
      }
      return std::unexpected(msg);
    }
    for (const dbc::Diagnostic& d : parsed.diagnostics)
      if (d.severity == dbc::Severity::kWarning) log.warning("{}", dbc::format(d));
    p->database = std::move(*parsed.database);
  }
  pipeline::CyclicFrameOptions fo;
  fo.angle_data_cycle = c.angle_data_cycle;
  fo.diagnostics_cycle = c.diagnostics_cycle;
  fo.fd = c.can_fd;
  fo.brs = c.can_fd_brs;
  fo.source_name = c.dbc_path;
  auto frames = pipeline::CyclicFrameEncoder::create(p->database, fo);
  if (!frames) return std::unexpected(frames.error());
  p->frames.emplace(std::move(*frames));
  auto commands = commands::CommandFrameCodec::create(p->database);
  if (!commands) return std::unexpected(fmt::format("{}: {}", c.dbc_path, commands.error()));
  p->commands.emplace(std::move(*commands));

  // ---- the sample source
  switch (c.source) {
    case SourceKind::kSim: {
      auto scenario = calib::io::load_scenario(c.sim_scenario);
      if (!scenario) return std::unexpected(fmt::format("sim: {}", scenario.error().to_string()));
      source::sim::SimSourceOptions so;
      so.max_lag = c.sim_max_lag;
      p->source = std::make_unique<source::sim::SimSource>(std::move(*scenario), so);
      break;
    }
    case SourceKind::kReplay:
      p->source = std::make_unique<source::replay::ReplaySource>(c.replay);
      break;
    case SourceKind::kHw:
      p->source = std::make_unique<source::hw::HwSource>(c.hw);
      break;
  }
  if (const auto started = p->source->start(); !started) {
    const source::SourceError& e = started.error();
    return std::unexpected(fmt::format("source {}: {}", p->source->name(),
                                       e.message.empty() ? e.code.message() : e.message));
  }

  // ---- persistence
  p->store = std::make_unique<store::CalibrationStore>(c.store_path, p->fs);
  p->loaded = p->store->load();
  switch (p->loaded.status) {
    case store::LoadStatus::kLoaded:
      log.notice("calibration loaded from {} (generation {}{})", c.store_path,
                 p->loaded.stored.generation,
                 p->loaded.stored.calibration.calibrated ? "" : ", defaults");
      break;
    case store::LoadStatus::kMissing:
      log.notice("no stored calibration at {}: defaults in use (NOT_CALIBRATED)", c.store_path);
      break;
    default:
      log.warning("{}", p->loaded.message);
      log.warning("stored calibration unusable ({}): defaults in use, CalibrationInvalid set",
                  to_string(p->loaded.status));
      break;
  }

  // ---- security
  if (c.security_enabled) {
    auto secret = security::load_secret_file(c.key_file);
    if (!secret) return std::unexpected(secret.error());
    // Compute one key now: libcrypto loads its provider and configuration at the first HMAC
    // (≈ 45 ms inside the UML guest), which must not stall the sample loop at the first SEND_KEY.
    if (!security::try_compute_key(*secret, 0))
      return std::unexpected(fmt::format(
          "{}: libcrypto cannot compute HMAC-SHA256 (OpenSSL configuration?)", c.key_file));
    p->security.emplace(std::move(*secret), p->clock, p->random);
  } else {
    p->security.emplace(security::SecuritySession::disabled(p->clock, p->random));
    log.warning(
        "*** SECURITY DISABLED (bench mode): calibration commands are accepted without "
        "seed/key; AngleData.SecurityDisabled = 1. Never use this in a vehicle. ***");
  }

  // ---- CAN
  const std::array<can::CanFilter, 1> filters = {
      can::CanFilter::exact(p->commands->command_id(), p->commands->command_extended())};
  can::CanSocketOptions so;
  so.filters = filters;
  so.fd_frames = c.can_fd;
  so.send_buffer = c.send_buffer;
  so.allow_absent = true;
  auto socket = can::CanSocket::open(c.interface, so);
  if (!socket) {
    const std::error_code e = socket.error();
    if (e == std::errc::address_family_not_supported)
      return std::unexpected(
          fmt::format("CAN {}: this kernel has no SocketCAN ({}); on such a "
                      "host run the gateway through scripts/vcan-run",
                      c.interface, e.message()));
    return std::unexpected(fmt::format("CAN {}: {}", c.interface, e.message()));
  }
  p->socket = std::move(*socket);
  if (auto monitor = can::InterfaceMonitor::open(); monitor) {
    p->monitor = std::move(*monitor);
  } else {
    log.warning("link monitor (rtnetlink): {}; checking the interface once a second instead",
                monitor.error().message());
  }
  p->tx = std::make_unique<pipeline::SocketTransmitter>(p->socket);

  // ---- commands: engine, responses, worker, state machine
  p->engine = std::make_unique<commands::CalibCoreEngine>(c.engine);
  p->responses =
      std::make_unique<pipeline::ResponseQueue>(*p->commands, *p->tx, p->clock, c.response_max_age);
  p->worker = std::make_unique<commands::WorkerThread>();
  p->wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (p->wake_fd < 0)
    return std::unexpected(
        fmt::format("eventfd: {}", std::error_code(errno, std::system_category()).message()));
  commands::CommandMachineConfig mc;
  mc.progress_interval = c.progress_interval;
  mc.position_timeout = c.stale_timeout;  // SET_ZERO/ADD_POINT agree with SensorStale
  mc.log = [&log](std::string_view line) { log.warning("{}", line); };
  const int wake_fd = p->wake_fd;
  mc.wake = [wake_fd] {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd, &one, sizeof one);
  };
  p->machine = std::make_unique<commands::CommandStateMachine>(*p->engine, *p->store, *p->security,
                                                               *p->worker, *p->responses, p->clock,
                                                               p->loaded, std::move(mc));

  // ---- the pipeline
  if (!c.timing_file.empty())
    p->timing = std::make_unique<pipeline::FrameTimingRecorder>(c.timing_capacity);
  pipeline::PipelineConfig pc;
  pc.processor = c.processor;
  pc.tick_period = c.tick_period;
  pc.stale_timeout = c.stale_timeout;
  pc.security_disabled = !c.security_enabled;
  pc.max_samples_per_tick = c.max_samples_per_tick;
  p->pipeline = std::make_unique<pipeline::Pipeline>(pc, *p->frames, *p->source, *p->tx,
                                                     p->machine.get(), p->machine->in_effect(),
                                                     p->responses.get(), p->timing.get());

  // ---- event-loop registrations
  Parts* parts = p.get();
  const auto fail_reg = [](std::string_view what, std::error_code e) {
    return std::unexpected(fmt::format("event loop: {}: {}", what, e.message()));
  };
  if (const auto r = p->loop->add_fd(p->socket.fd(), EPOLLIN,
                                     [parts](std::uint32_t) { parts->on_can_readable(); });
      !r)
    return fail_reg("CAN socket", r.error());
  if (p->monitor.is_open()) {
    const auto r = p->loop->add_fd(p->monitor.fd(), EPOLLIN, [parts](std::uint32_t) {
      auto on_event = [parts](const can::LinkEvent& e) { parts->socket.on_link_event(e); };
      // A monitor that cannot be read any more hands link checks to housekeeping's poll.
      if (const auto e = parts->monitor.drain(on_event); e) parts->monitor_failed = true;
      parts->note_link();
    });
    if (!r) return fail_reg("link monitor", r.error());
  }
  if (const auto r =
          p->loop->add_fd(p->wake_fd, EPOLLIN, [parts](std::uint32_t) { parts->on_wake(); });
      !r)
    return fail_reg("wake-up eventfd", r.error());
  if (const int fd = p->source->poll_fd(); fd >= 0) {
    const auto r = p->loop->add_fd(fd, EPOLLIN, [parts](std::uint32_t) {
      const std::int64_t now = parts->loop->now_ns();
      parts->tick(pipeline::TickTime{now, now});
    });
    if (!r) return fail_reg("source", r.error());
  }
  // The only timer: the command machine's poll, the housekeeping and the watchdog ride on it.
  const auto sample_timer = p->loop->add_periodic_read_after(
      c.tick_period, [parts](std::uint64_t) { parts->on_sample_timer(); });
  if (!sample_timer) return fail_reg("sample timer", sample_timer.error());
  p->sample_timer = *sample_timer;
  p->tick_ns = std::chrono::nanoseconds(c.tick_period).count();
  p->first_tick_ns = monotonic_ns() + p->tick_ns;  // the grid, re-armed from a known start
  if (auto e = p->loop->arm_periodic(p->sample_timer, p->first_tick_ns, c.tick_period)) {
    return fail_reg("sample timer", e);
  }
  if (c.sd_notify) {
    p->notifier = SystemdNotifier::from_environment();
    if (const auto interval = p->notifier.watchdog_interval())
      p->watchdog_interval_ns = std::chrono::nanoseconds(*interval / 2).count();
  }
  p->calibrate_clocks();

  // ---- real-time settings last: they apply to this (the event-loop) thread only
  if (!apply_realtime(c, log)) return std::unexpected("real-time settings failed");

  return std::unique_ptr<GatewayDaemon>(new GatewayDaemon(std::move(p)));
}

int GatewayDaemon::run() {
  Parts& p = *p_;
  const GatewayConfig& c = p.config;
  p.note_link();
  p.log->notice(
      "running: source {}, CAN {}{}, AngleData 0x{:X} every {} ms, Diagnostics 0x{:X} "
      "every {} ms, commands 0x{:X} → 0x{:X}, security {}",
      p.source->name(), c.interface, c.can_fd ? " (FD)" : "", p.frames->angle_data_id(),
      std::chrono::duration_cast<std::chrono::milliseconds>(p.frames->angle_data_period()).count(),
      p.frames->diagnostics_id(),
      std::chrono::duration_cast<std::chrono::milliseconds>(p.frames->diagnostics_period()).count(),
      p.commands->command_id(), p.commands->response_id(),
      c.security_enabled ? "seed/key" : "DISABLED");
  p.notifier.notify(
      fmt::format("READY=1\nSTATUS=running on {} with source {}", c.interface, p.source->name()));

  const std::error_code ec = p.loop->run();
  p.stop_ns = monotonic_ns();
  p.notifier.notify("STOPPING=1");
  int status = 0;
  if (ec) {
    p.log->error("event loop failed: {}", ec.message());
    status = 1;
  } else if (const int sig = p.loop->last_signal(); sig != 0) {
    p.log->notice("{} received: stopping", sigabbrev_np(sig)
                                               ? fmt::format("SIG{}", sigabbrev_np(sig))
                                               : fmt::format("signal {}", sig));
  }
  if (p.timing) {
    const std::int64_t t0 = monotonic_ns();
    if (const auto written = p.timing->write_csv(c.timing_file); !written)
      p.log->error("timing record: {}", written.error().to_string());
    else
      p.log->info(
          "timing record: {} AngleData frames written to {} in {:.1f} ms (wake-up and send "
          "times from {})",
          p.timing->size(), c.timing_file, static_cast<double>(monotonic_ns() - t0) * 1e-6,
          p.timing->cycle_clock() ? "the cycle counter" : "clock_gettime");
  }
  p.source->stop();
  const pipeline::PipelineCounters& pc = p.pipeline->counters();
  p.log->info("{} samples, {} AngleData and {} Diagnostics frames", pc.samples, pc.angle_frames,
              pc.diagnostics_frames);
  p.log_work();
  return status;
}

}  // namespace agw::gateway::app
