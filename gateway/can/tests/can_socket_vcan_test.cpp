// CanSocket, InterfaceMonitor and CanProbe on real vcan interfaces. Run through
// scripts/vcan-run (host vcan or a user-mode Linux guest); needs CAP_NET_ADMIN to create
// interfaces and qdiscs. Each test creates its own interface (agwtN) and removes it.
//
// The link tests measure the time from `ip link set … up` (or re-add) returning to the first
// frame of the gateway socket arriving at the probe, and require < 1 s (the gateway must resume
// sending within 1 s of its interface's return). The figures are printed and recorded as test
// properties.
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <expected>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "calib/tests/counting_new.hpp"
#include "gateway/can/can_error.hpp"
#include "gateway/can/can_probe.hpp"
#include "gateway/can/can_socket.hpp"
#include "gateway/can/interface_monitor.hpp"
#include "gateway/can/tests/test_frames.hpp"
#include "gateway/loop/event_loop.hpp"

namespace agw::gateway::can {
namespace {

using SteadyClock = std::chrono::steady_clock;

using namespace std::chrono_literals;
using loop::EventLoop;
/// Runs a command line (words separated by single spaces, no shell syntax) with its output
/// discarded; returns its exit status (-1 if it could not run). posix_spawn, not system():
/// one exec instead of two, which matters in the user-mode Linux guest.
int sh(const std::string& cmd) {
  const auto t0 = SteadyClock::now();
  std::vector<std::string> words;
  for (std::size_t at = 0; at <= cmd.size();) {
    const std::size_t sp = std::min(cmd.find(' ', at), cmd.size());
    if (sp > at) words.push_back(cmd.substr(at, sp - at));
    at = sp + 1;
  }
  std::vector<char*> argv;
  for (auto& w : words)
    argv.push_back(w.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  int rc = -1;
  if (posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ) == 0) {
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  posix_spawn_file_actions_destroy(&fa);
  if (std::getenv("AGW_TRACE_SH")) {
    std::printf("[ sh %.1f ms ] %s -> %d\n",
                std::chrono::duration<double, std::milli>(SteadyClock::now() - t0).count(),
                cmd.c_str(), rc);
  }
  return rc;
}

double ms_since(SteadyClock::time_point t0, SteadyClock::time_point t1) {
  return std::chrono::duration<double, std::milli>(t1 - t0).count();
}

/// A vcan interface of this test, created up and removed at the end.
class VcanInterface {
 public:
  explicit VcanInterface(std::string name) : name_(std::move(name)) {
    if (exists(name_)) sh("ip link del dev " + name_);  // left over from a crashed run
    ok_ = sh("ip link add dev " + name_ + " type vcan") == 0 &&
          sh("ip link set dev " + name_ + " up") == 0;
  }
  ~VcanInterface() {
    if (exists(name_)) sh("ip link del dev " + name_);
  }
  /// Without SIOCGIFINDEX: as root, a lookup of a missing name makes the kernel try to load a
  /// module of that name, which takes seconds in the guest.
  static bool exists(const std::string& name) { return query_link(name).has_value(); }
  VcanInterface(const VcanInterface&) = delete;
  VcanInterface& operator=(const VcanInterface&) = delete;
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] int run(const std::string& ip_args) const {
    return sh(fmt::format("ip link {}", fmt::format(fmt::runtime(ip_args), name_)));
  }

 private:
  std::string name_;
  bool ok_ = false;
};

#define REQUIRE_VCAN(iface)                                                                 \
  ASSERT_TRUE((iface).ok()) << "cannot create vcan interface " << (iface).name()            \
                            << " (needs the vcan module and CAP_NET_ADMIN): run this test " \
                               "through scripts/vcan-run"

using test::data_frame;

protocol::CanFrame counter_frame(std::uint32_t id, std::uint32_t n) {
  protocol::CanFrame f = data_frame(id, {0, 0, 0, 0});
  std::memcpy(f.data.data(), &n, sizeof n);
  return f;
}

CanSocket open_or_fail(const std::string& iface, const CanSocketOptions& o = {}) {
  auto s = CanSocket::open(iface, o);
  EXPECT_TRUE(s) << "open " << iface << ": " << s.error().message();
  return s ? std::move(*s) : CanSocket{};
}

CanProbe probe_or_fail(const std::string& iface, bool fd = false) {
  auto p = CanProbe::open(iface, fd);
  EXPECT_TRUE(p) << "probe " << iface << ": " << p.error().message();
  return p ? std::move(*p) : CanProbe{};
}

/// A receive() that delivered a frame (not: nothing to read, time-out, or an error consumed).
bool got_frame(const std::expected<bool, std::error_code>& r) {
  return r && *r;
}

/// got_frame() as a gtest assertion that names the error or the time-out.
::testing::AssertionResult received(const std::expected<bool, std::error_code>& r) {
  if (!r) return ::testing::AssertionFailure() << r.error().message();
  if (!*r) return ::testing::AssertionFailure() << "nothing received (time-out)";
  return ::testing::AssertionSuccess();
}

/// Reads what is queued on `s` right now (no waiting).
std::vector<protocol::CanFrame> read_all(CanSocket& s) {
  std::vector<protocol::CanFrame> out;
  protocol::CanFrame f;
  RxMetadata meta;
  for (int guard = 0; guard < 100000; ++guard) {
    const auto r = s.receive(f, meta);
    if (got_frame(r)) {
      out.push_back(f);
    } else if (r) {
      break;
    }
  }
  return out;
}

// ---- basic I/O ------------------------------------------------------------------------------

TEST(CanSocketVcan, SendAndReceiveWithKernelTimestamps) {
  VcanInterface vc("agwt0");
  REQUIRE_VCAN(vc);
  CanSocket gw = open_or_fail(vc.name());
  CanProbe probe = probe_or_fail(vc.name());
  ASSERT_EQ(gw.link_state(), LinkState::kUp);
  EXPECT_EQ(gw.ifindex(), static_cast<int>(if_nametoindex(vc.name().c_str())));

  protocol::CanFrame rtr = data_frame(0x321, {});
  rtr.remote = true;
  rtr.len = 2;
  const std::vector<protocol::CanFrame> frames = {data_frame(0x190, {1, 2, 3, 4, 5, 6, 7, 8}),
                                                  data_frame(0x18DAF110, {0xAA, 0x55}, true), rtr,
                                                  data_frame(0x000, {})};
  for (const auto& f : frames) {
    const auto before = std::chrono::system_clock::now();
    ASSERT_EQ(send_result(gw.send(f)), SendResult::kSent);
    protocol::CanFrame got;
    KernelTime t;
    ASSERT_TRUE(received(probe.receive(got, t, 1s)));
    const auto after = std::chrono::system_clock::now();
    EXPECT_EQ(got, f);
    // The kernel stamps with CLOCK_REALTIME at reception: between send and our return.
    EXPECT_GE(t, std::chrono::time_point_cast<std::chrono::nanoseconds>(before));
    EXPECT_LE(t, std::chrono::time_point_cast<std::chrono::nanoseconds>(after));
  }
  EXPECT_EQ(gw.counters().tx_frames, frames.size());
  EXPECT_EQ(probe.socket().counters().rx_frames, frames.size());
  EXPECT_EQ(probe.socket().counters().rx_no_timestamp, 0u);

  // And the other way round, through the gateway socket's own receive path.
  ASSERT_FALSE(probe.send(data_frame(0x6F0, {0x11})));
  std::vector<protocol::CanFrame> got;
  for (int i = 0; i < 100 && got.empty(); ++i) {
    got = read_all(gw);
    if (got.empty()) std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], data_frame(0x6F0, {0x11}));
  EXPECT_EQ(gw.counters().rx_frames, 1u);
  EXPECT_EQ(gw.counters().rx_no_timestamp, 0u);
}

TEST(CanSocketVcan, CanFdFramesOnlyWhereEnabled) {
  VcanInterface vc("agwt1");
  REQUIRE_VCAN(vc);
  CanSocketOptions fd_opts;
  fd_opts.fd_frames = true;
  CanSocket gw = open_or_fail(vc.name(), fd_opts);
  CanProbe fd_probe = probe_or_fail(vc.name(), true);
  CanProbe classic_probe = probe_or_fail(vc.name(), false);
  CanSocket classic = open_or_fail(vc.name());

  protocol::CanFrame fd;
  fd.fd = true;
  fd.id = 0x7A0;
  fd.fd_flags = protocol::kFdFlagBrs;
  fd.len = 64;
  for (std::size_t i = 0; i < 64; ++i)
    fd.data[i] = static_cast<std::uint8_t>(0xC0 + i);

  const auto refused = classic.send(fd);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().result, SendResult::kInvalidFrame);
  EXPECT_EQ(refused.error().code, CanErrc::kFdNotEnabled);
  EXPECT_EQ(classic.counters().tx_invalid, 1u);

