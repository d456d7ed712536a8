// The commands of angle-gateway-ctl except calibrate/finish (calibration.cpp).
#include "gateway/ctl/commands.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <thread>

#include "gateway/ctl/render.hpp"
#include "gateway/ctl/socket_link.hpp"
#include "gateway/ctl/src/context.hpp"
#include "gateway/ctl/status_model.hpp"
#include "gateway/security/security_session.hpp"
#include "protocol/dbc/parser.hpp"

namespace agw::gateway::ctl {
namespace detail {

namespace {

using namespace std::chrono_literals;

std::string_view request_name(CommandKind k) {
  switch (k) {
    case CommandKind::kSave:
      return "SAVE";
    case CommandKind::kLoad:
      return "LOAD";
    case CommandKind::kResetDefaults:
      return "RESET_DEFAULTS";
    case CommandKind::kSetZero:
      return "SET_ZERO";
    case CommandKind::kSetDirection:
      return "SET_DIRECTION";
    case CommandKind::kAbort:
      return "ABORT";
    case CommandKind::kAddPoint:
      return "ADD_POINT";
    default:
      return "";
  }
}

std::string state_text(const Answer& a) {
  return fmt::format("CalState {}, SecurityState {}", a.cal_state_name, a.security_state_name);
}

/// The DBC's contract revision, from VERSION "angle_gateway <n>".
std::optional<std::uint32_t> dbc_revision(const protocol::dbc::Database& db) {
  const std::string_view v = db.version;
  const std::size_t space = v.rfind(' ');
  if (space == std::string_view::npos) return std::nullopt;
  std::uint32_t n = 0;
  const auto digits = v.substr(space + 1);
  const auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
  if (ec != std::errc{} || p != digits.data() + digits.size()) return std::nullopt;
  return n;
}

int run_simple(Context& ctx) {
  const CommandKind k = ctx.options.command;
  Request r{std::string(request_name(k)), {}};
  if (k == CommandKind::kSetZero)
    r.arguments.push_back({"ZeroAngle", wrap_angle(ctx.options.angle_deg)});
  if (k == CommandKind::kAddPoint)
    r.arguments.push_back({"ReferenceAngle", wrap_angle(ctx.options.angle_deg)});
  if (k == CommandKind::kSetDirection) r.arguments.push_back({"Direction", ctx.options.direction});
  // ABORT needs no unlock; SAVE cannot be undone once sent, so Ctrl-C does not cut its wait.
  const bool interruptible = k != CommandKind::kSave && k != CommandKind::kAbort;
  std::expected<Received, int> got;
  if (k == CommandKind::kAbort) {
    auto a = ctx.session.request(r, false);
    if (!a) return report_failure(ctx, a.error());
    if (!a->answer.ack) return report_refusal(ctx, r.command, a->answer);
    got = *a;
  } else {
    got = guarded(ctx, r, interruptible);
    if (!got) return got.error();
  }
  std::string what = r.command;
  if (k == CommandKind::kSetZero || k == CommandKind::kAddPoint)
    what += fmt::format(" {:.2f} deg", std::get<double>(r.arguments[0].value));
  if (k == CommandKind::kSetDirection) what += " " + ctx.options.direction;
  ctx.say("{}: {} ({})", what, got->answer.result_name, state_text(got->answer));
  return kExitOk;
}

int run_unlock(Context& ctx) {
  const auto started = ctx.session.link().now();
  const auto give_up = started + security::kLockoutDuration + 2s;
  for (;;) {
    auto outcome = unlock(ctx.session, *ctx.secret);
    if (!outcome) return report_failure(ctx, outcome.error());
    const Answer& a = outcome->answer.answer;
    if (a.ack) {
      ctx.unlocked = true;
      ctx.say("{} ({})", outcome->already ? "already unlocked" : "unlocked", state_text(a));
      return kExitOk;
    }
    const bool locked_out = a.result_name == "NACK_LOCKED_OUT";
    const std::string_view sent = a.command_name.empty() ? "REQUEST_SEED" : a.command_name;
    if (!(ctx.options.wait && locked_out)) return report_refusal(ctx, sent, a);
    // Waiting out a lock-out: it began at most kLockoutDuration before the first refusal.
    const auto now = ctx.session.link().now();
    if (now >= give_up) return report_refusal(ctx, sent, a);
    const auto left =
        std::chrono::ceil<std::chrono::seconds>(started + security::kLockoutDuration - now);
    ctx.note("{}: waiting (at most {} s left)", a.result_name, std::max<long>(left.count(), 0));
    auto ev = ctx.session.next_unasked(now + 1s);
    if (!ev) return report_failure(ctx, ev.error());
    if (ev->kind == SessionEvent::Kind::kInterrupt) {
      ctx.note("interrupted while waiting out the lock-out");
      return kExitInterrupted;
    }
  }
}

int run_params(Context& ctx) {
  std::vector<ParameterRow> rows;
  std::string cal_state, security_state;
  std::optional<std::uint32_t> gateway_revision;
  for (const NamedCode& p : ctx.protocol.parameters()) {
    auto r =
        ctx.session.request({"READ_PARAMETER", {{"ParameterIndex", static_cast<double>(p.value)}}});
    if (!r) return report_failure(ctx, r.error());
    ParameterRow row{static_cast<std::uint8_t>(p.value), std::string(p.name), std::nullopt, {}};
    cal_state = r->answer.cal_state_name;
    security_state = r->answer.security_state_name;
    if (r->answer.ack && r->answer.parameter) {
      row.reading = r->answer.parameter;
      if (p.name == "DBC_REVISION")
        if (const auto* v = std::get_if<std::uint32_t>(&r->answer.parameter->value))
          gateway_revision = *v;
    } else {
      row.error = explain_refusal("READ_PARAMETER", r->answer);
    }
    rows.push_back(std::move(row));
  }
  if (ctx.options.json) {
    ctx.say("{}", parameters_json(rows, cal_state, security_state));
  } else {
    ctx.say("parameters of the gateway on {} (CalState {}, SecurityState {}):",
            ctx.options.interface, cal_state, security_state);
    std::fputs(parameters_table(rows).c_str(), ctx.console.out);
  }
  const auto ours = dbc_revision(ctx.database);
  if (gateway_revision && ours && *gateway_revision != *ours)
    ctx.note("warning: the gateway implements contract revision {}, the DBC ({}) is revision {}",
             *gateway_revision, ctx.database.version, *ours);
  return kExitOk;
}

int run_status(Context& ctx, const std::string& dbc_note) {
  auto model = StatusModel::create(ctx.database, ctx.options.cycles);
  if (!model) {
    ctx.note("{}", model.error());
    return kExitUsage;
  }
  Link& link = ctx.session.link();
  ctx.session.set_frame_observer([&](const protocol::CanFrame& f, WallTime t) {
    ++ctx.frames_heard;
    if (model->on_frame(f, t)) return;
    if (ctx.protocol.is_response(f))
      if (const auto a = ctx.protocol.decode(f)) model->on_answer(*a, t);
  });
  const std::string header =
      fmt::format("angle-gateway on {} (DBC {}{})", ctx.options.interface, ctx.database.version,
                  dbc_note.empty() ? "" : ", " + dbc_note);
  std::optional<std::uint32_t> gateway_revision;
  if (!ctx.options.passive) {
    // One READ_PARAMETER tells CalState and SecurityState (and the contract revision). Not
    // repeated: an ACKed command extends an unlocked session, a watcher must not keep it open.
    std::optional<std::uint64_t> index;
    for (const NamedCode& p : ctx.protocol.parameters())
      if (p.name == "DBC_REVISION" || !index) index = p.value;
    if (index) {
      auto r = ctx.session.request(
          {"READ_PARAMETER", {{"ParameterIndex", static_cast<double>(*index)}}});
      if (r) {
        if (r->answer.parameter)
          if (const auto* v = std::get_if<std::uint32_t>(&r->answer.parameter->value))
            gateway_revision = *v;
      } else if (r.error().kind == Failure::Kind::kInterrupted) {
        return kExitInterrupted;
      } else if (r.error().kind != Failure::Kind::kNoAnswer || !ctx.options.watch) {
        return report_failure(ctx, r.error());
      } else {
        ctx.note("{} (CalState/SecurityState unknown until a CalResponse is seen)",
                 r.error().message);
      }
    }
  }
  const auto ours = dbc_revision(ctx.database);
  if (gateway_revision && ours && *gateway_revision != *ours)
    ctx.note("warning: the gateway implements contract revision {}, the DBC ({}) is revision {}",
             *gateway_revision, ctx.database.version, *ours);

  if (!ctx.options.watch) {
    // One reading: the first frame of every watched message.
    std::chrono::nanoseconds longest{0};
    for (const auto& m : model->snapshot(link.wall_now()).messages)
      longest = std::max(longest, m.period);
    const auto deadline =
        link.now() + std::max<std::chrono::nanoseconds>(ctx.options.timeout, 3 * longest);
    while (!model->complete()) {
      auto ev = ctx.session.next_unasked(deadline);
      if (!ev) return report_failure(ctx, ev.error());
      if (ev->kind == SessionEvent::Kind::kInterrupt) return kExitInterrupted;
      if (ev->kind == SessionEvent::Kind::kTimeout) break;
    }
    const StatusSnapshot s = model->snapshot(link.wall_now(), link.kernel_drops());
    if (ctx.options.json)
      ctx.say("{}", status_json(s));
    else if (ctx.console.out_tty)
      std::fputs(status_screen(s, header).c_str(), ctx.console.out);
    else
      ctx.say("{}", status_line(s));
    if (!model->complete()) {
      std::string missing;
      for (const auto& m : s.messages)
        if (m.frames == 0) missing += (missing.empty() ? "" : ", ") + m.name;
      ctx.note("no {} within {:.1f} s on {}: is angle-gateway running there?", missing,
               std::chrono::duration<double>(deadline - ctx.console.started).count(),
               ctx.options.interface);
      return kExitNoAnswer;
    }
    return kExitOk;
  }

  // --watch: a reading every interval until Ctrl-C or --duration.
  const bool redraw = ctx.console.out_tty && !ctx.options.json;
  const auto start = link.now();
  const auto end =
      ctx.options.duration ? std::optional(start + *ctx.options.duration) : std::nullopt;
  auto next = start + ctx.options.interval;
  int drawn_lines = 0;
  if (redraw) std::fputs("\x1b[?25l", ctx.console.out);  // hide the cursor while redrawing
  const auto render = [&] {
    model->tick(link.wall_now());
    const StatusSnapshot s = model->snapshot(link.wall_now(), link.kernel_drops());
    if (ctx.options.json) {
      ctx.say("{}", status_json(s));
    } else if (redraw) {
      const std::string screen = status_screen(s, header);
      if (drawn_lines > 0) fmt::print(ctx.console.out, "\x1b[{}A\x1b[J", drawn_lines);
      std::fputs(screen.c_str(), ctx.console.out);
      std::fflush(ctx.console.out);
      drawn_lines = static_cast<int>(std::count(screen.begin(), screen.end(), '\n'));
    } else {
      ctx.say("{}", status_line(s));
    }
  };
  int status = kExitOk;
  for (;;) {
    const auto deadline = end ? std::min(next, *end) : next;
    auto ev = ctx.session.next_unasked(deadline);
    if (!ev) {
      status = report_failure(ctx, ev.error());
      break;
    }
    if (ev->kind == SessionEvent::Kind::kInterrupt) break;
    if (ev->kind != SessionEvent::Kind::kTimeout) continue;
    const auto now = link.now();
    if (end && now >= *end) break;
    if (now >= next) {
      render();
      next += ctx.options.interval;
      if (next < now) next = now + ctx.options.interval;  // fell behind: no burst of readings
    }
  }
  render();  // the final reading: the counts up to the end
  if (redraw) std::fputs("\x1b[?25h", ctx.console.out);
  std::fflush(ctx.console.out);
  return status;
}

}  // namespace

double wrap_angle(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0) w += 360.0;
  w = std::round(w * 100.0) / 100.0;
  return w >= 360.0 ? 0.0 : w;
}

int report_failure(Context& ctx, const Failure& f) {
  switch (f.kind) {
    case Failure::Kind::kNoAnswer: {
      std::string why;
      if (ctx.frames_heard == 0)
        why = fmt::format("nothing received on {} at all: is angle-gateway running there?",
                          ctx.options.interface);
      else
        why = fmt::format(
            "frames arrive on {}, but no CalResponse answered (a gateway with "
            "another DBC, or busy?)",
            ctx.options.interface);
      ctx.note("{}; {}", f.message, why);
      return kExitNoAnswer;
    }
    case Failure::Kind::kLink:
      ctx.note("{}", f.message);
      return kExitInterface;
    case Failure::Kind::kInterrupted:
      ctx.note("{}", f.message);
      return kExitInterrupted;
    case Failure::Kind::kUsage:
      ctx.note("{}", f.message);
      return kExitUsage;
  }
  return kExitUsage;
}

int report_refusal(Context& ctx, std::string_view command, const Answer& a,
                   const LockoutKnowledge& lockout) {
  ctx.note("{}: {}", command, explain_refusal(command, a, lockout));
  return kExitRefused;
}

int ensure_unlocked(Context& ctx, bool say_outcome) {
  if (!ctx.secret || ctx.unlocked) return kExitOk;
  auto outcome = unlock(ctx.session, *ctx.secret);
  if (!outcome) return report_failure(ctx, outcome.error());
  const Answer& a = outcome->answer.answer;
  if (!a.ack)
    return report_refusal(ctx, a.command_name.empty() ? "REQUEST_SEED" : a.command_name, a);
  ctx.unlocked = true;
  if (say_outcome)
    ctx.say("{} ({})", outcome->already ? "already unlocked" : "unlocked", state_text(a));
  return kExitOk;
}

std::expected<Received, int> guarded(Context& ctx, const Request& r, bool interruptible) {
  if (const int s = ensure_unlocked(ctx, false); s != kExitOk) return std::unexpected(s);
  for (int attempt = 0;; ++attempt) {
    auto got = ctx.session.request(r, interruptible);
    if (!got) return std::unexpected(report_failure(ctx, got.error()));
    if (got->answer.ack) return *got;
    // The unlock lapses 60 s after the last ACKed command (e.g. during a long collection).
    if (got->answer.result_name == "NACK_LOCKED" && ctx.secret && attempt == 0) {
      ctx.unlocked = false;
      if (const int s = ensure_unlocked(ctx, false); s != kExitOk) return std::unexpected(s);
      continue;
    }
    return std::unexpected(report_refusal(ctx, r.command, got->answer));
  }
}

}  // namespace detail

