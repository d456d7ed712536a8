// gateway/ctl/session.hpp — one tester talking to one gateway: requests matched to their
// answers, unasked frames kept for whoever waits for them, the gateway's liveness, and the
// seed/key unlock.
//
// Contract:
//  - request() sends one CalCommand and waits up to the time-out for the CalResponse that answers
//    it (CalProtocol::matches: the Command echo, or INVALID_COMMAND naming it; READ_PARAMETER also
//    by its index). Answers that match nothing we asked (another tester's) are counted and
//    dropped; unasked CALIBRATION_PROGRESS / CALIBRATION_RESULT frames are queued in order for
//    next_unasked(); every frame (cyclic ones too) is handed to the frame observer and refreshes
//    last_heard().
//  - No wait is unbounded: request() by the time-out, next_unasked() by its deadline.
//  - SIGINT/SIGTERM: an interruptible request returns kInterrupted at once; a non-interruptible
//    one (SAVE, ABORT) keeps waiting and the signal stays pending (interrupt_pending()).
//  - Every request is timed (sent → answered, CLOCK_MONOTONIC, plus the answer's kernel receive
//    time) for the `--timing` report; session_timing() splits a run into the ctl's own time and
//    the time it waited for the gateway.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <expected>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "gateway/ctl/cal_protocol.hpp"
#include "gateway/ctl/link.hpp"
#include "gateway/security/secret.hpp"

namespace agw::gateway::ctl {

struct Failure {
  enum class Kind : std::uint8_t {
    kNoAnswer,     ///< no answer within the time-out, or the gateway went silent
    kLink,         ///< the CAN interface failed (link.kind says how)
    kInterrupted,  ///< SIGINT / SIGTERM
    kUsage,        ///< a request the DBC cannot encode (bad argument)
  };
  Kind kind = Kind::kNoAnswer;
  LinkFailure::Kind link = LinkFailure::Kind::kIo;
  std::string message;
};

/// A frame received, with its times.
struct Received {
  Answer answer;
  WallTime time{};
  SteadyTime received{};
};

/// One request's round trip.
struct RequestTiming {
  std::string command;
  SteadyTime sent{};
  SteadyTime answered{};
  WallTime answer_time{};  ///< kernel receive time of the answer
};

struct SessionEvent {
  enum class Kind : std::uint8_t { kUnasked, kTimeout, kInterrupt, kInputLine, kInputEnd };
  Kind kind = Kind::kTimeout;
  Received unasked;  ///< kUnasked
  std::string line;  ///< kInputLine
};

class Session {
 public:
  using FrameObserver = std::function<void(const protocol::CanFrame&, WallTime)>;

  Session(Link& link, const CalProtocol& protocol, std::chrono::milliseconds timeout)
      : link_(&link), protocol_(&protocol), timeout_(timeout) {}

  void set_frame_observer(FrameObserver observer) { observer_ = std::move(observer); }

  /// after_send runs once the frame is out, before the wait (work that overlaps the round trip).
  [[nodiscard]] std::expected<Received, Failure> request(
      const Request& r, bool interruptible = true, const std::function<void()>& after_send = {});
  /// The next unasked frame (queued or new), or kTimeout at `deadline`, kInterrupt, and with
  /// want_input the lines of stdin.
  [[nodiscard]] std::expected<SessionEvent, Failure> next_unasked(SteadyTime deadline,
                                                                  bool want_input = false);
  /// Sends a frame without waiting for anything.
  [[nodiscard]] std::expected<void, Failure> send(const Request& r);