  ASSERT_EQ(send_result(gw.send(fd)), SendResult::kSent);
  const protocol::CanFrame sentinel = data_frame(0x7A1, {1});
  ASSERT_EQ(send_result(gw.send(sentinel)), SendResult::kSent);
  protocol::CanFrame got;
  KernelTime t;
  ASSERT_TRUE(received(fd_probe.receive(got, t, 1s)));
  EXPECT_EQ(got, fd);
  ASSERT_TRUE(received(fd_probe.receive(got, t, 1s)));
  EXPECT_EQ(got, sentinel);
  // A socket without CAN_RAW_FD_FRAMES never sees the FD frame: its first frame is the sentinel.
  ASSERT_TRUE(received(classic_probe.receive(got, t, 1s)));
  EXPECT_EQ(got, sentinel);
}

TEST(CanSocketVcan, FilterPassesOnlyTheCommandId) {
  VcanInterface vc("agwt2");
  REQUIRE_VCAN(vc);
  const CanFilter filters[] = {CanFilter::exact(0x6F0)};
  CanSocketOptions o;
  o.filters = filters;
  CanSocket gw = open_or_fail(vc.name(), o);
  CanProbe probe = probe_or_fail(vc.name());

  protocol::CanFrame rtr = data_frame(0x6F0, {});
  rtr.remote = true;
  rtr.len = 8;
  ASSERT_FALSE(probe.send(data_frame(0x6F1, {1})));
  ASSERT_FALSE(probe.send(data_frame(0x6F0, {2}, true))) << "same low bits, 29-bit";
  ASSERT_FALSE(probe.send(rtr));
  ASSERT_FALSE(probe.send(data_frame(0x2F0, {3})));
  ASSERT_FALSE(probe.send(data_frame(0x6F0, {4})));  // the only one that passes, sent last

  // Frames are queued in order: once the last one is there, every earlier one that passed
  // would be in front of it.
  std::vector<protocol::CanFrame> got;
  for (int i = 0; i < 1000 && got.empty(); ++i) {
    got = read_all(gw);
    if (got.empty()) std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], data_frame(0x6F0, {4}));
}