int run_on(const Options& options, Console& console, const protocol::dbc::Database& database,
           Link& link, const std::string& dbc_note) {
  auto protocol = CalProtocol::create(database);
  if (!protocol) {
    fmt::print(console.err, "angle-gateway-ctl: the DBC is not the gateway's contract: {}\n",
               protocol.error());
    return kExitUsage;
  }
  Session session(link, *protocol, options.timeout);
  detail::Context ctx{options, console, database, *protocol, session, std::nullopt};
  if (!options.key_file.empty()) {
    auto secret = security::load_secret_file(options.key_file);
    if (!secret) {
      ctx.note("{}", secret.error());
      return kExitUsage;
    }
    ctx.secret = std::move(*secret);
    // libcrypto loads its configuration and providers at the first HMAC (65-330 ms in a loaded
    // UML guest, far longer than an answer's round trip): done here, in the start-up, so that
    // no wait for the gateway and no step between an answer and the next request carries it.
    (void)security::compute_key(*ctx.secret, 0);
  }
  session.set_frame_observer([&](const protocol::CanFrame&, WallTime) { ++ctx.frames_heard; });
  switch (options.command) {
    case CommandKind::kStatus:
      return detail::run_status(ctx, dbc_note);
    case CommandKind::kUnlock:
      return detail::run_unlock(ctx);
    case CommandKind::kCalibrate:
      return detail::run_calibrate(ctx);
    case CommandKind::kFinish:
      return detail::run_finish(ctx);
    case CommandKind::kParams:
      return detail::run_params(ctx);
    case CommandKind::kSave:
    case CommandKind::kLoad:
    case CommandKind::kResetDefaults:
    case CommandKind::kSetZero:
    case CommandKind::kSetDirection:
    case CommandKind::kAbort:
    case CommandKind::kAddPoint:
      return detail::run_simple(ctx);
  }
  return kExitUsage;
}