  [[nodiscard]] std::chrono::milliseconds timeout() const noexcept { return timeout_; }
  /// When the last frame of any kind arrived (start of the session before the first one).
  [[nodiscard]] SteadyTime last_heard() const noexcept { return last_heard_; }
  [[nodiscard]] bool interrupt_pending() const noexcept { return interrupt_pending_; }
  bool take_interrupt() noexcept { return std::exchange(interrupt_pending_, false); }
  [[nodiscard]] const std::vector<RequestTiming>& timings() const noexcept { return timings_; }
  [[nodiscard]] std::uint64_t foreign_answers() const noexcept { return foreign_answers_; }
  [[nodiscard]] std::uint64_t malformed_responses() const noexcept { return malformed_; }
  [[nodiscard]] Link& link() noexcept { return *link_; }
  [[nodiscard]] const CalProtocol& protocol() const noexcept { return *protocol_; }

 private:
  /// Takes one link event: frames are sorted (observer, unasked queue, `answer` if it matches).
  std::expected<Event, Failure> pump(SteadyTime deadline, bool want_input);
  [[nodiscard]] static Failure link_failure(const LinkFailure& f);

  Link* link_;
  const CalProtocol* protocol_;
  std::chrono::milliseconds timeout_;
  FrameObserver observer_;
  std::deque<Received> unasked_;
  SteadyTime last_heard_ = std::chrono::steady_clock::now();
  bool interrupt_pending_ = false;
  std::vector<RequestTiming> timings_;
  std::uint64_t foreign_answers_ = 0;
  std::uint64_t malformed_ = 0;
  // The request being waited for.
  std::optional<std::uint8_t> waiting_code_;
  std::optional<std::uint8_t> waiting_index_;
  std::optional<Received> answer_;
};

/// Where the time of one run went (`--timing`): pieces in time order covering [started, ended]
/// without overlap, each the ctl's own (start-up, from an answer to the next request, from the
/// last answer to the end) or the gateway's (a request's round trip, the collection and fit).
struct SessionTiming {
  struct Piece {
    std::string what;  ///< "start-up", "REQUEST_SEED round trip", "SEND_KEY → START_CALIBRATION"
    SteadyTime from{}, to{};
    bool ctl = false;  ///< the ctl's own time (else waiting for the gateway)
    [[nodiscard]] std::chrono::nanoseconds length() const noexcept { return to - from; }
  };
  std::vector<Piece> pieces;
  std::chrono::nanoseconds session{0};             ///< ended − started
  std::chrono::nanoseconds collection_and_fit{0};  ///< the gateway's collection and fit
  std::chrono::nanoseconds round_trips{0};         ///< the other waits for the gateway
  std::chrono::nanoseconds ctl{0};                 ///< the ctl's own pieces
  /// What the session adds beyond the gateway's collection and fit (round trips + the ctl's).
  [[nodiscard]] std::chrono::nanoseconds added() const noexcept {
    return session - collection_and_fit;
  }
};

/// The collection and fit as the ctl saw it: from the answer that started it (START_CALIBRATION,
/// FINISH) to END_OF_RESULTS, both when the ctl took the frame.
struct FitWindow {
  SteadyTime from{}, to{};
  std::string end = "END_OF_RESULTS";  ///< what ended it (or the ABORT's reason)
};

/// Splits [started, ended] into the gateway's waits (the requests' round trips, `fit`) and the
/// ctl's own time between them. Round trips inside the fit window (ADD_POINT) belong to it.
[[nodiscard]] SessionTiming session_timing(SteadyTime started,
                                           const std::vector<RequestTiming>& requests,
                                           std::optional<FitWindow> fit, SteadyTime ended);

/// How an unlock ended.
struct UnlockOutcome {
  bool already = false;  ///< Seed 0: unlocked before, or security disabled (bench mode)
  Received answer;       ///< the last answer (REQUEST_SEED, or SEND_KEY's)
};

/// REQUEST_SEED, then SEND_KEY with the key of the seed (gateway/security's key function); a
/// seed of 0 means "already unlocked" (or DISABLED). A NACK is returned as the answer (not a
/// Failure): the caller explains it. (The caller warms libcrypto up before: see run_on.)
[[nodiscard]] std::expected<UnlockOutcome, Failure> unlock(Session& session,
                                                           const security::Secret& secret);

}  // namespace agw::gateway::ctl
