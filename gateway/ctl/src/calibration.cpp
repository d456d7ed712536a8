// calibrate / finish: START_CALIBRATION, progress, the fit's CALIBRATION_RESULT frames until
// END_OF_RESULTS, the result table, SAVE. Ctrl-C and every give-up send ABORT first, so the ctl
// never leaves the gateway collecting.
#include <fmt/format.h>

#include <charconv>
#include <cmath>

#include "gateway/ctl/render.hpp"
#include "gateway/ctl/src/context.hpp"

namespace agw::gateway::ctl::detail {
namespace {

using namespace std::chrono_literals;

/// Sends ABORT (not interruptible: the answer is awaited) and says how it went.
int abort_calibration(Context& ctx, std::string_view why, int status) {
  if (ctx.fit_from && !ctx.fit_window)
    ctx.fit_window = FitWindow{*ctx.fit_from, ctx.session.link().now(), fmt::format("{}", why)};
  ctx.note("{}: sending ABORT", why);
  auto a = ctx.session.request({"ABORT", {}}, false);
  if (!a) {
    ctx.note("ABORT got no answer: {} (the gateway may still be collecting)", a.error().message);
    return status == kExitInterrupted ? kExitInterrupted : kExitNoAnswer;
  }
  if (!a->answer.ack) {
    ctx.note("ABORT: {}", explain_refusal("ABORT", a->answer));
  } else {
    ctx.note("ABORT: {} (CalState {})", a->answer.result_name, a->answer.cal_state_name);
  }
  return status;
}

/// "12.5", " 90 " → degrees; nullopt for anything else.
std::optional<double> parse_degrees(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  if (s.empty()) return std::nullopt;
  double v = 0.0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || p != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

class ProgressView {
 public:
  ProgressView(Context& ctx, bool points) : ctx_(ctx), points_(points) {}
  ~ProgressView() { end(); }
  void show(const Progress& p) {
    if (ctx_.options.json) return;
    if (ctx_.console.out_tty) {
      fmt::print(ctx_.console.out, "\r{}", progress_bar(p, points_));
      std::fflush(ctx_.console.out);
      open_ = true;
      return;
    }
    const long pct = std::lround(p.percent);
    if (pct == last_percent_ && p.points == last_points_) return;  // one line per change
    last_percent_ = pct;
    last_points_ = p.points;
    ctx_.say("{}", progress_line(p, points_));
  }
  void end() {
    if (open_) std::fputc('\n', ctx_.console.out);
    open_ = false;
  }

 private:
  Context& ctx_;
  bool points_;
  bool open_ = false;
  long last_percent_ = -1;
  std::uint32_t last_points_ = ~0u;
};

enum class Phase : std::uint8_t { kCollecting, kFitting };

/// Waits for the fit: progress while collecting (ADD_POINT / FINISH from stdin lines for an
/// interactive MULTIPOINT), then the CALIBRATION_RESULT frames until END_OF_RESULTS. An exit
/// status on failure (ABORT sent where the gateway may still collect).
std::expected<FitResult, int> await_fit(Context& ctx, Phase phase, bool multipoint,
                                        bool interactive) {
  Session& s = ctx.session;
  Link& link = s.link();
  ProgressView view(ctx, multipoint);
  FitResult fit;
  const auto collect_end = link.now() + ctx.options.collect_timeout;
  auto fit_end = link.now() + ctx.options.fit_timeout;
  const auto prompt = [&] {
    if (interactive && ctx.console.in_tty) {
      view.end();
      fmt::print(ctx.console.err,
                 "reference angle of this position in deg (empty line or 'finish': fit; "
                 "'abort'): ");
      std::fflush(ctx.console.err);
    }
  };
  prompt();
  bool input_open = interactive;
  for (;;) {
    const auto give_up = phase == Phase::kCollecting ? collect_end : fit_end;
    const auto silent = s.last_heard() + s.timeout();
    auto ev = s.next_unasked(std::min(give_up, silent), input_open);
    if (!ev) {
      view.end();
      const int st = report_failure(ctx, ev.error());
      return std::unexpected(
          ev.error().kind == Failure::Kind::kLink ? st : abort_calibration(ctx, "giving up", st));
    }
    switch (ev->kind) {
      case SessionEvent::Kind::kUnasked: {
        const Answer& a = ev->unasked.answer;
        if (a.kind == Answer::Kind::kProgress && a.progress) {
          if (phase == Phase::kCollecting) view.show(*a.progress);
          if (a.cal_state_name == "FITTING" && phase == Phase::kCollecting) {
            phase = Phase::kFitting;
            fit_end = link.now() + ctx.options.fit_timeout;
          }
        } else if (a.kind == Answer::Kind::kResult) {
          view.end();
          phase = Phase::kFitting;
          // A failed fit sends one frame (its METHOD) with the NACK_FIT_* reason.
          if (a.figure) fit.figures.push_back(*a.figure);
          if (!a.ack) fit.outcome = a.result_name;
        } else if (a.kind == Answer::Kind::kEndOfResults) {
          if (ctx.fit_from) ctx.fit_window = FitWindow{*ctx.fit_from, ev->unasked.received};
          view.end();
          fit.outcome = a.result_name.empty() ? fmt::format("Result {}", a.result)
                                              : std::string(a.result_name);
          fit.ack = a.ack;
          fit.announced = a.result_count.value_or(0);
          return fit;
        }
        break;
      }
      case SessionEvent::Kind::kTimeout: {
        const auto now = link.now();
        if (now >= silent) {
          view.end();
          ctx.note("the gateway went silent on {} for {} ms", ctx.options.interface,
                   s.timeout().count());
          return std::unexpected(
              abort_calibration(ctx, "no frame from the gateway", kExitNoAnswer));
        }
        if (now >= give_up) {
          view.end();
          ctx.note("{} did not end within {:.0f} s",
                   phase == Phase::kCollecting ? "the collection" : "the fit",
                   std::chrono::duration<double>(phase == Phase::kCollecting
                                                     ? ctx.options.collect_timeout
                                                     : ctx.options.fit_timeout)
                       .count());
          return std::unexpected(abort_calibration(ctx, "time-out", kExitNoAnswer));
        }
        break;
      }
      case SessionEvent::Kind::kInterrupt:
        view.end();
        s.take_interrupt();
        return std::unexpected(abort_calibration(ctx, "interrupted", kExitInterrupted));
      case SessionEvent::Kind::kInputEnd:
        input_open = false;
        [[fallthrough]];
      case SessionEvent::Kind::kInputLine: {
        if (phase != Phase::kCollecting) break;
        const std::string line = ev->kind == SessionEvent::Kind::kInputLine ? ev->line : "";
        if (line == "abort" || line == "q")
          return std::unexpected(abort_calibration(ctx, "aborted by the user", kExitRefused));
        if (line.empty() || line == "finish") {
          auto r = guarded(ctx, {"FINISH", {}});
          if (!r) return std::unexpected(abort_calibration(ctx, "FINISH failed", r.error()));
          phase = Phase::kFitting;
          fit_end = link.now() + ctx.options.fit_timeout;
          input_open = false;
          break;
        }
        const auto deg = parse_degrees(line);
        if (!deg) {
          ctx.note("\"{}\": expected an angle in deg, 'finish' or 'abort'", line);
        } else {
          const double ref = wrap_angle(*deg);
          auto r = guarded(ctx, {"ADD_POINT", {{"ReferenceAngle", ref}}});
          if (r)
            ctx.say("ADD_POINT {:.2f} deg: {}", ref, r->answer.result_name);
          else if (r.error() != kExitRefused)  // a refused point (spacing) is not fatal
            return std::unexpected(r.error() == kExitInterrupted
                                       ? abort_calibration(ctx, "interrupted", kExitInterrupted)
                                       : r.error());
        }
        prompt();
        break;
      }
    }
  }
}

/// Prints the fit, decides about SAVE, saves. The exit status.
int conclude(Context& ctx, const FitResult& fit) {
  if (ctx.options.json)
    ctx.say("{}", result_json(ctx.protocol, fit));
  else
    fmt::print(ctx.console.out, "fit: {}\n{}", fit.outcome, result_table(ctx.protocol, fit));
  std::fflush(ctx.console.out);
  if (!fit.ack) {
    ctx.note("{}", explain_result(fit.outcome));
    return kExitRefused;
  }
  const auto verdict = fit.verdict();
  if (verdict && verdict->level == Verdict::Level::kRefused) {
    ctx.note("the fit's quality verdict is REFUSED: not saved");
    return kExitRefused;
  }
  bool save = false;
  if (ctx.options.save) {
    save = *ctx.options.save;
    if (save && verdict && verdict->level == Verdict::Level::kWarning &&
        !ctx.options.accept_warning) {
      ctx.note("the fit's quality verdict is WARNING: not saved (--accept-warning saves it)");
      return kExitRefused;
    }
  } else if (ctx.console.in_tty) {
    fmt::print(ctx.console.err, "save this calibration in the gateway's store? [y/N] ");
    std::fflush(ctx.console.err);
    auto ev = ctx.session.next_unasked(ctx.session.link().now() + 10min, true);
    if (!ev) return report_failure(ctx, ev.error());
    while (ev->kind == SessionEvent::Kind::kUnasked) {
      ev = ctx.session.next_unasked(ctx.session.link().now() + 10min, true);
      if (!ev) return report_failure(ctx, ev.error());
    }
    if (ev->kind == SessionEvent::Kind::kInterrupt) return kExitInterrupted;
    save = ev->kind == SessionEvent::Kind::kInputLine && (ev->line == "y" || ev->line == "yes");
  }
  if (!save) {
    ctx.note(
        "not saved: the calibration is in effect until the gateway restarts "
        "(angle-gateway-ctl save stores it)");
    return kExitOk;
  }
  auto r = guarded(ctx, {"SAVE", {}}, false);
  if (!r) return r.error();
  if (ctx.options.json)
    ctx.say(R"({{"event":"save","result":"{}","CalState":"{}"}})", r->answer.result_name,
            r->answer.cal_state_name);
  else
    ctx.say("SAVE: {} (CalState {})", r->answer.result_name, r->answer.cal_state_name);
  return kExitOk;
}

/// --timing: where the run's time went (stderr; --json: also a JSON line on stdout).
void print_timing(Context& ctx) {
  if (!ctx.options.timing) return;
  Link& link = ctx.session.link();
  const SteadyTime end = link.now();
  const auto offset = link.wall_now().time_since_epoch() -
                      std::chrono::duration_cast<std::chrono::nanoseconds>(end.time_since_epoch());
  const SessionTiming t =
      session_timing(ctx.console.started, ctx.session.timings(), ctx.fit_window, end);
  std::fputs(timing_text(t).c_str(), ctx.console.err);
  std::fflush(ctx.console.err);
  if (ctx.options.json) ctx.say("{}", timing_json(t, offset));
}

/// The rest of a calibration from `phase` on: await_fit(), then conclude() with its result; the
/// timing split is printed either way.
int fit_and_conclude(Context& ctx, Phase phase, bool multipoint, bool interactive) {
  auto fit = await_fit(ctx, phase, multipoint, interactive);
  const int st = fit ? conclude(ctx, *fit) : fit.error();
  print_timing(ctx);
  return st;
}

}  // namespace

int run_calibrate(Context& ctx) {
  const Options& o = ctx.options;
  const bool multipoint = o.method == "MULTIPOINT";
  Request start{"START_CALIBRATION", {{"Method", o.method}}};
  // Every signal of the START_CALIBRATION branch is sent: Revolutions 0 for MULTIPOINT (ignored
  // there), HarmonicOrders 0 = the gateway's default orders.
  start.arguments.push_back({"Revolutions", static_cast<double>(o.revolutions.value_or(0))});
  start.arguments.push_back({"HarmonicOrders", static_cast<double>(o.orders)});
  if (const int st = ensure_unlocked(ctx, !o.json); st != kExitOk) return st;
  // Not interruptible: once sent, the gateway may be collecting; a Ctrl-C meanwhile is handled
  // (ABORT) after the answer.
  auto started = guarded(ctx, start, false);
  if (!started) {
    if (ctx.session.take_interrupt())
      return abort_calibration(ctx, "interrupted", kExitInterrupted);
    return started.error();
  }
  if (!o.json)
    ctx.say("START_CALIBRATION {}{}: {} (CalState {})", o.method,
            o.revolutions ? fmt::format(", {} rev", *o.revolutions) : std::string(),
            started->answer.result_name, started->answer.cal_state_name);
  ctx.fit_from = started->received;
  if (ctx.session.take_interrupt()) return abort_calibration(ctx, "interrupted", kExitInterrupted);
  if (o.detach) {
    ctx.say(
        "collecting: add points with `angle-gateway-ctl add-point DEG`, end with "
        "`angle-gateway-ctl finish`");
    return kExitOk;
  }
  return fit_and_conclude(ctx, Phase::kCollecting, multipoint, multipoint);
}

int run_finish(Context& ctx) {
  auto r = guarded(ctx, {"FINISH", {}});
  if (!r) return r.error();
  ctx.fit_from = r->received;
  if (!ctx.options.json)
    ctx.say("FINISH: {} (CalState {})", r->answer.result_name, r->answer.cal_state_name);
  return fit_and_conclude(ctx, Phase::kFitting, false, false);
}

}  // namespace agw::gateway::ctl::detail
