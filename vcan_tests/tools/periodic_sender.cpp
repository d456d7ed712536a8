// agw_vcan_periodic_sender — a bare periodic CAN sender (timerfd + CAN_RAW write): the baseline
// the latency benchmark compares the gateway with, and the reference whose wake-up lateness the
// end-to-end tests measure beside the gateway (the scheduling latency of the guest in that run).
//
// Every period it wakes on an absolute timerfd (the schedule never drifts) and writes one
// classic frame: data[0..3] = sequence number, data[4..7] = low 32 bits of CLOCK_REALTIME in
// microseconds (little-endian) — with --stamp deadline the period's scheduled time (the deadline
// of the latest expiration: the analogue of the gateway's tick deadline), computed, so the write
// follows the wake-up directly and the clock is read after it; else (--stamp write) the clock is
// read at the wake-up and stamped. Three system calls per frame (read, write, clock_gettime);
// CLOCK_REALTIME comes from an offset measured at start, not from a clock read per frame.
//
// --lateness-file FILE records every wake-up in a file mapped into memory (no system call per
// record), readable while the sender runs: "AGWLATE2", then u64 count, u64 capacity, u64
// period_ns, i64 CLOCK_REALTIME − CLOCK_MONOTONIC (ns), then `capacity` records of i64 deadline
// (the latest expiration's), i64 wake time, i64 done time (after the write: one more clock
// read; with --no-send the wake time), u64 expirations (CLOCK_MONOTONIC ns); count is stored
// after each record (release order). --no-send only wakes and reads the clock (two system calls
// per period): the cheap reference of the end-to-end tests, whose wake-ups show when the guest
// was not available to a program of lower priority. --count 0 runs until SIGTERM/SIGINT.
// --sched-fifo N runs at SCHED_FIFO priority N (a failure is reported in the summary, not
// fatal). At the end one JSON line on stdout: frames sent, write errors by errno, missed
// periods, lateness (the clock read − deadline, µs: the wake-up, or with --stamp deadline the
// end of the write) p50/p99/max, system calls made, the policy.
#include <fcntl.h>
#include <fmt/format.h>
#include <linux/can.h>
#include <net/if.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdint>
#include <cstring>
#include <map>
#include <new>
#include <string>
#include <vector>

#include "common/clock.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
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

struct Wake {
  std::int64_t deadline_ns;
  std::int64_t wake_ns;
  std::int64_t done_ns;
  std::uint64_t expirations;
};

struct LatenessHeader {
  char magic[8];
  std::atomic<std::uint64_t> count;
  std::uint64_t capacity;
  std::uint64_t period_ns;
  std::int64_t real_minus_mono_ns;
};
static_assert(sizeof(LatenessHeader) == 40);
static_assert(sizeof(Wake) == 32);

/// The --lateness-file mapping (nullptr header: none).
struct LatenessFile {
  LatenessHeader* header = nullptr;
  Wake* records = nullptr;

