// gateway/can/src/can_probe.cpp — see can_probe.hpp.
#include "gateway/can/can_probe.hpp"

#include <poll.h>

#include <cerrno>
#include <thread>

namespace agw::gateway::can {

CanProbe CanProbe::open(std::string_view interface, std::error_code& ec, bool fd_frames) {
  CanSocketOptions o;
  o.fd_frames = fd_frames;
  return open(interface, o, ec);
}

CanProbe CanProbe::open(std::string_view interface, CanSocketOptions options, std::error_code& ec) {
  options.timestamps = true;
  CanProbe p;
  p.socket_ = CanSocket::open(interface, options, ec);
  return p;
}

bool CanProbe::receive(protocol::CanFrame& frame, KernelTime& time,
                       std::chrono::milliseconds timeout, std::error_code& ec) noexcept {
  ec.clear();
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    RxMetadata meta;
    if (socket_.receive(frame, meta, ec)) {
      if (!meta.has_time) {
        ec = std::error_code(ENODATA, std::system_category());
        return false;
      }
      time = meta.time;
      return true;
    }
    if (ec) return false;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{socket_.fd(), POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left.count()));
    if (r < 0 && errno != EINTR) {
      ec = std::error_code(errno, std::system_category());
      return false;
    }
  }
}

std::error_code CanProbe::send(const protocol::CanFrame& frame) noexcept {
  std::error_code ec;
  for (int attempt = 0; attempt < 1000; ++attempt) {
    if (socket_.send(frame, ec) != SendResult::queue_full) return ec;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return ec;
}

std::size_t CanProbe::drain() noexcept {
  std::size_t n = 0;
  protocol::CanFrame f;
  RxMetadata meta;
  std::error_code ec;
  for (;;) {
    if (socket_.receive(f, meta, ec)) {
      ++n;
    } else if (!ec || !socket_.is_open()) {
      return n;
    }
  }
}

}  // namespace agw::gateway::can