int run(const Options& options, Console& console) {
  const DbcChoice choice = options.dbc.empty() ? default_dbc() : DbcChoice{options.dbc, "--dbc"};
  protocol::dbc::ParseResult parsed =
      protocol::dbc::parse_file(choice.path, protocol::dbc::Mode::kStrict);
  for (const auto& d : parsed.diagnostics)
    if (d.severity == protocol::dbc::Severity::kError)
      fmt::print(console.err, "{}\n", protocol::dbc::format(d));
  if (!parsed.ok()) {
    if (options.dbc.empty())
      fmt::print(console.err,
                 "angle-gateway-ctl: no usable DBC at {} ({}); give one with --dbc FILE\n",
                 choice.path, choice.why);
    return kExitUsage;
  }

  SocketLinkOptions lo;
  // CalResponse and the cyclic messages only: the ctl never sees its own CalCommand frames.
  if (const auto* r = parsed.database->find_message("CalResponse"))
    lo.filters.push_back(can::CanFilter::exact(r->id, r->extended));
  if (auto model = StatusModel::create(*parsed.database, options.cycles))
    for (const auto& [id, extended] : model->ids())
      lo.filters.push_back(can::CanFilter::exact(id, extended));
  if (options.command == CommandKind::kStatus && options.watch) {
    lo.coalesce = std::chrono::milliseconds(5);
    // ~16 s of 1 kHz frames: a reader that is not scheduled for a while (a loaded machine)
    // finds them queued instead of dropped (capped by net.core.rmem_max unless privileged).
    lo.receive_buffer = 8 << 20;
  }
  auto link = SocketLink::open(options.interface, lo);
  if (!link) {
    fmt::print(console.err, "angle-gateway-ctl: {}\n", link.error().message);
    return kExitInterface;
  }
  return run_on(options, console, *parsed.database, **link,
                fmt::format("{}: {}", choice.path, choice.why));
}

}  // namespace agw::gateway::ctl
