// SystemdNotifier: see sd_notify.hpp.
#include "gateway/app/sd_notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace agw::gateway::app {

SystemdNotifier SystemdNotifier::from_environment() {
  SystemdNotifier n;
  const char* socket_path = std::getenv("NOTIFY_SOCKET");
  if (socket_path != nullptr && socket_path[0] != '\0' &&
      (socket_path[0] == '/' || socket_path[0] == '@') &&
      std::strlen(socket_path) < sizeof(sockaddr_un::sun_path)) {
    n.address_ = socket_path;
    if (n.address_[0] == '@') n.address_[0] = '\0';
    n.fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  }
  const char* usec = std::getenv("WATCHDOG_USEC");
  const char* pid = std::getenv("WATCHDOG_PID");
  if (usec != nullptr) {
    long long v = 0;
    const char* end = usec + std::strlen(usec);
    const bool ok = std::from_chars(usec, end, v).ptr == end && v > 0;
    long long p = 0;
    const bool ours =
        pid == nullptr || (std::from_chars(pid, pid + std::strlen(pid), p).ec == std::errc() &&
                           p == static_cast<long long>(::getpid()));
    if (ok && ours) n.watchdog_ = std::chrono::microseconds(v);
  }
  return n;
}

SystemdNotifier::~SystemdNotifier() {
  if (fd_ >= 0) ::close(fd_);
}

SystemdNotifier::SystemdNotifier(SystemdNotifier&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      address_(std::move(other.address_)),
      watchdog_(other.watchdog_) {}

SystemdNotifier& SystemdNotifier::operator=(SystemdNotifier&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    address_ = std::move(other.address_);
    watchdog_ = other.watchdog_;
  }
  return *this;
}

std::error_code SystemdNotifier::notify(std::string_view state) const noexcept {
  if (fd_ < 0) return {};
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, address_.data(), address_.size());
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + address_.size());
  for (;;) {
    const ssize_t n = ::sendto(fd_, state.data(), state.size(), MSG_NOSIGNAL,
                               reinterpret_cast<const sockaddr*>(&addr), len);
    if (n >= 0) return {};
    if (errno != EINTR) return {errno, std::system_category()};
  }
}

}  // namespace agw::gateway::app
