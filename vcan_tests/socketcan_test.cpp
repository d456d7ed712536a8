// agw_vcan_socketcan_test — a GoogleTest executable run through scripts/vcan-run (CTest label
// vcan), registered exactly the way the gateway's own vcan gtests are: it proves that a binary
// from the build tree runs where vcan0/vcan1 exist and that its exit status reaches CTest.
// It exercises the kernel facilities the gateway relies on: CAN_RAW send/receive between two
// sockets, SO_TIMESTAMPNS receive stamps on CLOCK_REALTIME, CAN_RAW_FILTER.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

// A CAN_RAW socket bound to one interface; -1 with errno kept on failure.
class RawSocket {
 public:
  explicit RawSocket(const char* iface) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC | SOCK_NONBLOCK, CAN_RAW);
    if (fd_ < 0) {
      error_ = errno;
      return;
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(::if_nametoindex(iface));
    if (addr.can_ifindex == 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
      error_ = errno;
      ::close(fd_);
      fd_ = -1;
    }
  }
  RawSocket(const RawSocket&) = delete;
  RawSocket& operator=(const RawSocket&) = delete;
  ~RawSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  int fd() const { return fd_; }
  std::string error() const { return std::strerror(error_); }

 private:
  int fd_ = -1;
  int error_ = 0;
};

double realtime_now() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// Receives one frame within timeout_ms; returns false on timeout. *stamp = SO_TIMESTAMPNS.
bool receive(int fd, can_frame* frame, double* stamp, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  if (::poll(&p, 1, timeout_ms) != 1) return false;
  iovec iov{frame, sizeof *frame};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  if (::recvmsg(fd, &msg, 0) != static_cast<ssize_t>(sizeof *frame)) return false;
  *stamp = 0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      *stamp = static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
    }
  }
  return true;
}

TEST(VcanEnvironment, RunnerSaysHowItRuns) {
  const char* mode = std::getenv("AGW_VCAN_MODE");
  ASSERT_NE(mode, nullptr) << "AGW_VCAN_MODE unset: run through scripts/vcan-run";
  EXPECT_TRUE(std::string(mode) == "host" || std::string(mode) == "uml") << mode;
}

TEST(VcanEnvironment, BothInterfacesExist) {
  EXPECT_NE(::if_nametoindex("vcan0"), 0u) << "vcan0 missing";
  EXPECT_NE(::if_nametoindex("vcan1"), 0u) << "vcan1 missing";
}

TEST(SocketCan, FrameReachesSecondSocketWithKernelTimestamp) {
  RawSocket tx("vcan0");
  RawSocket rx("vcan0");
  ASSERT_GE(tx.fd(), 0) << "CAN_RAW on vcan0: " << tx.error();
  ASSERT_GE(rx.fd(), 0) << "CAN_RAW on vcan0: " << rx.error();
  const int on = 1;
  ASSERT_EQ(::setsockopt(rx.fd(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on), 0);

  can_frame out{};
  out.can_id = 0x123;
  out.len = 4;
  std::memcpy(out.data, "\xDE\xAD\xBE\xEF", 4);
  const double before = realtime_now();
  ASSERT_EQ(::write(tx.fd(), &out, sizeof out), static_cast<ssize_t>(sizeof out)) << errno;

  can_frame in{};
  double stamp = 0;
  ASSERT_TRUE(receive(rx.fd(), &in, &stamp, 2000)) << "no frame within 2 s";
  const double after = realtime_now();
  EXPECT_EQ(in.can_id, 0x123u);
  EXPECT_EQ(in.len, 4);
  EXPECT_EQ(std::memcmp(in.data, out.data, 4), 0);
  // The stamp is the kernel's CLOCK_REALTIME receive time: between our two reads of the clock
  // (1 ms slack for rounding only; a zero or monotonic stamp is far outside).
  EXPECT_GE(stamp, before - 1e-3);
  EXPECT_LE(stamp, after + 1e-3);
}

TEST(SocketCan, RawFilterDropsOtherIds) {
  RawSocket tx("vcan0");
  RawSocket rx("vcan0");
  ASSERT_GE(tx.fd(), 0) << tx.error();
  ASSERT_GE(rx.fd(), 0) << rx.error();
  can_filter filter{0x200, CAN_SFF_MASK | CAN_EFF_FLAG};
  ASSERT_EQ(::setsockopt(rx.fd(), SOL_CAN_RAW, CAN_RAW_FILTER, &filter, sizeof filter), 0);

  for (canid_t id : {0x100u, 0x200u}) {
    can_frame out{};
    out.can_id = id;
    out.len = 1;
    ASSERT_EQ(::write(tx.fd(), &out, sizeof out), static_cast<ssize_t>(sizeof out));
  }
  can_frame in{};
  double stamp = 0;
  ASSERT_TRUE(receive(rx.fd(), &in, &stamp, 2000));
  EXPECT_EQ(in.can_id, 0x200u);
  EXPECT_FALSE(receive(rx.fd(), &in, &stamp, 100)) << "unexpected id 0x" << std::hex << in.can_id;
}

}  // namespace
