// agw_vcan_periodic_sender — a bare periodic CAN sender (timerfd + CAN_RAW write), the baseline
// the vcan tests and the latency benchmark compare the gateway with.
//
// Every period it writes one classic frame: data[0..3] = sequence number, data[4..7] = low 32
// bits of CLOCK_REALTIME in microseconds at the write (both little-endian), so a receiver can
// compute the sender-to-receiver latency from its own receive timestamp. With --stamp deadline
// data[4..7] is the period's scheduled time instead (CLOCK_REALTIME of the timer deadline): the
// analogue of a gateway sample's due time, for the latency benchmark (scripts/bench-vcan). Absolute
// timerfd deadlines: the schedule does not drift when a wake-up is late. At the end it prints one
// JSON line to stdout: frames sent, write errors by errno, missed periods, and the wake-up lateness
// (actual - scheduled, µs) p50/p99/max — the timer precision of the machine it runs on.
#include <fmt/format.h>
#include <linux/can.h>
#include <net/if.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace {

std::int64_t now_ns(clockid_t clock) {
  timespec ts{};
  ::clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

timespec to_timespec(std::int64_t ns) {
  return timespec{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Bare periodic CAN sender (timerfd + CAN_RAW), prints a JSON summary"};
  std::string iface = "vcan0";
  std::string id_text = "0x100";
  std::int64_t period_us = 1000;
  std::int64_t count = 1000;
  app.add_option("--iface", iface, "CAN interface");
  app.add_option("--id", id_text, "CAN id (hex with 0x, or decimal)");
  app.add_option("--period-us", period_us, "period in microseconds")->check(CLI::PositiveNumber);
  app.add_option("--count", count, "frames to send")->check(CLI::PositiveNumber);
  std::string stamp = "write";
  app.add_option("--stamp", stamp, "time in data[4..7]: write (default) or deadline")
      ->check(CLI::IsMember({"write", "deadline"}));
  CLI11_PARSE(app, argc, argv);
  const auto can_id = static_cast<canid_t>(std::stoul(id_text, nullptr, 0));

  const int sock = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (sock < 0) {
    fmt::print(stderr, "socket(PF_CAN): {}\n", std::strerror(errno));
    return 2;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex(iface.c_str()));
  if (addr.can_ifindex == 0 || ::bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    fmt::print(stderr, "bind {}: {}\n", iface, std::strerror(errno));
    return 2;
  }
  const int timer = ::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC);
  if (timer < 0) {
    fmt::print(stderr, "timerfd_create: {}\n", std::strerror(errno));
    return 2;
  }
  const std::int64_t period_ns = period_us * 1000;
  const std::int64_t start = now_ns(CLOCK_MONOTONIC) + 10 * period_ns;
  itimerspec spec{to_timespec(period_ns), to_timespec(start)};
  if (::timerfd_settime(timer, TFD_TIMER_ABSTIME, &spec, nullptr) < 0) {
    fmt::print(stderr, "timerfd_settime: {}\n", std::strerror(errno));
    return 2;
  }

  std::vector<double> lateness_us;
  lateness_us.reserve(static_cast<std::size_t>(count));
  std::map<std::string, std::int64_t> write_errors;
  std::int64_t missed = 0;
  std::int64_t sent = 0;
  std::int64_t tick = 0;  // index of the period the timer last fired for
  for (std::int64_t seq = 0; seq < count;) {
    std::uint64_t expirations = 0;
    if (::read(timer, &expirations, sizeof expirations) != sizeof expirations) {
      if (errno == EINTR) continue;
      fmt::print(stderr, "read timerfd: {}\n", std::strerror(errno));
      return 2;
    }
    tick += static_cast<std::int64_t>(expirations);
    missed += static_cast<std::int64_t>(expirations) - 1;
    const std::int64_t woke = now_ns(CLOCK_MONOTONIC);
    lateness_us.push_back(static_cast<double>(woke - (start + (tick - 1) * period_ns)) / 1e3);

    can_frame frame{};
    frame.can_id = can_id;
    frame.len = 8;
    const auto s = static_cast<std::uint32_t>(seq);
    const std::int64_t real = now_ns(CLOCK_REALTIME);
    const std::int64_t scheduled = start + (tick - 1) * period_ns;  // CLOCK_MONOTONIC
    const std::int64_t stamp_ns =
        stamp == "deadline" ? real - (now_ns(CLOCK_MONOTONIC) - scheduled) : real;
    const auto t = static_cast<std::uint32_t>(stamp_ns / 1000);
    for (int i = 0; i < 4; ++i) {
      frame.data[i] = static_cast<std::uint8_t>(s >> (8 * i));
      frame.data[4 + i] = static_cast<std::uint8_t>(t >> (8 * i));
    }
    if (::write(sock, &frame, sizeof frame) == static_cast<ssize_t>(sizeof frame)) {
      ++sent;
    } else {
      ++write_errors[std::strerror(errno)];
    }
    ++seq;
  }

  std::string errors;
  for (const auto& [what, n] : write_errors) {
    errors += fmt::format("{}\"{}\": {}", errors.empty() ? "" : ", ", what, n);
  }
  fmt::print(
      "{{\"period_us\": {}, \"count\": {}, \"sent\": {}, \"missed_periods\": {}, "
      "\"write_errors\": {{{}}}, \"wake_late_us\": {{\"p50\": {:.1f}, \"p99\": {:.1f}, "
      "\"max\": {:.1f}}}}}\n",
      period_us, count, sent, missed, errors, percentile(lateness_us, 0.5),
      percentile(lateness_us, 0.99),
      lateness_us.empty() ? 0.0 : *std::max_element(lateness_us.begin(), lateness_us.end()));
  ::close(timer);
  ::close(sock);
  return write_errors.empty() ? 0 : 1;
}
