// The process-level helpers on the host: the sd_notify datagram protocol against a real
// AF_UNIX socket (path and abstract addresses, watchdog variables), the two log formats on a
// real pipe, and real-time settings that fail (logged, fatal only when required).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "gateway/app/log.hpp"
#include "gateway/app/realtime.hpp"
#include "gateway/app/sd_notify.hpp"

namespace agw::gateway::app {
namespace {

/// A datagram socket bound to `address` (leading '\0' = abstract).
int bound_socket(const std::string& address) {
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, address.data(), address.size());
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + address.size());
  EXPECT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&a), len), 0) << std::strerror(errno);
  return fd;
}

std::string receive(int fd) {
  std::array<char, 512> buf{};
  const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_DONTWAIT);
  return n > 0 ? std::string(buf.data(), static_cast<std::size_t>(n)) : std::string();
}

class Environment {
 public:
  ~Environment() {
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ::unsetenv("WATCHDOG_PID");
  }
};

TEST(SystemdNotifier, DisabledWithoutNotifySocket) {
  Environment env;
  ::unsetenv("NOTIFY_SOCKET");
  const SystemdNotifier n = SystemdNotifier::from_environment();
  EXPECT_FALSE(n.enabled());
  EXPECT_FALSE(n.notify("READY=1"));  // a no-op, no error
  EXPECT_FALSE(n.watchdog_interval().has_value());
}

TEST(SystemdNotifier, SendsToAPathSocket) {
  Environment env;
  const std::string path =
      (std::filesystem::temp_directory_path() / ("agw-notify-" + std::to_string(::getpid())))
          .string();
  const int fd = bound_socket(path);
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  const SystemdNotifier n = SystemdNotifier::from_environment();
  ASSERT_TRUE(n.enabled());
  EXPECT_FALSE(n.notify("READY=1\nSTATUS=running"));
  EXPECT_EQ(receive(fd), "READY=1\nSTATUS=running");
  ::close(fd);
  std::filesystem::remove(path);
}

TEST(SystemdNotifier, SendsToAnAbstractSocket) {
  Environment env;
  const std::string name = "agw-notify-abstract-" + std::to_string(::getpid());
  const int fd = bound_socket(std::string(1, '\0') + name);
  ::setenv("NOTIFY_SOCKET", ("@" + name).c_str(), 1);
  const SystemdNotifier n = SystemdNotifier::from_environment();
  ASSERT_TRUE(n.enabled());
  EXPECT_FALSE(n.notify("WATCHDOG=1"));
  EXPECT_EQ(receive(fd), "WATCHDOG=1");
  ::close(fd);
}

TEST(SystemdNotifier, WatchdogIntervalOnlyForThisProcess) {
  Environment env;
  ::setenv("WATCHDOG_USEC", "2000000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  EXPECT_EQ(SystemdNotifier::from_environment().watchdog_interval(),
            std::chrono::microseconds(2'000'000));
  ::setenv("WATCHDOG_PID", "1", 1);  // meant for another process
  EXPECT_FALSE(SystemdNotifier::from_environment().watchdog_interval().has_value());
  ::unsetenv("WATCHDOG_PID");
  ::setenv("WATCHDOG_USEC", "soon", 1);
  EXPECT_FALSE(SystemdNotifier::from_environment().watchdog_interval().has_value());
}

/// Runs `body` with stderr redirected into a pipe; returns what was written.
template <class F>
std::string capture_stderr(F body) {
  int p[2];
  EXPECT_EQ(::pipe(p), 0);
  const int saved = ::dup(STDERR_FILENO);
  ::dup2(p[1], STDERR_FILENO);
  body();
  ::dup2(saved, STDERR_FILENO);
  ::close(saved);
  ::close(p[1]);
  std::string out;
  std::array<char, 4096> buf{};
  for (ssize_t n; (n = ::read(p[0], buf.data(), buf.size())) > 0;)
    out.append(buf.data(), static_cast<std::size_t>(n));
  ::close(p[0]);
  return out;
}

TEST(Logger, JournalLinesCarryTheSyslogPriority) {
  Logger log;
  log.configure(LogFormat::kJournal, LogLevel::kInfo);
  const std::string out = capture_stderr([&] {
    log.error("bad {}", 1);
    log.warning("careful");
    log.info("fine");
    log.debug("hidden at level info");
  });
  EXPECT_EQ(out, "<3>bad 1\n<4>careful\n<6>fine\n");
}

TEST(Logger, PlainLinesForATerminal) {
  Logger log;
  log.configure(LogFormat::kPlain, LogLevel::kDebug);
  const std::string out = capture_stderr([&] {
    log.warning("careful");
    log.notice("started");
    log.debug("details");
  });
  EXPECT_EQ(out,
            "angle-gateway: warning: careful\nangle-gateway: started\nangle-gateway: debug: "
            "details\n");
}

TEST(Logger, AutoFollowsJournalStream) {
  Logger log;
  ::setenv("JOURNAL_STREAM", "8:1234", 1);
  log.configure(LogFormat::kAuto, LogLevel::kInfo);
  EXPECT_TRUE(log.journal());
  ::unsetenv("JOURNAL_STREAM");
  log.configure(LogFormat::kAuto, LogLevel::kInfo);
  EXPECT_FALSE(log.journal());
}

TEST(Realtime, FailuresAreLoggedAndFatalOnlyWhenRequired) {
  GatewayConfig c;
  c.cpu_affinity = {1023};  // no such CPU here: sched_setaffinity fails with EINVAL
  Logger log;
  log.configure(LogFormat::kPlain, LogLevel::kInfo);
  bool ok = false;
  std::string out = capture_stderr([&] { ok = apply_realtime(c, log); });
  EXPECT_TRUE(ok);
  EXPECT_NE(out.find("warning: CPU affinity [1023] failed"), std::string::npos) << out;
  c.realtime_required = true;
  out = capture_stderr([&] { ok = apply_realtime(c, log); });
  EXPECT_FALSE(ok);
  EXPECT_NE(out.find("error: CPU affinity [1023] failed"), std::string::npos) << out;
}

TEST(Realtime, NothingRequestedNothingDone) {
  GatewayConfig c;
  Logger log;
  bool ok = false;
  EXPECT_EQ(capture_stderr([&] { ok = apply_realtime(c, log); }), "");
  EXPECT_TRUE(ok);
}

}  // namespace
}  // namespace agw::gateway::app
