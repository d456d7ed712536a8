// gateway/can/src/can_socket.cpp — see can_socket.hpp.
#include "gateway/can/can_socket.hpp"

#include <linux/can/raw.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

namespace agw::gateway::can {
namespace {

std::error_code errno_code(int e) noexcept {
  return {e, std::system_category()};
}
std::error_code last_errno() noexcept {
  return errno_code(errno);
}

template <class T>
std::error_code set_option(int fd, int level, int name, const T& value) noexcept {
  if (::setsockopt(fd, level, name, &value, sizeof value) != 0) return last_errno();
  return {};
}

/// Clears a pending socket error (sk_err) left from a link event that is already handled, so
/// that the next send/recv does not report it again.
void clear_pending_error(int fd) noexcept {
  int err = 0;
  socklen_t len = sizeof err;
  ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
}

/// The ifindex the kernel has the socket bound to (0: unbound, e.g. after the device left).
int bound_ifindex(int fd) noexcept {
  sockaddr_can addr{};
  socklen_t len = sizeof addr;
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return -1;
  return addr.can_ifindex;
}

bool is_link_gone(int e) noexcept {
  return e == ENODEV || e == ENXIO;
}

}  // namespace

std::expected<CanSocket, std::error_code> CanSocket::open(std::string_view interface,
                                                          const CanSocketOptions& options) {
  if (interface.empty() || interface.size() >= IFNAMSIZ ||
      interface.find('\0') != std::string_view::npos) {
    return std::unexpected(make_error_code(CanErrc::kInvalidInterfaceName));
  }
  CanSocket s;
  std::copy(interface.begin(), interface.end(), s.name_.begin());

  s.fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s.fd_ < 0) return std::unexpected(last_errno());
  // On a failure below, s's destructor closes the socket.

  s.error_mask_ = options.error_mask & CAN_ERR_MASK;
  s.no_data_frames_ = options.no_data_frames;
  if (options.filters.empty()) {
    s.filters_.push_back(can_filter{0, 0});  // the kernel's default: every data frame
  } else {
    s.filters_.reserve(options.filters.size());
    for (const CanFilter& f : options.filters)
      s.filters_.push_back(to_kernel(f));
  }
  if (auto e = s.apply_receive_filters(); e) return std::unexpected(e);
  if (options.fd_frames) {
    if (auto e = set_option(s.fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, 1); e) return std::unexpected(e);
    s.fd_enabled_ = true;
  }
  if (!options.loopback) {
    if (auto e = set_option(s.fd_, SOL_CAN_RAW, CAN_RAW_LOOPBACK, 0); e) return std::unexpected(e);
  }
  if (options.receive_own) {
    if (auto e = set_option(s.fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, 1); e)
      return std::unexpected(e);
  }
  if (options.send_buffer > 0) {
    if (auto e = set_option(s.fd_, SOL_SOCKET, SO_SNDBUF, options.send_buffer); e) {
      return std::unexpected(e);
    }
  }
  if (options.receive_buffer > 0) {
    if (auto e = set_option(s.fd_, SOL_SOCKET, SO_RCVBUF, options.receive_buffer); e) {
      return std::unexpected(e);
    }
  }
  if (auto e = set_option(s.fd_, SOL_SOCKET, SO_RXQ_OVFL, 1); e) return std::unexpected(e);
  if (options.timestamps) {
    if (auto e = set_option(s.fd_, SOL_SOCKET, SO_TIMESTAMPNS, 1); e) return std::unexpected(e);
    s.timestamps_ = true;
  }

  s.link_ = LinkState::kAbsent;
  if (auto e = s.refresh_link(); e) return std::unexpected(e);
  if (s.link_ == LinkState::kAbsent && !options.allow_absent) {
    return std::unexpected(errno_code(ENODEV));
  }
  s.counters_ = {};  // open() is not a transition
  return s;
}

CanSocket::~CanSocket() {
  close();
}

void CanSocket::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ifindex_ = 0;
  link_ = LinkState::kClosed;
}

CanSocket::CanSocket(CanSocket&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      ifindex_(std::exchange(other.ifindex_, 0)),
      fd_enabled_(other.fd_enabled_),
      timestamps_(other.timestamps_),
      ever_bound_(other.ever_bound_),
      tx_overflow_flag_(other.tx_overflow_flag_),
      link_(std::exchange(other.link_, LinkState::kClosed)),
      name_(other.name_),
      last_kernel_drops_(other.last_kernel_drops_),
      filters_(std::move(other.filters_)),
      no_data_frames_(other.no_data_frames_),
      error_mask_(other.error_mask_),
      counters_(other.counters_),
      errors_(other.errors_) {}

CanSocket& CanSocket::operator=(CanSocket&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = std::exchange(other.fd_, -1);
    ifindex_ = std::exchange(other.ifindex_, 0);
    fd_enabled_ = other.fd_enabled_;
    timestamps_ = other.timestamps_;
    ever_bound_ = other.ever_bound_;
    tx_overflow_flag_ = other.tx_overflow_flag_;
    link_ = std::exchange(other.link_, LinkState::kClosed);
    name_ = other.name_;
    last_kernel_drops_ = other.last_kernel_drops_;
    filters_ = std::move(other.filters_);
    no_data_frames_ = other.no_data_frames_;
    error_mask_ = other.error_mask_;
    counters_ = other.counters_;
    errors_ = other.errors_;
  }
  return *this;
}

