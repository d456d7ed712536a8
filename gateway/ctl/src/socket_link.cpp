// SocketLink: CanSocket + EventLoop (signalfd) + stdin lines.
#include "gateway/ctl/socket_link.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <thread>

namespace agw::gateway::ctl {
namespace {

bool is(std::error_code ec, int e) {
  return ec.category() == std::system_category() && ec.value() == e;
}

}  // namespace

LinkFailure SocketLink::failure(std::error_code ec) const {
  const std::string name(socket_.interface());
  if (is(ec, ENETDOWN))
    return {LinkFailure::Kind::kDown,
            fmt::format("CAN interface {} is down (ip link set {} up)", name, name)};
  if (is(ec, ENODEV) || is(ec, ENXIO))
    return {LinkFailure::Kind::kMissing, fmt::format("CAN interface {} is gone", name)};
  return {LinkFailure::Kind::kIo, fmt::format("CAN interface {}: {}", name, ec.message())};
}

std::expected<std::unique_ptr<SocketLink>, LinkFailure> SocketLink::open(
    std::string_view interface, const SocketLinkOptions& options) {
  can::CanSocketOptions o;
  o.filters = options.filters;
  o.error_mask = 0;
  o.timestamps = true;
  o.receive_buffer = options.receive_buffer;
  auto opened = can::CanSocket::open(interface, o);
  if (!opened) {
    const std::error_code ec = opened.error();
    if (is(ec, EAFNOSUPPORT))
      return std::unexpected(
          LinkFailure{LinkFailure::Kind::kNoSocketCan,
                      "this kernel has no SocketCAN (modprobe can-raw; vcan: modprobe vcan)"});
    if (is(ec, ENODEV))
      return std::unexpected(LinkFailure{
          LinkFailure::Kind::kMissing,
          fmt::format("no CAN interface {} (ip -details link show type can / type vcan lists "
                      "them; --interface chooses one)",
                      interface)});
    return std::unexpected(LinkFailure{
        LinkFailure::Kind::kIo, fmt::format("CAN interface {}: {}", interface, ec.message())});
  }
  can::CanSocket socket = std::move(*opened);
  // SO_RCVBUF is capped by net.core.rmem_max (208 KiB by default: ~0.4 s of 1 kHz frames); a
  // privileged ctl (CAP_NET_ADMIN) takes the whole buffer asked for. EPERM: the capped one stays.
  if (options.receive_buffer > 0) {
    const int bytes = options.receive_buffer;
    (void)::setsockopt(socket.fd(), SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes);
  }
  if (socket.link_state() == can::LinkState::kDown)
    return std::unexpected(LinkFailure{
        LinkFailure::Kind::kDown,
        fmt::format("CAN interface {} is down (ip link set {} up)", interface, interface)});
  auto loop = loop::EventLoop::create();
  if (!loop)
    return std::unexpected(
        LinkFailure{LinkFailure::Kind::kIo, fmt::format("event loop: {}", loop.error().message())});
  std::unique_ptr<SocketLink> link(new SocketLink(std::move(socket), std::move(*loop), options));
  SocketLink* self = link.get();
  std::error_code ec;
  if (const auto r = self->loop_->add_fd(self->socket_.fd(), EPOLLIN, [](std::uint32_t) {}); !r)
    ec = r.error();
  if (!ec && options.handle_signals)
    ec = self->loop_->handle_signals({SIGINT, SIGTERM},
                                     [self](int signo) { self->pending_signal_ = signo; });
  if (ec)
    return std::unexpected(
        LinkFailure{LinkFailure::Kind::kIo, fmt::format("event loop: {}", ec.message())});
  return link;
}

SocketLink::~SocketLink() = default;

std::expected<void, LinkFailure> SocketLink::send(const protocol::CanFrame& frame) {
  // A full queue (ENOBUFS) is a moment of congestion: retried for up to 100 ms.
  for (int attempt = 0;; ++attempt) {
    const auto sent = socket_.send(frame);
    if (sent) return {};
    const std::error_code ec = sent.error().code;
    switch (sent.error().result) {
      case can::SendResult::kSent:  // not an error result
        return {};
      case can::SendResult::kQueueFull:
        if (attempt < 100) {
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
          continue;
        }
        return std::unexpected(LinkFailure{
            LinkFailure::Kind::kIo,
            fmt::format("CAN interface {}: transmit queue full for 100 ms", socket_.interface())});
      case can::SendResult::kLinkDown:
        return std::unexpected(
            failure(ec ? ec : std::error_code(ENETDOWN, std::system_category())));
      case can::SendResult::kInvalidFrame:
      case can::SendResult::kFailed:
        return std::unexpected(failure(ec));
    }
  }
}

std::expected<bool, LinkFailure> SocketLink::try_receive(Event& out) {
  for (;;) {
    can::RxMetadata meta;
    const auto got = socket_.receive(out.frame, meta);
    if (got && *got) {
      out.kind = Event::Kind::kFrame;
      out.received = std::chrono::steady_clock::now();
      out.time = meta.has_time ? meta.time : wall_now();
      return true;
    }
    if (got) return false;
    const std::error_code ec = got.error();
    if (is(ec, ENETDOWN) || is(ec, ENODEV) || is(ec, ENXIO)) return std::unexpected(failure(ec));
    // A discarded invalid frame or a passing error: more frames may follow.
  }
}

void SocketLink::watch_input(bool want) {
  if (!input_watched_) {
    if (!want) return;
    input_watched_ = true;
    const auto entry =
        loop_->add_fd(STDIN_FILENO, EPOLLIN, [this](std::uint32_t) { input_ready_ = true; });
    input_entry_ = entry.value_or(loop::EntryId{});
    if (!entry) input_always_ready_ = true;  // EPERM: a regular file or /dev/null, never blocks
    input_enabled_ = entry.has_value();
    return;
  }
  // Level-triggered: typed-ahead input must not wake the loop while nobody asks for it.
  if (input_entry_ && !input_eof_ && want != input_enabled_) {
    (void)loop_->modify_fd(input_entry_, want ? EPOLLIN : 0u);
    input_enabled_ = want;
  }
}

void SocketLink::read_input() {
  input_ready_ = false;
  char buffer[4096];
  const ssize_t n = ::read(STDIN_FILENO, buffer, sizeof buffer);
  if (n < 0 && (errno == EINTR || errno == EAGAIN)) return;
  if (n <= 0) {
    input_eof_ = true;
    if (!input_buffer_.empty()) input_lines_.push_back(std::exchange(input_buffer_, {}));
    if (input_entry_) (void)loop_->remove(std::exchange(input_entry_, {}));  // EPOLLHUP forever
    return;
  }
  input_buffer_.append(buffer, static_cast<std::size_t>(n));
  for (std::size_t nl; (nl = input_buffer_.find('\n')) != std::string::npos;) {
    std::string line = input_buffer_.substr(0, nl);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    input_lines_.push_back(std::move(line));
    input_buffer_.erase(0, nl + 1);
  }
}

std::expected<Event, LinkFailure> SocketLink::next(SteadyTime deadline, bool want_input) {
  watch_input(want_input);
  for (;;) {
    Event e;
    if (pending_signal_ != 0) {
      e.kind = Event::Kind::kInterrupt;
      e.signal = std::exchange(pending_signal_, 0);
      return e;
    }
    if (want_input) {
      if (!input_lines_.empty()) {
        e.kind = Event::Kind::kInputLine;
        e.line = std::move(input_lines_.front());
        input_lines_.pop_front();
        return e;
      }
      if (input_eof_ && !input_end_reported_) {
        input_end_reported_ = true;
        e.kind = Event::Kind::kInputEnd;
        return e;
      }
      if ((input_ready_ || input_always_ready_) && !input_eof_) {
        read_input();
        continue;
      }
    }
    const auto got = try_receive(e);
    if (!got) return std::unexpected(got.error());
    if (*got) return e;
    auto now = std::chrono::steady_clock::now();
    if (now >= deadline) {
      e.kind = Event::Kind::kTimeout;
      return e;
    }
    if (options_.coalesce.count() > 0) {
      const SteadyTime resume = last_empty_ + options_.coalesce;
      if (now < resume) {
        std::this_thread::sleep_for(std::min(resume, deadline) - now);
        now = std::chrono::steady_clock::now();
      }
    }
    const auto wait = deadline - now;
    const std::error_code ec = loop_->run_once(
        wait.count() > 0 ? std::chrono::duration_cast<loop::Duration>(wait) : loop::Duration{0});
    last_empty_ = std::chrono::steady_clock::now();
    if (ec && ec != std::errc::interrupted)
      return std::unexpected(
          LinkFailure{LinkFailure::Kind::kIo, fmt::format("event loop: {}", ec.message())});
  }
}

}  // namespace agw::gateway::ctl
