// agw_vcan_kill_after_send — send one CAN frame, then SIGKILL a process a given time later, for
// the "SIGKILL during a SAVE" end-to-end test (vcan_tests/test_kill_save.py).
//
// One long-lived process: for every line "PID DELAY_US" on stdin it writes the frame, sleeps
// until DELAY_US after the write (absolute CLOCK_MONOTONIC deadline), sends SIGKILL to PID and
// prints "SEND_NS KILL_NS" (CLOCK_MONOTONIC of the write and of the kill) on stdout. It runs at
// SCHED_FIFO when allowed (CAP_SYS_NICE, e.g. guest root in UML): a Python test process cannot
// kill in time on a single vCPU while the gateway is busy saving (its interpreter lock is
// shared with a lower-priority receive thread), and an exec per kill would cost 20–80 ms there.
#include <linux/can.h>
#include <net/if.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "common/clock.hpp"

namespace {

bool parse_hex(const std::string& hex, can_frame& frame) {
  if (hex.size() % 2 != 0 || hex.size() > 16) return false;
  frame.len = static_cast<std::uint8_t>(hex.size() / 2);
  for (std::size_t i = 0; i < frame.len; ++i) {
    unsigned v = 0;
    if (std::sscanf(hex.c_str() + 2 * i, "%2x", &v) != 1) return false;
    frame.data[i] = static_cast<std::uint8_t>(v);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s IFACE ID_HEX DATA_HEX  (then lines 'PID DELAY_US' on stdin)\n",
                 argv[0]);
    return 2;
  }
  can_frame frame{};
  frame.can_id = static_cast<canid_t>(std::stoul(argv[2], nullptr, 16));
  if (!parse_hex(argv[3], frame)) {
    std::fprintf(stderr, "bad DATA_HEX '%s'\n", argv[3]);
    return 2;
  }
  const int sock = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(argv[1]));
  if (sock < 0 || addr.can_ifindex == 0 ||
      ::bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    std::fprintf(stderr, "CAN_RAW on %s: %s\n", argv[1], std::strerror(errno));
    return 2;
  }
  sched_param param{};
  param.sched_priority = 20;
  const bool fifo = ::sched_setscheduler(0, SCHED_FIFO, &param) == 0;
  ::mlockall(MCL_CURRENT | MCL_FUTURE);  // best effort: no page faults between write and kill
  std::fprintf(stdout, "ready %s\n", fifo ? "SCHED_FIFO" : "SCHED_OTHER");
  std::fflush(stdout);

  long pid = 0;
  long delay_us = 0;
  while (std::scanf("%ld %ld", &pid, &delay_us) == 2) {
    const std::int64_t sent = agw::common::monotonic_ns();
    if (::write(sock, &frame, sizeof frame) != static_cast<ssize_t>(sizeof frame)) {
      std::fprintf(stdout, "error write %s\n", std::strerror(errno));
      std::fflush(stdout);
      continue;
    }
    const std::int64_t deadline = sent + delay_us * 1000;
    timespec ts{static_cast<time_t>(deadline / 1'000'000'000),
                static_cast<long>(deadline % 1'000'000'000)};
    while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int rc = ::kill(static_cast<pid_t>(pid), SIGKILL);
    const std::int64_t killed = agw::common::monotonic_ns();
    if (rc != 0)
      std::fprintf(stdout, "error kill %s\n", std::strerror(errno));
    else
      std::fprintf(stdout, "%lld %lld\n", static_cast<long long>(sent),
                   static_cast<long long>(killed));
    std::fflush(stdout);
  }
  return 0;
}