const CanCounters& CanSocket::counters() const noexcept {
  counters_.errors = errors_.counters();
  return counters_;
}

bool CanSocket::take_tx_overflow() noexcept {
  return std::exchange(tx_overflow_flag_, false);
}

void CanSocket::set_link(LinkState s) noexcept {
  if (s == link_) return;
  if (s == LinkState::kDown) ++counters_.link_down;
  if (s == LinkState::kAbsent) {
    ++counters_.link_absent;
    ifindex_ = 0;
  }
  if (s == LinkState::kUp) ++counters_.link_up;
  link_ = s;
}

std::error_code CanSocket::apply_receive_filters() noexcept {
  const can_err_mask_t mask = error_mask_;
  if (auto e = set_option(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, mask); e) return e;
  const void* data = no_data_frames_ ? nullptr : filters_.data();
  const auto size =
      static_cast<socklen_t>(no_data_frames_ ? 0 : filters_.size() * sizeof(can_filter));
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, data, size) != 0) return last_errno();
  return {};
}

std::error_code CanSocket::refresh_link() noexcept {
  if (fd_ < 0) return CanErrc::kNotOpen;
  ++counters_.link_queries;
  const auto link = query_link(interface());
  if (!link) {
    if (link.error() == std::errc::no_such_device) {
      set_link(LinkState::kAbsent);
      return {};
    }
    return link.error();
  }
  const int index = link->ifindex;
  const bool up = link->up;

  // The kernel's binding is the truth: after a removal it is 0 even if the new interface got
  // the old index back.
  if (bound_ifindex(fd_) != index) {
    if (ever_bound_) {
      if (auto e = apply_receive_filters(); e) {
        ++counters_.rebind_failures;
        return e;
      }
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = index;
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      const int e = errno;
      if (e == ENODEV) {  // gone again, or not a CAN interface
        if (!ever_bound_) return errno_code(ENODEV);
        set_link(LinkState::kAbsent);
        return {};
      }
      ++counters_.rebind_failures;
      return errno_code(e);
    }
    if (ever_bound_) ++counters_.rebinds;
    ever_bound_ = true;
  }
  ifindex_ = index;
  // Whatever sk_err the socket still holds (ENETDOWN, ENODEV) describes a past we have just
  // re-read; drop it so that the next send does not fail with it.
  clear_pending_error(fd_);
  set_link(up ? LinkState::kUp : LinkState::kDown);
  return {};
}

bool CanSocket::on_link_event(const LinkEvent& event) noexcept {
  if (fd_ < 0) return false;
  const bool ours = event.resync || (ifindex_ != 0 && event.ifindex == ifindex_) ||
                    event.name_view() == interface();
  if (!ours) return false;
  const LinkState before = link_;
  // Up or down of the interface this socket is bound to: the event carries the new IFF_UP, so
  // it is applied as it is. An RTM_GETLINK request would take the kernel's rtnl lock, which the
  // `ip link` that caused the event may still hold (tens of ms on `down`, which waits for an RCU
  // grace period; longer in a loaded guest), and the caller is the real-time loop.
  if (!event.resync && !event.removed && ifindex_ != 0 && event.ifindex == ifindex_ &&
      link_ != LinkState::kAbsent && event.name_view() == interface()) {
    clear_pending_error(fd_);  // ENETDOWN from before describes the past this event replaces
    set_link(event.up ? LinkState::kUp : LinkState::kDown);
    return link_ != before;
  }
  // Anything else (a lost notification, removal, a new index, a rename) re-reads the kernel.
  if (event.removed && event.ifindex == ifindex_) set_link(LinkState::kAbsent);
  (void)refresh_link();
  return link_ != before;
}

std::expected<void, SendError> CanSocket::send(const protocol::CanFrame& frame) noexcept {
  if (fd_ < 0) return std::unexpected(SendError{SendResult::kFailed, CanErrc::kNotOpen});
  if (frame.fd && !fd_enabled_) {
    ++counters_.tx_invalid;
    return std::unexpected(SendError{SendResult::kInvalidFrame, CanErrc::kFdNotEnabled});
  }
  const auto k = to_kernel(frame);
  if (!k) {
    ++counters_.tx_invalid;
    return std::unexpected(SendError{SendResult::kInvalidFrame, k.error()});
  }
  if (link_ == LinkState::kAbsent) {  // unbound: the kernel would say ENXIO
    ++counters_.tx_link_down;
    return std::unexpected(SendError{SendResult::kLinkDown, errno_code(ENODEV)});
  }
  ++counters_.tx_calls;
  const std::size_t size = wire_size(frame);
  const ssize_t n = ::send(fd_, &*k, size, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(size)) {
    note_sent();
    return {};
  }
  return std::unexpected(note_send_error(n < 0 ? errno : EMSGSIZE));
}

