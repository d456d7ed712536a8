// gateway/can/src/can_probe.cpp — see can_probe.hpp.
#include "gateway/can/can_probe.hpp"

#include <poll.h>

#include <cerrno>
#include <thread>

namespace agw::gateway::can {

std::expected<CanProbe, std::error_code> CanProbe::open(std::string_view interface,
                                                        bool fd_frames) {
  CanSocketOptions o;
  o.fd_frames = fd_frames;
  return open(interface, o);
}

std::expected<CanProbe, std::error_code> CanProbe::open(std::string_view interface,
                                                        CanSocketOptions options) {
  options.timestamps = true;
  auto socket = CanSocket::open(interface, options);
  if (!socket) return std::unexpected(socket.error());
  CanProbe p;
  p.socket_ = std::move(*socket);
  return p;
}

std::expected<bool, std::error_code> CanProbe::receive(protocol::CanFrame& frame, KernelTime& time,
                                                       std::chrono::milliseconds timeout) noexcept {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    RxMetadata meta;
    const auto got = socket_.receive(frame, meta);
    if (!got) return got;
    if (*got) {
      if (!meta.has_time) return std::unexpected(std::error_code(ENODATA, std::system_category()));
      time = meta.time;
      return true;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{socket_.fd(), POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left.count()));
    if (r < 0 && errno != EINTR)
      return std::unexpected(std::error_code(errno, std::system_category()));
  }
}

std::error_code CanProbe::send(const protocol::CanFrame& frame) noexcept {
  std::error_code ec;
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const auto sent = socket_.send(frame);
    if (sent) return {};
    ec = sent.error().code;
    if (sent.error().result != SendResult::kQueueFull) return ec;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return ec;
}

std::size_t CanProbe::drain() noexcept {
  std::size_t n = 0;
  protocol::CanFrame f;
  RxMetadata meta;
  for (;;) {
    const auto got = socket_.receive(f, meta);
    if (got && *got) {
      ++n;
    } else if (got || !socket_.is_open()) {
      return n;
    }
  }
}

}  // namespace agw::gateway::can