  bool open(const std::string& path, std::size_t capacity, std::int64_t period_ns,
            std::int64_t real_minus_mono) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return false;
    const std::size_t size = sizeof(LatenessHeader) + capacity * sizeof(Wake);
    if (::ftruncate(fd, static_cast<off_t>(size)) != 0) {
      ::close(fd);
      return false;
    }
    void* m = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    ::close(fd);
    if (m == MAP_FAILED) return false;
    header = ::new (m) LatenessHeader{};
    std::memcpy(header->magic, "AGWLATE2", 8);
    header->capacity = capacity;
    header->period_ns = static_cast<std::uint64_t>(period_ns);
    header->real_minus_mono_ns = real_minus_mono;
    records = reinterpret_cast<Wake*>(static_cast<char*>(m) + sizeof(LatenessHeader));
    return true;
  }
  void add(const Wake& w) noexcept {
    if (header == nullptr) return;
    const std::uint64_t n = header->count.load(std::memory_order_relaxed);
    if (n >= header->capacity) return;
    records[n] = w;
    header->count.store(n + 1, std::memory_order_release);
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Bare periodic CAN sender (timerfd + CAN_RAW), prints a JSON summary"};
  std::string iface = "vcan0";
  std::string id_text = "0x100";
  std::int64_t period_us = 1000;
  std::int64_t count = 1000;
  std::string stamp = "write";
  std::string lateness_path;
  std::size_t max_records = 1'000'000;
  int fifo = 0;
  bool no_send = false;
  app.add_option("--iface", iface, "CAN interface");
  app.add_flag("--no-send", no_send, "only wake and read the clock (a scheduling reference)");
  app.add_option("--id", id_text, "CAN id (hex with 0x, or decimal)");
  app.add_option("--period-us", period_us, "period in microseconds")->check(CLI::PositiveNumber);
  app.add_option("--count", count, "frames to send (0: until SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--stamp", stamp, "time in data[4..7]: write (the wake-up, default) or deadline")
      ->check(CLI::IsMember({"write", "deadline"}));
  app.add_option("--lateness-file", lateness_path, "every wake-up, in a memory-mapped file");
  app.add_option("--max-records", max_records, "wake-ups kept (statistics, --lateness-file)");
  app.add_option("--sched-fifo", fifo, "SCHED_FIFO priority (0: leave the policy)")
      ->check(CLI::Range(0, 99));
  CLI11_PARSE(app, argc, argv);
  const auto can_id = static_cast<canid_t>(std::stoul(id_text, nullptr, 0));

  struct sigaction sa {};
  sa.sa_handler = on_signal;  // no SA_RESTART: a blocked read returns EINTR
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);

  std::string policy = "other";
  if (fifo > 0) {
    sched_param p{};
    p.sched_priority = fifo;
    policy = ::sched_setscheduler(0, SCHED_FIFO, &p) == 0
                 ? fmt::format("fifo {}", fifo)
                 : fmt::format("other (SCHED_FIFO {}: {})", fifo, std::strerror(errno));
  }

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
  // CLOCK_REALTIME − CLOCK_MONOTONIC: a realtime read between two monotonic ones, the
  // narrowest of five brackets (a preemption in between would skew every stamp).
  std::int64_t real_minus_mono = 0, best = INT64_MAX;
  for (int i = 0; i < 5; ++i) {
    const std::int64_t a = agw::common::monotonic_ns();
    const std::int64_t r = agw::common::realtime_ns();
    const std::int64_t b = agw::common::monotonic_ns();
    if (b - a < best) {
      best = b - a;
      real_minus_mono = r - (a + (b - a) / 2);
    }
  }
  const std::int64_t mono0 = agw::common::monotonic_ns();
  const std::int64_t start = mono0 + 10 * period_ns;
  LatenessFile lateness;
  if (!lateness_path.empty() &&
      !lateness.open(lateness_path, max_records, period_ns, real_minus_mono)) {
    fmt::print(stderr, "{}: {}\n", lateness_path, std::strerror(errno));
    return 2;
  }
  itimerspec spec{to_timespec(period_ns), to_timespec(start)};
  if (::timerfd_settime(timer, TFD_TIMER_ABSTIME, &spec, nullptr) < 0) {
    fmt::print(stderr, "timerfd_settime: {}\n", std::strerror(errno));
    return 2;
  }

  std::vector<Wake> wakes;
  wakes.reserve(count > 0 ? std::min(static_cast<std::size_t>(count), max_records) : max_records);
  std::map<std::string, std::int64_t> write_errors;
  std::int64_t missed = 0;
  std::int64_t sent = 0;
  std::uint64_t syscalls = 0;
  std::int64_t tick = 0;  // expirations so far: the latest deadline is start + (tick − 1)·period
  for (std::int64_t seq = 0; (count == 0 || seq < count) && !g_stop;) {
    std::uint64_t expirations = 0;
    ++syscalls;
    if (::read(timer, &expirations, sizeof expirations) != sizeof expirations) {
      if (errno == EINTR) continue;
      fmt::print(stderr, "read timerfd: {}\n", std::strerror(errno));
      return 2;
    }
    tick += static_cast<std::int64_t>(expirations);
    missed += static_cast<std::int64_t>(expirations) - 1;
    const std::int64_t deadline = start + (tick - 1) * period_ns;
    // The frame: sequence number and a time — the deadline (computed, no clock read: the
    // write follows the wake-up directly, the clock is read after it) or the wake-up.
    can_frame frame{};
    frame.can_id = can_id;
    frame.len = 8;
    const bool stamp_deadline = stamp == "deadline" || no_send;
    std::int64_t woke = 0;
    if (!stamp_deadline) {
      woke = agw::common::monotonic_ns();
      ++syscalls;
    }
    const auto s = static_cast<std::uint32_t>(seq);
    const std::int64_t stamp_ns = (stamp_deadline ? deadline : woke) + real_minus_mono;
    const auto t = static_cast<std::uint32_t>(stamp_ns / 1000);
    for (int i = 0; i < 4; ++i) {
      frame.data[i] = static_cast<std::uint8_t>(s >> (8 * i));
      frame.data[4 + i] = static_cast<std::uint8_t>(t >> (8 * i));
    }
    if (!no_send) {
      ++syscalls;
      if (::write(sock, &frame, sizeof frame) == static_cast<ssize_t>(sizeof frame)) {
        ++sent;
      } else {
        ++write_errors[std::strerror(errno)];
      }
    }
    if (stamp_deadline) {
      woke = agw::common::monotonic_ns();  // after the write (--no-send: the wake-up)
      ++syscalls;
    }
    const std::int64_t done = woke;
    if (wakes.size() < wakes.capacity()) wakes.push_back({deadline, woke, done, expirations});
    lateness.add({deadline, woke, done, expirations});
    ++seq;
  }

  std::vector<double> lateness_us;
  lateness_us.reserve(wakes.size());
  for (const Wake& w : wakes)
    lateness_us.push_back(static_cast<double>(w.wake_ns - w.deadline_ns) / 1e3);
  std::string errors;
  for (const auto& [what, n] : write_errors) {
    errors += fmt::format("{}\"{}\": {}", errors.empty() ? "" : ", ", what, n);
  }
  fmt::print(
      "{{\"period_us\": {}, \"count\": {}, \"sent\": {}, \"missed_periods\": {}, "
      "\"write_errors\": {{{}}}, \"wake_late_us\": {{\"p50\": {:.1f}, \"p99\": {:.1f}, "
      "\"max\": {:.1f}}}, \"syscalls\": {}, \"policy\": \"{}\", \"real_minus_mono_ns\": {}}}\n",
      period_us, count, sent, missed, errors, percentile(lateness_us, 0.5),
      percentile(lateness_us, 0.99),
      lateness_us.empty() ? 0.0 : *std::max_element(lateness_us.begin(), lateness_us.end()),
      syscalls, policy, real_minus_mono);
  ::close(timer);
  ::close(sock);
  return write_errors.empty() ? 0 : 1;
}