void CanSocket::note_sent() noexcept {
  ++counters_.tx_frames;
  if (link_ == LinkState::kDown) set_link(LinkState::kUp);  // it evidently is up
}

SendError CanSocket::note_send_error(int e) noexcept {
  const std::error_code code = errno_code(e);
  if (e == ENOBUFS || e == EAGAIN || e == EWOULDBLOCK) {
    ++counters_.tx_overflow;
    tx_overflow_flag_ = true;
    return {SendResult::kQueueFull, code};
  }
  if (e == ENETDOWN) {
    ++counters_.tx_link_down;
    set_link(LinkState::kDown);
    return {SendResult::kLinkDown, code};
  }
  if (is_link_gone(e)) {
    ++counters_.tx_link_down;
    set_link(LinkState::kAbsent);
    return {SendResult::kLinkDown, code};
  }
  ++counters_.tx_errors;
  return {SendResult::kFailed, code};
}

void CanSocket::send_batch(std::span<const protocol::CanFrame> frames,
                           std::span<SendResult> results) noexcept {
  std::size_t i = 0;
  while (i < frames.size()) {
    const std::size_t m = std::min(frames.size() - i, kMaxBatch);
    std::array<canfd_frame, kMaxBatch> k;
    std::array<iovec, kMaxBatch> iov;
    std::array<mmsghdr, kMaxBatch> msgs;
    bool plain = m == 1 || fd_ < 0 || link_ == LinkState::kAbsent;
    for (std::size_t j = 0; j < m && !plain; ++j) {
      const protocol::CanFrame& f = frames[i + j];
      const auto kernel = to_kernel(f);
      if ((f.fd && !fd_enabled_) || !kernel) {
        plain = true;  // send() names the problem and counts it
        break;
      }
      k[j] = *kernel;
      iov[j] = iovec{&k[j], wire_size(f)};
      msgs[j] = mmsghdr{};
      msgs[j].msg_hdr.msg_iov = &iov[j];
      msgs[j].msg_hdr.msg_iovlen = 1;
    }
    if (plain) {
      results[i] = send_result(send(frames[i]));
      ++i;
      continue;
    }
    ++counters_.tx_batches;
    ++counters_.tx_calls;
    const int n =
        ::sendmmsg(fd_, msgs.data(), static_cast<unsigned>(m), MSG_DONTWAIT | MSG_NOSIGNAL);
    std::size_t sent = 0;
    if (n < 0) {
      results[i] = note_send_error(errno).result;
      sent = 1;  // the first frame got its answer; the rest are tried one by one below
    } else {
      sent = static_cast<std::size_t>(n);
      for (std::size_t j = 0; j < sent; ++j) {
        note_sent();
        results[i + j] = SendResult::kSent;
      }
      // A short count: frame i + n failed; its error comes with its own send() below.
      if (sent < m) {
        results[i + sent] = send_result(send(frames[i + sent]));
        ++sent;
      }
    }
    i += sent;
  }
}

void CanSocket::note_drops(std::uint32_t kernel_count) noexcept {
  // SO_RXQ_OVFL reports the socket's cumulative drop counter (32 bits, wraps).
  counters_.rx_overflow += static_cast<std::uint32_t>(kernel_count - last_kernel_drops_);
  last_kernel_drops_ = kernel_count;
}

std::expected<bool, std::error_code> CanSocket::receive(protocol::CanFrame& frame,
                                                        RxMetadata& meta) noexcept {
  if (fd_ < 0) return std::unexpected(make_error_code(CanErrc::kNotOpen));
  canfd_frame k;
  iovec iov{&k, sizeof k};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control_.data();
  msg.msg_controllen = control_.size();
  ++counters_.rx_calls;
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    const int e = errno;
    if (e == EAGAIN || e == EWOULDBLOCK || e == EINTR) return false;
    if (e == ENETDOWN) {
      set_link(LinkState::kDown);
    } else if (is_link_gone(e)) {
      set_link(LinkState::kAbsent);
    } else {
      ++counters_.rx_errors;
    }
    return std::unexpected(errno_code(e));
  }
  meta = parse_control(msg);
  if (meta.has_drops) note_drops(meta.drops);
  if ((msg.msg_flags & MSG_TRUNC) != 0) {
    ++counters_.rx_invalid;
    return std::unexpected(make_error_code(CanErrc::kUnexpectedFrameSize));
  }
  const auto parsed = from_kernel(&k, static_cast<std::size_t>(n));
  if (!parsed) {
    ++counters_.rx_invalid;
    return std::unexpected(parsed.error());
  }
  frame = *parsed;
  if (timestamps_ && !meta.has_time) ++counters_.rx_no_timestamp;
  if (frame.error) {
    ++counters_.rx_error_frames;
    if (const auto decoded = decode_error_frame(frame)) errors_.update(*decoded);
  } else {
    ++counters_.rx_frames;
  }
  return true;
}

}  // namespace agw::gateway::can