TEST(CanSocketVcan, ErrorFramesDriveTheErrorState) {
  VcanInterface vc("agwt3");
  REQUIRE_VCAN(vc);
  CanSocket gw = open_or_fail(vc.name());
  CanSocketOptions quiet;
  quiet.error_mask = 0;
  CanSocket no_errors = open_or_fail(vc.name(), quiet);
  CanProbe probe = probe_or_fail(vc.name());

  // On vcan, an error frame written by a raw socket is delivered to the other sockets as an
  // error frame (CAN_ERR_FLAG set), subject to their CAN_RAW_ERR_FILTER.
  struct Step {
    CanErrorFrame e;
    CanErrorState expect;
  };
  const auto ctrl = [](std::uint8_t bits) {
    CanErrorFrame e;
    e.classes = CAN_ERR_CRTL;
    e.controller = bits;
    return e;
  };
  CanErrorFrame busoff;
  busoff.classes = CAN_ERR_BUSOFF;
  CanErrorFrame restarted;
  restarted.classes = CAN_ERR_RESTARTED;
  CanErrorFrame prot;
  prot.classes = CAN_ERR_PROT | CAN_ERR_BUSERROR | CAN_ERR_CNT;
  prot.protocol = CAN_ERR_PROT_STUFF;
  prot.tx_errors = 100;
  const Step steps[] = {
      {ctrl(CAN_ERR_CRTL_TX_WARNING), CanErrorState::kErrorWarning},
      {prot, CanErrorState::kErrorWarning},
      {ctrl(CAN_ERR_CRTL_TX_PASSIVE), CanErrorState::kErrorPassive},
      {busoff, CanErrorState::kBusOff},
      {restarted, CanErrorState::kErrorActive},
  };
  for (const Step& s : steps) {
    ASSERT_FALSE(probe.send(encode_error_frame(s.e)));
    std::vector<protocol::CanFrame> got;
    for (int i = 0; i < 1000 && got.empty(); ++i) {
      got = read_all(gw);
      if (got.empty()) std::this_thread::sleep_for(1ms);
    }
    ASSERT_EQ(got.size(), 1u);
    ASSERT_TRUE(got[0].error);
    const auto decoded = decode_error_frame(got[0]);
    ASSERT_TRUE(decoded);
    EXPECT_EQ(*decoded, s.e);
    EXPECT_EQ(gw.error_state(), s.expect) << fmt::format("after '{}'", *decoded);
  }
  const CanCounters& c = gw.counters();
  EXPECT_EQ(c.rx_error_frames, 5u);
  EXPECT_EQ(c.rx_frames, 0u);
  EXPECT_EQ(c.errors.bus_off, 1u);
  EXPECT_EQ(c.errors.restarted, 1u);
  EXPECT_EQ(c.errors.protocol, 1u);
  EXPECT_EQ(c.errors.state_changes, 4u);
  EXPECT_EQ(gw.error_tracker().take_worst_state(), CanErrorState::kBusOff);

  // error_mask = 0: none of them, only the data sentinel.
  ASSERT_FALSE(probe.send(data_frame(0x100, {9})));
  std::vector<protocol::CanFrame> got;
  for (int i = 0; i < 1000 && got.empty(); ++i) {
    got = read_all(no_errors);
    if (got.empty()) std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_FALSE(got[0].error);
  EXPECT_EQ(no_errors.counters().rx_error_frames, 0u);
}

TEST(CanSocketVcan, ReceiveOverflowIsCountedThroughSoRxqOvfl) {
  VcanInterface vc("agwt4");
  REQUIRE_VCAN(vc);
  CanSocketOptions o;
  o.receive_buffer = 1;  // kernel minimum: a few frames fit
  CanSocket gw = open_or_fail(vc.name(), o);
  CanProbe probe = probe_or_fail(vc.name());
  constexpr std::uint32_t kSent = 500;
  for (std::uint32_t i = 0; i < kSent; ++i)
    ASSERT_FALSE(probe.send(counter_frame(0x200, i)));
  const std::size_t first = read_all(gw).size();
  // The drop count travels with each queued frame: a frame after the burst carries the total.
  ASSERT_FALSE(probe.send(counter_frame(0x201, 0)));
  std::size_t sentinel = 0;
  for (int i = 0; i < 1000 && sentinel == 0; ++i) {
    sentinel = read_all(gw).size();
    if (sentinel == 0) std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(sentinel, 1u);
  const CanCounters& c = gw.counters();
  EXPECT_GT(c.rx_overflow, 0u) << "a minimal receive buffer must overflow with " << kSent;
  EXPECT_EQ(first + c.rx_overflow, kSent) << "every frame is either received or counted";
  std::printf("[ measured ] rx buffer minimum: %zu of %u received, %llu counted as dropped\n",
              first, kSent, static_cast<unsigned long long>(c.rx_overflow));
}

TEST(CanSocketVcan, NotACanInterfaceOrMissingOneFailsOpen) {
  const auto lo = CanSocket::open("lo", {});
  ASSERT_FALSE(lo);
  EXPECT_EQ(lo.error(), std::errc::no_such_device) << lo.error().message();
  const auto missing = CanSocket::open("agwnone", {});
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error(), std::errc::no_such_device) << missing.error().message();
}

// ---- back-pressure --------------------------------------------------------------------------

TEST(CanSocketVcan, FullQueueIsCountedDroppedAndFlaggedOnce) {
  VcanInterface vc("agwt5");
  REQUIRE_VCAN(vc);
  // vcan has no queue (noqueue qdisc, its xmit never blocks): a slow token bucket with a tiny
  // limit makes the qdisc refuse frames → ENOBUFS for the sender.
  ASSERT_EQ(sh("tc qdisc add dev " + vc.name() + " root tbf rate 100kbit burst 100 limit 100"), 0)
      << "tc/sch_tbf unavailable";
  CanSocket gw = open_or_fail(vc.name());
  int sent = 0, full = 0, other = 0;
  std::error_code last_ec;
  for (std::uint32_t i = 0; i < 200; ++i) {
    const auto r = gw.send(counter_frame(0x190, i));
    switch (send_result(r)) {
      case SendResult::kSent:
        ++sent;
        break;
      case SendResult::kQueueFull:
        ++full;
        last_ec = r.error().code;
        break;
      default:
        ++other;
    }
  }
  EXPECT_GT(sent, 0);
  EXPECT_GT(full, 0);
  EXPECT_EQ(other, 0);
  EXPECT_EQ(last_ec, std::errc::no_buffer_space) << last_ec.message();
  EXPECT_EQ(gw.counters().tx_overflow, static_cast<std::uint64_t>(full));
  EXPECT_EQ(gw.counters().tx_frames, static_cast<std::uint64_t>(sent));
  EXPECT_TRUE(gw.take_tx_overflow());
  EXPECT_FALSE(gw.take_tx_overflow()) << "the flag is 'since the last report'";
  std::printf("[ measured ] tbf limit 100 B: %d of 200 sent, %d ENOBUFS\n", sent, full);

  // A small send buffer (lely-core style) gives EAGAIN instead; same accounting.
  CanSocketOptions small;
  small.send_buffer = 1;
  CanSocket gw2 = open_or_fail(vc.name(), small);
  ASSERT_EQ(sh("tc qdisc change dev " + vc.name() + " root tbf rate 8kbit burst 100 limit 100000"),
            0);
  int full2 = 0;
  std::error_code ec2;
  for (std::uint32_t i = 0; i < 200; ++i) {
    const auto r = gw2.send(counter_frame(0x191, i));
    if (send_result(r) == SendResult::kQueueFull) {
      ++full2;
      ec2 = r.error().code;
    }
  }
  EXPECT_GT(full2, 0);
  EXPECT_EQ(ec2, std::errc::resource_unavailable_try_again) << ec2.message();
  EXPECT_EQ(gw2.counters().tx_overflow, static_cast<std::uint64_t>(full2));

  // Queue gone: frames flow again, nothing else changed.
  ASSERT_EQ(sh("tc qdisc del dev " + vc.name() + " root"), 0);
  std::this_thread::sleep_for(50ms);
  CanSocket gw3 = open_or_fail(vc.name());
  EXPECT_EQ(send_result(gw3.send(counter_frame(0x192, 0))), SendResult::kSent);
  EXPECT_EQ(gw.link_state(), LinkState::kUp);
}

TEST(CanSocketVcan, FullQueueDoesNotSpinTheLoop) {
  VcanInterface vc("agwt6");
  REQUIRE_VCAN(vc);
  ASSERT_EQ(sh("tc qdisc add dev " + vc.name() + " root tbf rate 10kbit burst 100 limit 100"), 0);
  auto created = EventLoop::create();
  ASSERT_TRUE(created) << created.error().message();
  EventLoop& loop = **created;
  CanSocket gw = open_or_fail(vc.name());
  std::uint64_t ticks = 0, full = 0;
  ASSERT_TRUE(loop.add_fd(gw.fd(), EPOLLIN, [&](std::uint32_t) { (void)read_all(gw); }));
  ASSERT_TRUE(loop.add_periodic(1ms, [&](std::uint64_t) {
    for (int i = 0; i < 10; ++i)
      full += send_result(gw.send(counter_frame(0x190, 0))) == SendResult::kQueueFull;
    if (++ticks == 100) loop.stop();
  }));
  ASSERT_FALSE(loop.run());
  EXPECT_GT(full, 500u) << "the bucket lets ≈ 1 frame per 13 ms through";
  // Every wake-up is a timer tick (the socket never becomes readable: nobody sends to us).
  EXPECT_EQ(loop.counters().wakeups, ticks) << "a full queue must not wake the loop";
  EXPECT_EQ(loop.counters().fd_events, 0u);
}

// ---- link down / up / removal, driven through the event loop -------------------------------

/// The daemon's arrangement: loop + InterfaceMonitor + gateway socket sending a counter on a
/// 2 ms timer, and a probe on the same interface receiving it.
class LinkRig {
 public:
  explicit LinkRig(const std::string& iface) {
    // Each step keeps its error in ec_ and the rest is skipped (the tests assert ec_ first).
    const auto ok = [this](auto&& r) {
      if (!r) ec_ = r.error();
      return r.has_value();
    };
    auto loop = EventLoop::create();
    if (!ok(loop)) return;
    loop_ = std::move(*loop);
    auto monitor = InterfaceMonitor::open();
    if (!ok(monitor)) return;
    monitor_ = std::move(*monitor);
    auto gw = CanSocket::open(iface, {});
    if (!ok(gw)) return;
    gw_ = std::move(*gw);
    auto probe = CanProbe::open(iface);
    if (!ok(probe)) return;
    probe_ = std::move(*probe);
    if (!ok(loop_->add_fd(monitor_.fd(), EPOLLIN, [this](std::uint32_t) { on_monitor(); }))) return;
    if (!ok(loop_->add_fd(gw_.fd(), EPOLLIN, [this](std::uint32_t) {
          (void)read_all(gw_);
          note_state();
        })))
      return;
    if (!ok(loop_->add_fd(probe_.socket().fd(), EPOLLIN, [this](std::uint32_t) { on_probe(); })))
      return;
    const auto tick = loop_->add_periodic(2ms, [this](std::uint64_t) { on_tick(); });
    if (!ok(tick)) return;
    tick_ = *tick;
    // Generous: the loop also runs the `ip` commands, which take 0.3–2 s each in a loaded guest.
    (void)ok(loop_->add_oneshot(60s, [this](std::uint64_t) {
      timed_out_ = true;
      loop_->stop();
    }));
  }

  std::error_code ec_;
  std::unique_ptr<EventLoop> loop_;
  InterfaceMonitor monitor_;
  CanSocket gw_;
  CanProbe probe_;
  loop::EntryId tick_;
  bool timed_out_ = false;

  std::uint32_t next_ = 0;      // counter of the next frame to send
  std::uint64_t received_ = 0;  // frames of the gateway seen by the probe
  std::uint64_t sent_ok_ = 0;
  std::uint64_t sent_down_ = 0;
  std::vector<LinkState> transitions_;  // gateway link states after each change (from up)
  // The scenario: called on every tick with the tick number; returns false to stop sending.
  std::function<void(std::uint64_t tick)> script_;
  std::uint64_t tick_count_ = 0;
  SteadyClock::time_point restored_{};     // when the interface came back (ip returned)
  SteadyClock::time_point first_after_{};  // first frame at the probe after that
  std::uint64_t after_restore_ = 0;

  /// The 1 s requirement on the time from the interface's return (`after`: the ip commands that
  /// returned it) to the probe's first frame; the figure is printed and recorded as `property`.
  void expect_resumed_within_1s(const char* what, const char* after, const char* property) const {
    const double resume_ms = ms_since(restored_, first_after_);
    EXPECT_LT(resume_ms, 1000.0) << "the gateway must resume within 1 s of " << after;
    std::printf("[ measured ] %s: resume %.2f ms after %s returned; %llu frames dropped\n", what,
                resume_ms, after, static_cast<unsigned long long>(gw_.counters().tx_link_down));
    ::testing::Test::RecordProperty(property, fmt::format("{:.2f}", resume_ms));
  }

  /// State and counters of both ends, for failure messages.
  [[nodiscard]] std::string describe() const {
    const auto one = [](const char* who, const CanSocket& s) {
      const CanCounters& c = s.counters();
      return fmt::format(
          "{}: {} ifindex {} tx {} tx_link_down {} tx_errors {} rx {} link_down {} absent {} "
          "up {} rebinds {} rebind_failures {} link_queries {}",
          who, to_string(s.link_state()), s.ifindex(), c.tx_frames, c.tx_link_down, c.tx_errors,
          c.rx_frames, c.link_down, c.link_absent, c.link_up, c.rebinds, c.rebind_failures,
          c.link_queries);
    };
    return fmt::format("{}; {}; probe saw {} frames, {} after restore; monitor events {}",
                       one("gateway", gw_), one("probe", probe_.socket()), received_,
                       after_restore_, monitor_.counters().link_events);
  }

 private:
  void on_monitor() {
    auto handle = [this](const LinkEvent& e) {
      gw_.on_link_event(e);
      probe_.socket().on_link_event(e);
    };
    (void)monitor_.drain(handle);
    note_state();
  }
  void note_state() {
    if (transitions_.empty() ? gw_.link_state() != LinkState::kUp
                             : transitions_.back() != gw_.link_state()) {
      transitions_.push_back(gw_.link_state());
    }
  }
  void on_probe() {
    protocol::CanFrame f;
    RxMetadata meta;
    for (int guard = 0; guard < 1000; ++guard) {
      const auto r = probe_.socket().receive(f, meta);
      if (!got_frame(r)) {
        if (r) break;
        continue;
      }
      if (f.error || f.id != 0x190) continue;
      ++received_;
      if (restored_ != SteadyClock::time_point{}) {
        if (after_restore_++ == 0) first_after_ = SteadyClock::now();
      }
    }
  }
  void on_tick() {
    ++tick_count_;
    const SendResult r = send_result(gw_.send(counter_frame(0x190, next_++)));
    if (r == SendResult::kSent) ++sent_ok_;
    if (r == SendResult::kLinkDown) ++sent_down_;
    note_state();
    if (script_) script_(tick_count_);
  }
};

TEST(CanSocketVcan, LinkDownThenUpResumesWithinOneSecond) {
  VcanInterface vc("agwt7");
  REQUIRE_VCAN(vc);
  LinkRig rig(vc.name());
  ASSERT_FALSE(rig.ec_) << rig.ec_.message();
  const int index_before = rig.gw_.ifindex();
  const std::uint64_t queries_before = rig.gw_.counters().link_queries;
  std::uint64_t down_at = 0;
  std::uint64_t down_ticks_seen = 0;
  rig.script_ = [&](std::uint64_t tick) {
    if (tick == 20) {
      ASSERT_EQ(vc.run("set dev {} down"), 0);
      down_at = tick;
    }
    if (down_at != 0 && rig.restored_ == SteadyClock::time_point{}) {
      if (rig.gw_.link_state() == LinkState::kDown) ++down_ticks_seen;
      if (down_ticks_seen == 20) {
        ASSERT_EQ(vc.run("set dev {} up"), 0);
        rig.restored_ = SteadyClock::now();
      }
    }
    if (rig.after_restore_ >= 20) rig.loop_->stop();
  };
  ASSERT_FALSE(rig.loop_->run());
  ASSERT_FALSE(rig.timed_out_) << "no resume within 60 s; " << rig.describe();
  const CanCounters& c = rig.gw_.counters();
  EXPECT_EQ(rig.gw_.link_state(), LinkState::kUp);
  EXPECT_EQ(c.link_down, 1u);
  EXPECT_EQ(c.link_up, 1u);
  EXPECT_EQ(c.rebinds, 0u) << "down/up keeps the binding";
  EXPECT_EQ(rig.gw_.ifindex(), index_before);
  EXPECT_EQ(c.link_queries, queries_before)
      << "up/down is taken from the monitor's events: no RTM_GETLINK (rtnl lock) on the loop";
  EXPECT_GE(c.tx_link_down, 19u) << "frames while down are dropped and counted";
  ASSERT_GE(rig.transitions_.size(), 2u);
  EXPECT_EQ(rig.transitions_.front(), LinkState::kDown);
  EXPECT_EQ(rig.transitions_.back(), LinkState::kUp);
  rig.expect_resumed_within_1s("down/up", "`ip link set up`", "resume_ms_down_up");
}

TEST(CanSocketVcan, InterfaceRemovedAndReAddedIsReBound) {
  VcanInterface vc("agwt8");
  REQUIRE_VCAN(vc);
  LinkRig rig(vc.name());
  ASSERT_FALSE(rig.ec_) << rig.ec_.message();
  const int index_before = rig.gw_.ifindex();
  bool deleted = false;
  std::uint64_t absent_ticks = 0;
  rig.script_ = [&](std::uint64_t tick) {
    if (tick == 20) {
      ASSERT_EQ(vc.run("del dev {}"), 0);
      deleted = true;
    }
    if (deleted && rig.restored_ == SteadyClock::time_point{}) {
      if (rig.gw_.link_state() == LinkState::kAbsent) ++absent_ticks;
      if (absent_ticks == 20) {
        ASSERT_EQ(vc.run("add dev {} type vcan"), 0);
        ASSERT_EQ(vc.run("set dev {} up"), 0);
        rig.restored_ = SteadyClock::now();
      }
    }
    if (rig.after_restore_ >= 20) rig.loop_->stop();
  };
  ASSERT_FALSE(rig.loop_->run());
  ASSERT_FALSE(rig.timed_out_) << "no resume within 60 s; " << rig.describe();
  const CanCounters& c = rig.gw_.counters();
  EXPECT_EQ(rig.gw_.link_state(), LinkState::kUp);
  EXPECT_EQ(c.link_absent, 1u);
  EXPECT_EQ(c.rebinds, 1u);
  EXPECT_NE(rig.gw_.ifindex(), index_before) << "a new interface, a new index";
  EXPECT_EQ(rig.gw_.ifindex(), static_cast<int>(if_nametoindex(vc.name().c_str())));
  EXPECT_GE(c.tx_link_down, 19u);
  EXPECT_EQ(c.tx_errors, 0u);
  ASSERT_FALSE(rig.transitions_.empty());
  EXPECT_EQ(rig.transitions_.back(), LinkState::kUp);
  rig.expect_resumed_within_1s("del/add", "`ip link add` + `set up`", "resume_ms_del_add");
}

TEST(CanSocketVcan, FiltersAndErrorMaskSurviveReAdd) {
  VcanInterface vc("agwt11");
  REQUIRE_VCAN(vc);
  const CanFilter filters[] = {CanFilter::exact(0x6F0)};
  CanSocketOptions o;
  o.filters = filters;
  o.error_mask = CAN_ERR_BUSOFF;
  CanSocket gw = open_or_fail(vc.name(), o);
  // Removal: the kernel unbinds the socket and forgets its filter list.
  ASSERT_EQ(vc.run("del dev {}"), 0);
  ASSERT_EQ(vc.run("add dev {} type vcan"), 0);
  ASSERT_EQ(vc.run("set dev {} up"), 0);
  ASSERT_FALSE(gw.refresh_link());
  ASSERT_EQ(gw.link_state(), LinkState::kUp);
  EXPECT_EQ(gw.counters().rebinds, 1u);
  CanProbe probe = probe_or_fail(vc.name());
  CanErrorFrame passive;
  passive.classes = CAN_ERR_CRTL;
  passive.controller = CAN_ERR_CRTL_RX_PASSIVE;
  CanErrorFrame busoff;
  busoff.classes = CAN_ERR_BUSOFF;
  ASSERT_FALSE(probe.send(data_frame(0x6F1, {1})));
  ASSERT_FALSE(probe.send(encode_error_frame(passive)));  // not in the error mask
  ASSERT_FALSE(probe.send(data_frame(0x6F0, {2})));
  ASSERT_FALSE(probe.send(encode_error_frame(busoff)));
  std::vector<protocol::CanFrame> got;
  for (int i = 0; i < 1000 && got.size() < 2; ++i) {
    const auto more = read_all(gw);
    got.insert(got.end(), more.begin(), more.end());
    if (got.size() < 2) std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], data_frame(0x6F0, {2}));
  EXPECT_TRUE(got[1].error);
  EXPECT_EQ(gw.error_state(), CanErrorState::kBusOff);
}

