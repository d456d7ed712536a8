// gateway/ctl/src/context.hpp — internal: what every command of the ctl shares (the session, the
// console, the key, messages and exit statuses). Not part of the library's surface.
#pragma once

#include <fmt/format.h>

#include <cstdio>
#include <optional>
#include <string>

#include "gateway/ctl/cal_protocol.hpp"
#include "gateway/ctl/commands.hpp"
#include "gateway/ctl/explain.hpp"
#include "gateway/ctl/options.hpp"
#include "gateway/ctl/session.hpp"
#include "gateway/security/secret.hpp"

namespace agw::gateway::ctl::detail {

struct Context {
  const Options& options;
  Console& console;
  const protocol::dbc::Database& database;
  const CalProtocol& protocol;
  Session& session;
  std::optional<security::Secret> secret;
  bool unlocked = false;           ///< this run unlocked (or found it unlocked)
  std::uint64_t frames_heard = 0;  ///< frames of any watched id
  std::uint64_t answers_heard = 0;
  /// --timing: the answer that started the collection or fit, and its end (END_OF_RESULTS, or
  /// the ABORT that ended it).
  std::optional<SteadyTime> fit_from{};
  std::optional<FitWindow> fit_window{};

  template <typename... A>
  void say(fmt::format_string<A...> f, A&&... a) {
    fmt::print(console.out, f, std::forward<A>(a)...);
    std::fputc('\n', console.out);
    std::fflush(console.out);
  }
  template <typename... A>
  void note(fmt::format_string<A...> f, A&&... a) {
    std::fputs("angle-gateway-ctl: ", console.err);
    fmt::print(console.err, f, std::forward<A>(a)...);
    std::fputc('\n', console.err);
    std::fflush(console.err);
  }
};

/// An angle in [0, 360) at the DBC's 0.01° resolution (359.996 → 0, −90 → 270).
double wrap_angle(double deg);

/// Prints the failure (with a diagnosis for a missing answer) and returns its exit status.
int report_failure(Context& ctx, const Failure& f);
/// Prints a refusal and returns kExitRefused.
int report_refusal(Context& ctx, std::string_view command, const Answer& a,
                   const LockoutKnowledge& lockout = {});
/// Unlocks with the key file (if one was given and not done yet). 0 or an exit status.
int ensure_unlocked(Context& ctx, bool say_outcome);
/// A command that may need the unlock: unlocks first when a key file is given, re-unlocks once
/// when the unlock expired meanwhile (NACK_LOCKED). A NACK is printed and gives kExitRefused.
std::expected<Received, int> guarded(Context& ctx, const Request& r, bool interruptible = true);

int run_calibrate(Context& ctx);
int run_finish(Context& ctx);

}  // namespace agw::gateway::ctl::detail
