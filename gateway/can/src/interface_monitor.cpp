// gateway/can/src/interface_monitor.cpp — see interface_monitor.hpp.
#include "gateway/can/interface_monitor.hpp"

#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "gateway/can/status.hpp"

namespace agw::gateway::can {
namespace {

std::error_code last_errno() noexcept {
  return {errno, std::system_category()};
}

/// Parses one RTM_NEWLINK/RTM_DELLINK message. False if malformed.
bool parse_link(const nlmsghdr* h, LinkEvent& ev) noexcept {
  if (h->nlmsg_len < NLMSG_LENGTH(sizeof(ifinfomsg))) return false;
  const auto* ifi = static_cast<const ifinfomsg*>(NLMSG_DATA(h));
  ev = LinkEvent{};
  ev.ifindex = ifi->ifi_index;
  ev.up = (ifi->ifi_flags & IFF_UP) != 0;
  ev.running = (ifi->ifi_flags & IFF_RUNNING) != 0;
  ev.removed = h->nlmsg_type == RTM_DELLINK;
  int remaining = static_cast<int>(h->nlmsg_len - NLMSG_LENGTH(sizeof(ifinfomsg)));
  // IFLA_RTA is a macro over a non-const pointer.
  for (auto* a = IFLA_RTA(const_cast<ifinfomsg*>(ifi)); RTA_OK(a, remaining);
       a = RTA_NEXT(a, remaining)) {
    if (a->rta_type != IFLA_IFNAME) continue;
    const auto len = std::min<std::size_t>(RTA_PAYLOAD(a), IFNAMSIZ - 1);
    std::memcpy(ev.name.data(), RTA_DATA(a), len);
    ev.name[len] = '\0';  // the payload normally includes the NUL already
  }
  return true;
}

}  // namespace

std::expected<LinkEvent, std::error_code> query_link(std::string_view name) noexcept {
  if (name.empty() || name.size() >= IFNAMSIZ) {
    return std::unexpected(make_error_code(CanErrc::kInvalidInterfaceName));
  }
  const int fd = ::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
  if (fd < 0) return std::unexpected(last_errno());
  LinkEvent out;
  const timeval limit{1, 0};  // never hang the loop on a kernel that does not answer
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &limit, sizeof limit);
  struct Request {
    nlmsghdr h;
    ifinfomsg ifi;
    alignas(NLMSG_ALIGNTO) unsigned char attr[RTA_SPACE(IFNAMSIZ)];
  } req{};
  req.h.nlmsg_type = RTM_GETLINK;
  req.h.nlmsg_flags = NLM_F_REQUEST;
  req.h.nlmsg_seq = 1;
  req.ifi.ifi_family = AF_UNSPEC;
  auto* rta = reinterpret_cast<rtattr*>(req.attr);
  rta->rta_type = IFLA_IFNAME;
  rta->rta_len = static_cast<unsigned short>(RTA_LENGTH(name.size() + 1));
  std::memcpy(RTA_DATA(rta), name.data(), name.size());  // NUL from value-initialisation
  req.h.nlmsg_len =
      static_cast<std::uint32_t>(NLMSG_LENGTH(sizeof(ifinfomsg)) + RTA_SPACE(name.size() + 1));
  std::error_code result = std::make_error_code(std::errc::protocol_error);
  if (::send(fd, &req, req.h.nlmsg_len, 0) < 0) {
    result = last_errno();
  } else {
    alignas(8) unsigned char buf[8192];
    // The kernel answers within send(); the receive only collects the reply.
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n < 0) {
      result = last_errno();
    } else {
      int len = static_cast<int>(n);
      for (auto* h = reinterpret_cast<nlmsghdr*>(buf); NLMSG_OK(h, len); h = NLMSG_NEXT(h, len)) {
        if (h->nlmsg_type == NLMSG_ERROR) {
          const auto* err = static_cast<const nlmsgerr*>(NLMSG_DATA(h));
          result = err->error == 0 ? std::make_error_code(std::errc::protocol_error)
                                   : std::error_code(-err->error, std::system_category());
          break;
        }
        if (h->nlmsg_type == RTM_NEWLINK && parse_link(h, out)) {
          result.clear();
          break;
        }
      }
    }
  }
  ::close(fd);
  if (result) return std::unexpected(result);
  return out;
}

std::expected<InterfaceMonitor, std::error_code> InterfaceMonitor::open() {
  InterfaceMonitor m;
  m.fd_ = ::socket(AF_NETLINK, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, NETLINK_ROUTE);
  if (m.fd_ < 0) return std::unexpected(last_errno());
  sockaddr_nl addr{};
  addr.nl_family = AF_NETLINK;
  addr.nl_groups = RTMGRP_LINK;
  if (::bind(m.fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    return std::unexpected(last_errno());  // m's destructor closes the socket
  }
  return m;
}

InterfaceMonitor::~InterfaceMonitor() {
  if (fd_ >= 0) ::close(fd_);
}

InterfaceMonitor::InterfaceMonitor(InterfaceMonitor&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), counters_(other.counters_) {}

InterfaceMonitor& InterfaceMonitor::operator=(InterfaceMonitor&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    counters_ = other.counters_;
  }
  return *this;
}

std::error_code InterfaceMonitor::drain(Handler handler, void* context) noexcept {
  if (fd_ < 0) return CanErrc::kNotOpen;
  for (;;) {
    const ssize_t n = ::recv(fd_, buffer_.data(), buffer_.size(), MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return {};
      if (errno == ENOBUFS) {  // the socket's queue overflowed: notifications were lost
        ++counters_.overflows;
        LinkEvent ev;
        ev.resync = true;
        handler(context, ev);
        continue;
      }
      return last_errno();
    }
    int len = static_cast<int>(n);
    for (auto* h = reinterpret_cast<nlmsghdr*>(buffer_.data()); NLMSG_OK(h, len);
         h = NLMSG_NEXT(h, len)) {
      ++counters_.messages;
      if (h->nlmsg_type != RTM_NEWLINK && h->nlmsg_type != RTM_DELLINK) continue;
      LinkEvent ev;
      if (!parse_link(h, ev)) {
        ++counters_.malformed;
        continue;
      }
      ++counters_.link_events;
      handler(context, ev);
    }
  }
}

}  // namespace agw::gateway::can
