// CanSocket and InterfaceMonitor behaviour that needs no CAN interface (runs on any host; the
// socket tests on a real vcan are in can_socket_vcan_test.cpp).
#include <gtest/gtest.h>

#include "gateway/can/can_socket.hpp"
#include "gateway/can/interface_monitor.hpp"

namespace agw::gateway::can {
namespace {

TEST(CanSocketHost, RejectsBadInterfaceNames) {
  for (const std::string_view name :
       {std::string_view{}, std::string_view{"sixteen_chars_xx"}, std::string_view{"a\0b", 3}}) {
    const auto s = CanSocket::open(name, {});
    ASSERT_FALSE(s) << "name of " << name.size() << " chars";
    EXPECT_EQ(s.error(), CanErrc::kInvalidInterfaceName) << "name of " << name.size() << " chars";
  }
}

TEST(CanSocketHost, MissingInterfaceIsAClearErrorNotACrash) {
  // Without CAN in the kernel: EAFNOSUPPORT; with CAN: ENODEV (no such interface).
  const auto s = CanSocket::open("agwnone0", {});
  ASSERT_FALSE(s);
  const std::error_code ec = s.error();
  EXPECT_TRUE(ec == std::errc::address_family_not_supported || ec == std::errc::no_such_device)
      << ec.message();
}

TEST(CanSocketHost, ClosedSocketRefusesWithNotOpen) {
  CanSocket s;
  protocol::CanFrame f;
  const auto sent = s.send(f);
  ASSERT_FALSE(sent);
  EXPECT_EQ(sent.error().result, SendResult::kFailed);
  EXPECT_EQ(sent.error().code, CanErrc::kNotOpen);
  EXPECT_EQ(send_result(sent), SendResult::kFailed);
  RxMetadata meta;
  const auto got = s.receive(f, meta);
  ASSERT_FALSE(got);
  EXPECT_EQ(got.error(), CanErrc::kNotOpen);
  EXPECT_EQ(s.refresh_link(), CanErrc::kNotOpen);
  EXPECT_FALSE(s.on_link_event(LinkEvent{}));
  EXPECT_FALSE(s.take_tx_overflow());
  EXPECT_EQ(s.counters().tx_frames, 0u);
}

TEST(CanSocketHost, NamesOfStatesAndErrors) {
  EXPECT_EQ(to_string(LinkState::kAbsent), "absent");
  EXPECT_EQ(to_string(LinkState::kUp), "up");
  EXPECT_EQ(to_string(SendResult::kQueueFull), "queue-full");
  EXPECT_EQ(std::error_code(CanErrc::kFdNotEnabled).category().name(), std::string("agw.can"));
  EXPECT_NE(std::error_code(CanErrc::kInvalidId).message().find("11 bits"), std::string::npos);
}

TEST(QueryLinkHost, ReadsLoopbackAndReportsMissingInterfaces) {
  const auto lo = query_link("lo");
  ASSERT_TRUE(lo) << lo.error().message();
  EXPECT_EQ(lo->name_view(), "lo");
  EXPECT_GT(lo->ifindex, 0);
  EXPECT_TRUE(lo->up);
  EXPECT_FALSE(lo->removed);
  EXPECT_EQ(query_link("agwnone0").error(), std::errc::no_such_device);
  EXPECT_EQ(query_link("").error(), CanErrc::kInvalidInterfaceName);
  EXPECT_EQ(query_link("sixteen_chars_xx").error(), CanErrc::kInvalidInterfaceName);
}

TEST(InterfaceMonitorHost, OpensWithoutPrivilegeAndDrainsNothing) {
  auto opened = InterfaceMonitor::open();
  ASSERT_TRUE(opened) << opened.error().message();
  InterfaceMonitor m = std::move(*opened);
  ASSERT_TRUE(m.is_open());
  int events = 0;
  auto count = [&](const LinkEvent&) { ++events; };
  EXPECT_FALSE(m.drain(count));
  InterfaceMonitor moved = std::move(m);
  EXPECT_FALSE(m.is_open());
  EXPECT_TRUE(moved.is_open());
  EXPECT_EQ(m.drain(count), CanErrc::kNotOpen);
}

}  // namespace
}  // namespace agw::gateway::can
