// CanFrame ↔ can_frame/canfd_frame, filters, and recvmsg control-message parsing (host).
#include "gateway/can/socketcan_abi.hpp"

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>

#include <cstring>
#include <vector>

#include "gateway/can/tests/test_frames.hpp"

namespace agw::gateway::can {
namespace {

using test::data_frame;

protocol::CanFrame round_trip(const protocol::CanFrame& in, std::size_t expected_size) {
  const auto k = to_kernel(in);
  EXPECT_TRUE(k) << k.error().message();
  if (!k) return {};
  const std::size_t n = wire_size(in);
  EXPECT_EQ(n, expected_size);
  const auto out = from_kernel(&*k, n);
  EXPECT_TRUE(out) << out.error().message();
  return out.value_or(protocol::CanFrame{});
}

TEST(SocketCanAbi, StandardFrameLayout) {
  const protocol::CanFrame f = data_frame(0x190, {1, 2, 3});
  const auto k = to_kernel(f);
  ASSERT_TRUE(k);
  ASSERT_EQ(wire_size(f), CAN_MTU);
  can_frame c;
  std::memcpy(&c, &*k, CAN_MTU);
  EXPECT_EQ(c.can_id, 0x190u);
  EXPECT_EQ(c.len, 3);
  EXPECT_EQ(c.data[0], 1);
  EXPECT_EQ(c.data[2], 3);
  EXPECT_EQ(c.data[3], 0) << "unused bytes are zero";
  EXPECT_EQ(round_trip(f, CAN_MTU), f);
}

TEST(SocketCanAbi, ExtendedRemoteAndErrorFlags) {
  const protocol::CanFrame ext = data_frame(0x18DAF110, {0xAA}, true);
  canfd_frame k = to_kernel(ext).value();
  ASSERT_EQ(wire_size(ext), CAN_MTU);
  EXPECT_EQ(k.can_id, 0x18DAF110u | CAN_EFF_FLAG);
  EXPECT_EQ(round_trip(ext, CAN_MTU), ext);

  protocol::CanFrame rtr = data_frame(0x123, {});
  rtr.remote = true;
  rtr.len = 4;  // requested DLC
  k = to_kernel(rtr).value();
  ASSERT_EQ(wire_size(rtr), CAN_MTU);
  EXPECT_EQ(k.can_id, 0x123u | CAN_RTR_FLAG);
  EXPECT_EQ(k.len, 4);
  EXPECT_EQ(round_trip(rtr, CAN_MTU), rtr);

  protocol::CanFrame err = data_frame(CAN_ERR_BUSOFF | CAN_ERR_CRTL, {0, 0x20, 0, 0, 0, 0, 0, 0});
  err.error = true;
  k = to_kernel(err).value();
  ASSERT_EQ(wire_size(err), CAN_MTU);
  EXPECT_EQ(k.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL);
  EXPECT_EQ(round_trip(err, CAN_MTU), err);
}

TEST(SocketCanAbi, FdFrameWithFlags) {
  protocol::CanFrame f;
  f.fd = true;
  f.id = 0x7F0;
  f.fd_flags = protocol::kFdFlagBrs;
  f.len = 64;
  for (int i = 0; i < 64; ++i)
    f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
  const canfd_frame k = to_kernel(f).value();
  ASSERT_EQ(wire_size(f), CANFD_MTU);
  EXPECT_EQ(k.flags, CANFD_BRS);
  EXPECT_EQ(k.len, 64);
  EXPECT_EQ(k.data[63], 63);
  EXPECT_EQ(round_trip(f, CANFD_MTU), f);
}

TEST(SocketCanAbi, RejectsWhatTheWireCannotCarry) {
  EXPECT_EQ(to_kernel(data_frame(0x800, {})).error(), CanErrc::kInvalidId)
      << "12-bit id as standard";
  EXPECT_EQ(to_kernel(data_frame(0x20000000, {}, true)).error(), CanErrc::kInvalidId)
      << "30-bit id as extended";

  protocol::CanFrame long_classic = data_frame(1, {});
  long_classic.len = 9;
  EXPECT_EQ(to_kernel(long_classic).error(), CanErrc::kInvalidLength);

  protocol::CanFrame fd = data_frame(1, {});
  fd.fd = true;
  for (const unsigned bad : {9u, 13u, 33u, 63u, 65u}) {
    fd.len = static_cast<std::uint8_t>(bad);
    const auto k = to_kernel(fd);
    ASSERT_FALSE(k) << bad;
    EXPECT_EQ(k.error(), CanErrc::kInvalidLength) << bad;
  }
  fd.len = 8;
  fd.remote = true;
  const auto remote_fd = to_kernel(fd);
  ASSERT_FALSE(remote_fd);
  EXPECT_EQ(remote_fd.error(), CanErrc::kRemoteFdFrame);
  EXPECT_FALSE(remote_fd.error().message().empty());
}

TEST(SocketCanAbi, FromKernelChecksSizeAndLength) {
  canfd_frame k{};
  k.can_id = 0x100;
  EXPECT_EQ(from_kernel(&k, 8).error(), CanErrc::kUnexpectedFrameSize);
  EXPECT_EQ(from_kernel(&k, CANFD_MTU - 1).error(), CanErrc::kUnexpectedFrameSize);
  k.len = 9;
  EXPECT_EQ(from_kernel(&k, CAN_MTU).error(), CanErrc::kInvalidLength);
  k.len = 10;
  EXPECT_EQ(from_kernel(&k, CANFD_MTU).error(), CanErrc::kInvalidLength);
  k.len = 12;
  const auto out = from_kernel(&k, CANFD_MTU);
  ASSERT_TRUE(out) << out.error().message();
  EXPECT_TRUE(out->fd);
  EXPECT_EQ(out->len, 12);
}

TEST(SocketCanAbi, ExactFilterCarriesEffAndRtrInTheMask) {
  const can_filter s = to_kernel(CanFilter::exact(0x6F0));
  EXPECT_EQ(s.can_id, 0x6F0u);
  EXPECT_EQ(s.can_mask, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
  const can_filter e = to_kernel(CanFilter::exact(0x18DA00F1, true));
  EXPECT_EQ(e.can_id, 0x18DA00F1u | CAN_EFF_FLAG);
  EXPECT_EQ(e.can_mask, CAN_EFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
  const can_filter inv = to_kernel(CanFilter{0x100, 0x700, false, false, true});
  EXPECT_EQ(inv.can_id, 0x100u | CAN_INV_FILTER);
  EXPECT_EQ(inv.can_mask, 0x700u | CAN_EFF_FLAG | CAN_RTR_FLAG);
  const can_filter rtr = to_kernel(CanFilter{0x123, 0x7FF, false, true, false});
  EXPECT_EQ(rtr.can_id, 0x123u | CAN_RTR_FLAG);
}

// ---- control messages --------------------------------------------------------------------

/// Builds a control buffer the way the kernel does (put_cmsg).
class ControlBuilder {
 public:
  template <class T>
  ControlBuilder& add(int level, int type, const T& value) {
    const std::size_t at = buf_.size();
    buf_.resize(at + CMSG_SPACE(sizeof(T)));
    cmsghdr h{};
    h.cmsg_len = CMSG_LEN(sizeof(T));
    h.cmsg_level = level;
    h.cmsg_type = type;
    std::memcpy(buf_.data() + at, &h, sizeof h);
    std::memcpy(buf_.data() + at + CMSG_LEN(0), &value, sizeof value);
    return *this;
  }
  msghdr msg(int flags = 0) {
    msghdr m{};
    m.msg_control = buf_.data();
    m.msg_controllen = buf_.size();
    m.msg_flags = flags;
    return m;
  }

 private:
  alignas(cmsghdr) std::vector<unsigned char> buf_;
};

constexpr std::int64_t kSec = 1'700'000'000;

TEST(ParseControl, TimestampNsAndDropCount) {
  ControlBuilder b;
  b.add(SOL_SOCKET, SCM_TIMESTAMPNS, timespec{kSec, 123'456'789})
      .add(SOL_SOCKET, SO_RXQ_OVFL, std::uint32_t{42});
  const msghdr m = b.msg();
  const RxMetadata meta = parse_control(m);
  ASSERT_TRUE(meta.has_time);
  EXPECT_EQ(meta.time.time_since_epoch().count(), kSec * 1'000'000'000 + 123'456'789);
  ASSERT_TRUE(meta.has_drops);
  EXPECT_EQ(meta.drops, 42u);
  EXPECT_FALSE(meta.control_truncated);
}

TEST(ParseControl, MicrosecondTimestamp) {
  ControlBuilder b;
  b.add(SOL_SOCKET, SCM_TIMESTAMP, timeval{kSec, 250'000});
  const msghdr m = b.msg();
  const RxMetadata meta = parse_control(m);
  ASSERT_TRUE(meta.has_time);
  EXPECT_EQ(meta.time.time_since_epoch().count(), kSec * 1'000'000'000 + 250'000'000);
  EXPECT_FALSE(meta.has_drops);
}

TEST(ParseControl, TimestampingPrefersSoftwareFallsBackToHardware) {
  struct Three {
    timespec ts[3];
  };
  {
    ControlBuilder b;
    b.add(SOL_SOCKET, SCM_TIMESTAMPING, Three{{{kSec, 1}, {0, 0}, {kSec + 5, 0}}});
    const msghdr m = b.msg();
    const RxMetadata meta = parse_control(m);
    ASSERT_TRUE(meta.has_time);
    EXPECT_EQ(meta.time.time_since_epoch().count(), kSec * 1'000'000'000 + 1);
  }
  {
    ControlBuilder b;
    b.add(SOL_SOCKET, SCM_TIMESTAMPING, Three{{{0, 0}, {0, 0}, {kSec + 5, 7}}});
    const msghdr m = b.msg();
    const RxMetadata meta = parse_control(m);
    ASSERT_TRUE(meta.has_time);
    EXPECT_EQ(meta.time.time_since_epoch().count(), (kSec + 5) * 1'000'000'000 + 7);
  }
}

TEST(ParseControl, IgnoresOtherLevelsAndReportsTruncation) {
  ControlBuilder b;
  b.add(IPPROTO_IP, SCM_TIMESTAMPNS, timespec{kSec, 0});  // same type number, other level
  const msghdr m = b.msg(MSG_CTRUNC);
  const RxMetadata meta = parse_control(m);
  EXPECT_FALSE(meta.has_time);
  EXPECT_FALSE(meta.has_drops);
  EXPECT_TRUE(meta.control_truncated);

  msghdr empty{};
  EXPECT_FALSE(parse_control(empty).has_time);
}

TEST(ParseControl, ShortPayloadIsNotRead) {
  ControlBuilder b;
  b.add(SOL_SOCKET, SO_RXQ_OVFL, std::uint16_t{7});  // 2 bytes: not a valid drop count
  const msghdr m = b.msg();
  const RxMetadata meta = parse_control(m);
  EXPECT_FALSE(meta.has_drops);
}

}  // namespace
}  // namespace agw::gateway::can