TEST(CanSocketVcan, DownUpWithoutMonitorRecoversOnTheNextSend) {
  VcanInterface vc("agwt9");
  REQUIRE_VCAN(vc);
  CanSocket gw = open_or_fail(vc.name());
  ASSERT_EQ(vc.run("set dev {} down"), 0);
  const auto down = gw.send(data_frame(0x190, {1}));
  ASSERT_FALSE(down);
  EXPECT_EQ(down.error().result, SendResult::kLinkDown);
  EXPECT_EQ(down.error().code, std::errc::network_down) << down.error().code.message();
  EXPECT_EQ(gw.link_state(), LinkState::kDown);
  ASSERT_EQ(vc.run("set dev {} up"), 0);
  // The pending ENETDOWN may cost one frame; the binding itself survived.
  auto r = gw.send(data_frame(0x190, {2}));
  if (!r) r = gw.send(data_frame(0x190, {3}));
  EXPECT_TRUE(r) << r.error().code.message();
  EXPECT_EQ(gw.link_state(), LinkState::kUp);
  EXPECT_EQ(gw.counters().rebinds, 0u);
}

TEST(CanSocketVcan, AbsentAtStartBindsWhenTheInterfaceAppears) {
  const std::string name = "agwlate0";
  if (VcanInterface::exists(name)) sh("ip link del dev " + name);
  const auto strict = CanSocket::open(name, {});
  ASSERT_FALSE(strict);
  EXPECT_EQ(strict.error(), std::errc::no_such_device);

  CanSocketOptions o;
  o.allow_absent = true;
  CanSocket gw = open_or_fail(name, o);
  EXPECT_EQ(gw.link_state(), LinkState::kAbsent);
  EXPECT_EQ(send_result(gw.send(data_frame(0x190, {1}))), SendResult::kLinkDown);
  EXPECT_EQ(gw.counters().tx_link_down, 1u);

  auto opened = InterfaceMonitor::open();
  ASSERT_TRUE(opened) << opened.error().message();
  InterfaceMonitor monitor = std::move(*opened);
  VcanInterface vc(name);
  REQUIRE_VCAN(vc);
  auto feed = [&](const LinkEvent& e) { gw.on_link_event(e); };
  for (int i = 0; i < 1000 && gw.link_state() != LinkState::kUp; ++i) {
    ASSERT_FALSE(monitor.drain(feed));
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(gw.link_state(), LinkState::kUp);
  EXPECT_EQ(gw.counters().rebinds, 0u) << "the first bind is not a re-bind";
  EXPECT_GE(monitor.counters().link_events, 1u);
  CanProbe probe = probe_or_fail(name);
  ASSERT_EQ(send_result(gw.send(data_frame(0x190, {2}))), SendResult::kSent);
  protocol::CanFrame got;
  KernelTime t;
  ASSERT_TRUE(received(probe.receive(got, t, 1s)));
  EXPECT_EQ(got, data_frame(0x190, {2}));
}

TEST(CanSocketVcan, MonitorReportsAddUpDownRemove) {
  auto opened = InterfaceMonitor::open();
  ASSERT_TRUE(opened) << opened.error().message();
  InterfaceMonitor monitor = std::move(*opened);
  std::vector<LinkEvent> events;
  {
    VcanInterface vc("agwmon0");
    REQUIRE_VCAN(vc);
    ASSERT_EQ(vc.run("set dev {} down"), 0);
  }  // deleted here
  auto collect = [&](const LinkEvent& e) {
    if (e.name_view() == "agwmon0") events.push_back(e);
  };
  for (int i = 0; i < 200; ++i) {
    ASSERT_FALSE(monitor.drain(collect));
    if (!events.empty() && events.back().removed) break;
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_GE(events.size(), 3u);
  EXPECT_FALSE(events.front().removed);
  bool saw_up = false, saw_down_after_up = false;
  for (const LinkEvent& e : events) {
    if (e.removed) break;
    if (e.up) saw_up = true;
    if (saw_up && !e.up) saw_down_after_up = true;
  }
  EXPECT_TRUE(saw_up);
  EXPECT_TRUE(saw_down_after_up);
  EXPECT_TRUE(events.back().removed);
  EXPECT_GT(events.back().ifindex, 0);
}

// ---- no allocation per frame --------------------------------------------------------------

TEST(CanSocketVcan, SendAndReceiveDoNotAllocate) {
  VcanInterface vc("agwt10");
  REQUIRE_VCAN(vc);
  CanSocket gw = open_or_fail(vc.name());
  CanProbe probe = probe_or_fail(vc.name());
  protocol::CanFrame got;
  KernelTime t;
  RxMetadata meta;
  // Warm-up (first use of every path).
  ASSERT_EQ(send_result(gw.send(counter_frame(0x190, 0))), SendResult::kSent);
  ASSERT_TRUE(received(probe.receive(got, t, 1s)));
  ASSERT_FALSE(probe.send(counter_frame(0x6F0, 0)));
  for (int i = 0; i < 1000 && !got_frame(gw.receive(got, meta)); ++i)
    std::this_thread::sleep_for(1ms);

  std::uint64_t sent = 0, probe_rx = 0, gw_rx = 0;
  const std::uint64_t before = agw::test::new_calls();
  for (std::uint32_t i = 1; i <= 1000; ++i) {
    sent += send_result(gw.send(counter_frame(0x190, i))) == SendResult::kSent;
    probe_rx += got_frame(probe.receive(got, t, 1s));
    (void)probe.send(counter_frame(0x6F0, i));
    for (int k = 0; k < 1000; ++k) {
      if (got_frame(gw.receive(got, meta))) {
        ++gw_rx;
        break;
      }
    }
  }
  const std::uint64_t after = agw::test::new_calls();
  EXPECT_EQ(after - before, 0u) << "allocations in 1000 × (send, receive)";
  EXPECT_EQ(sent, 1000u);
  EXPECT_EQ(probe_rx, 1000u);
  EXPECT_EQ(gw_rx, 1000u);
}

}  // namespace
}  // namespace agw::gateway::can
