// Session: requests and their answers, unasked frames, liveness, unlock.
#include "gateway/ctl/session.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace agw::gateway::ctl {

Failure Session::link_failure(const LinkFailure& f) {
  return Failure{Failure::Kind::kLink, f.kind, f.message};
}

std::expected<Event, Failure> Session::pump(SteadyTime deadline, bool want_input) {
  auto e = link_->next(deadline, want_input);
  if (!e) return std::unexpected(link_failure(e.error()));
  if (e->kind != Event::Kind::kFrame) return *e;
  last_heard_ = e->received;
  if (observer_) observer_(e->frame, e->time);
  if (!protocol_->is_response(e->frame)) return *e;
  auto answer = protocol_->decode(e->frame);
  if (!answer) {
    ++malformed_;
    return *e;
  }
  Received r{*answer, e->time, e->received};
  if (answer->unasked()) {
    unasked_.push_back(r);
  } else if (waiting_code_ && !answer_ &&
             protocol_->matches(*answer, *waiting_code_, waiting_index_)) {
    answer_ = r;
  } else {
    ++foreign_answers_;  // another tester's answer, or a late one
  }
  return *e;
}

std::expected<void, Failure> Session::send(const Request& r) {
  const auto frame = protocol_->encode(r);
  if (!frame)
    return std::unexpected(Failure{Failure::Kind::kUsage, LinkFailure::Kind::kIo, frame.error()});
  if (auto sent = link_->send(*frame); !sent) return std::unexpected(link_failure(sent.error()));
  return {};
}

std::expected<Received, Failure> Session::request(const Request& r, bool interruptible,
                                                  const std::function<void()>& after_send) {
  const auto code = protocol_->code_of(r.command);
  if (!code)
    return std::unexpected(Failure{Failure::Kind::kUsage, LinkFailure::Kind::kIo, code.error()});
  std::optional<std::uint8_t> index;
  for (const Argument& a : r.arguments)
    if (a.signal == "ParameterIndex")
      if (const double* v = std::get_if<double>(&a.value)) index = static_cast<std::uint8_t>(*v);
  waiting_code_ = *code;
  waiting_index_ = index;
  answer_.reset();
  const SteadyTime sent = link_->now();
  if (auto s = send(r); !s) {
    waiting_code_.reset();
    return std::unexpected(s.error());
  }
  if (after_send) after_send();
  const SteadyTime deadline = sent + timeout_;
  for (;;) {
    if (answer_) break;
    auto e = pump(deadline, false);
    if (!e) {
      waiting_code_.reset();
      return std::unexpected(e.error());
    }
    if (answer_) break;
    if (e->kind == Event::Kind::kInterrupt) {
      interrupt_pending_ = true;
      if (interruptible) {
        waiting_code_.reset();
        return std::unexpected(Failure{Failure::Kind::kInterrupted, LinkFailure::Kind::kIo,
                                       fmt::format("interrupted while waiting for the answer to "
                                                   "{}",
                                                   r.command)});
      }
    } else if (e->kind == Event::Kind::kTimeout) {
      waiting_code_.reset();
      return std::unexpected(
          Failure{Failure::Kind::kNoAnswer, LinkFailure::Kind::kIo,
                  fmt::format("no answer to {} within {} ms", r.command, timeout_.count())});
    }
  }
  waiting_code_.reset();
  timings_.push_back({r.command, sent, answer_->received, answer_->time});
  return *std::exchange(answer_, std::nullopt);
}

std::expected<SessionEvent, Failure> Session::next_unasked(SteadyTime deadline, bool want_input) {
  for (;;) {
    SessionEvent out;
    if (!unasked_.empty()) {
      out.kind = SessionEvent::Kind::kUnasked;
      out.unasked = std::move(unasked_.front());
      unasked_.pop_front();
      return out;
    }
    auto e = pump(deadline, want_input);
    if (!e) return std::unexpected(e.error());
    switch (e->kind) {
      case Event::Kind::kFrame:
        continue;
      case Event::Kind::kTimeout:
        out.kind = SessionEvent::Kind::kTimeout;
        return out;
      case Event::Kind::kInterrupt:
        interrupt_pending_ = true;
        out.kind = SessionEvent::Kind::kInterrupt;
        return out;
      case Event::Kind::kInputLine:
        out.kind = SessionEvent::Kind::kInputLine;
        out.line = std::move(e->line);
        return out;
      case Event::Kind::kInputEnd:
        out.kind = SessionEvent::Kind::kInputEnd;
        return out;
    }
  }
}

std::expected<UnlockOutcome, Failure> unlock(Session& session, const security::Secret& secret) {
  auto seed = session.request({"REQUEST_SEED", {}});
  if (!seed) return std::unexpected(seed.error());
  if (!seed->answer.ack) return UnlockOutcome{false, *seed};
  if (seed->answer.seed.value_or(0) == 0) return UnlockOutcome{true, *seed};
  const auto key = security::try_compute_key(secret, *seed->answer.seed);
  if (!key)
    return std::unexpected(Failure{Failure::Kind::kUsage, LinkFailure::Kind::kIo,
                                   "libcrypto cannot compute HMAC-SHA256 (broken OpenSSL "
                                   "installation?)"});
  auto sent = session.request({"SEND_KEY", {{"Key", static_cast<double>(*key)}}});
  if (!sent) return std::unexpected(sent.error());
  return UnlockOutcome{false, *sent};
}

SessionTiming session_timing(SteadyTime started, const std::vector<RequestTiming>& requests,
                             std::optional<FitWindow> fit, SteadyTime ended) {
  struct Wait {
    std::string name;  ///< what it waited for (the request, or END_OF_RESULTS)
    SteadyTime from, to;
    bool fit;
  };
  std::vector<Wait> waits;
  for (const RequestTiming& r : requests)
    waits.push_back({r.command, r.sent, r.answered, false});
  if (fit) waits.push_back({fit->end, fit->from, fit->to, true});
  std::stable_sort(waits.begin(), waits.end(),
                   [](const Wait& a, const Wait& b) { return a.from < b.from; });
  SessionTiming t;
  SteadyTime cursor = started;
  std::string after;  // the last thing received
  const auto ctl_piece = [&](SteadyTime until, std::string_view next) {
    if (until <= cursor) return;
    t.pieces.push_back(
        {after.empty() ? "start-up" : fmt::format("{} → {}", after, next), cursor, until, true});
    t.ctl += until - cursor;
    cursor = until;
  };
  for (const Wait& w : waits) {
    if (w.to <= cursor) continue;  // inside an earlier wait (ADD_POINT during the collection)
    ctl_piece(std::min(w.from, ended), w.fit ? "collecting" : w.name);
    const SteadyTime to = std::min(w.to, ended);
    if (to <= cursor) break;
    t.pieces.push_back(
        {w.fit ? std::string("collection and fit") : w.name + " round trip", cursor, to, false});
    (w.fit ? t.collection_and_fit : t.round_trips) += to - cursor;
    cursor = to;
    after = w.name;
  }
  ctl_piece(ended, "end");
  t.session = ended - started;
  return t;
}

}  // namespace agw::gateway::ctl
