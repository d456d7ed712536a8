// CanSocket and InterfaceMonitor behaviour that needs no CAN interface (runs on any host; the
// socket tests on a real vcan are in can_socket_vcan_test.cpp).
#include <gtest/gtest.h>

#include "gateway/can/can_socket.hpp"
#include "gateway/can/interface_monitor.hpp"

namespace agw::gateway::can {
namespace {

TEST(CanSocketHost, RejectsBadInterfaceNames) {
  std::error_code ec;
  for (const std::string_view name :
       {std::string_view{}, std::string_view{"sixteen_chars_xx"}, std::string_view{"a\0b", 3}}) {
    CanSocket s = CanSocket::open(name, {}, ec);
    EXPECT_EQ(ec, CanErrc::kInvalidInterfaceName) << "name of " << name.size() << " chars";
    EXPECT_FALSE(s.is_open());
    EXPECT_EQ(s.link_state(), LinkState::kClosed);
  }
}

TEST(CanSocketHost, MissingInterfaceIsAClearErrorNotACrash) {
  // Without CAN in the kernel: EAFNOSUPPORT; with CAN: ENODEV (no such interface).
  std::error_code ec;
  CanSocket s = CanSocket::open("agwnone0", {}, ec);
  ASSERT_TRUE(ec);
  EXPECT_TRUE(ec == std::errc::address_family_not_supported || ec == std::errc::no_such_device)
      << ec.message();
  EXPECT_FALSE(s.is_open());
  EXPECT_EQ(s.fd(), -1);
}

TEST(CanSocketHost, ClosedSocketRefusesWithNotOpen) {
  CanSocket s;
  std::error_code ec;
  protocol::CanFrame f;
  EXPECT_EQ(s.send(f, ec), SendResult::kFailed);
  EXPECT_EQ(ec, CanErrc::kNotOpen);
  RxMetadata meta;
  EXPECT_FALSE(s.receive(f, meta, ec));
  EXPECT_EQ(ec, CanErrc::kNotOpen);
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
  LinkEvent lo;
  ASSERT_FALSE(query_link("lo", lo));
  EXPECT_EQ(lo.name_view(), "lo");
  EXPECT_GT(lo.ifindex, 0);
  EXPECT_TRUE(lo.up);
  EXPECT_FALSE(lo.removed);
  LinkEvent none;
  EXPECT_EQ(query_link("agwnone0", none), std::errc::no_such_device);
  EXPECT_EQ(query_link("", none), CanErrc::kInvalidInterfaceName);
  EXPECT_EQ(query_link("sixteen_chars_xx", none), CanErrc::kInvalidInterfaceName);
}

TEST(InterfaceMonitorHost, OpensWithoutPrivilegeAndDrainsNothing) {
  std::error_code ec;
  InterfaceMonitor m = InterfaceMonitor::open(ec);
  ASSERT_FALSE(ec) << ec.message();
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
