// Error-frame decoding, the CanErrorState tracker and the log-line formatter (host, no AF_CAN).
#include "gateway/can/can_error.hpp"

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>

namespace agw::gateway::can {
namespace {

/// An error frame as the kernel builds it (class bits in id, details in data).
protocol::CanFrame kernel_error_frame(std::uint32_t classes, std::uint8_t d1 = 0,
                                      std::uint8_t d2 = 0, std::uint8_t d3 = 0, std::uint8_t d4 = 0,
                                      std::uint8_t d6 = 0, std::uint8_t d7 = 0) {
  protocol::CanFrame f;
  f.error = true;
  f.id = classes;
  f.len = CAN_ERR_DLC;
  f.data = {};
  f.data[1] = d1;
  f.data[2] = d2;
  f.data[3] = d3;
  f.data[4] = d4;
  f.data[6] = d6;
  f.data[7] = d7;
  return f;
}

TEST(CanErrorDecode, NonErrorFrameIsNotDecoded) {
  protocol::CanFrame f;
  f.id = CAN_ERR_BUSOFF;
  EXPECT_FALSE(decode_error_frame(f).has_value());
}

TEST(CanErrorDecode, ReadsEveryField) {
  protocol::CanFrame f =
      kernel_error_frame(CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_TRX | CAN_ERR_CNT,
                         CAN_ERR_CRTL_TX_PASSIVE, CAN_ERR_PROT_STUFF | CAN_ERR_PROT_TX,
                         CAN_ERR_PROT_LOC_CRC_SEQ, CAN_ERR_TRX_CANH_SHORT_TO_GND, 130, 7);
  f.data[0] = 12;
  const auto e = decode_error_frame(f);
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->has(ErrorClass::kLostArbitration));
  EXPECT_TRUE(e->has(ErrorClass::kController));
  EXPECT_TRUE(e->has(ErrorClass::kProtocol));
  EXPECT_TRUE(e->has(ErrorClass::kTransceiver));
  EXPECT_TRUE(e->has(ErrorClass::kCounters));
  EXPECT_FALSE(e->has(ErrorClass::kBusOff));
  EXPECT_EQ(e->arbitration_bit, 12);
  EXPECT_TRUE(e->has(ControllerStatus::kTxPassive));
  EXPECT_FALSE(e->has(ControllerStatus::kRxPassive));
  EXPECT_TRUE(e->has(ProtocolViolation::kStuff));
  EXPECT_TRUE(e->has(ProtocolViolation::kOnTransmit));
  EXPECT_FALSE(e->has(ProtocolViolation::kForm));
  EXPECT_EQ(e->location, CAN_ERR_PROT_LOC_CRC_SEQ);
  EXPECT_EQ(e->transceiver, CAN_ERR_TRX_CANH_SHORT_TO_GND);
  EXPECT_EQ(e->tx_errors, 130);
  EXPECT_EQ(e->rx_errors, 7);
}

TEST(CanErrorDecode, DetailBitsWithoutTheirClassDoNotCount) {
  // data[1] has passive bits but the controller class is not set: not a controller report.
  const auto e = decode_error_frame(kernel_error_frame(CAN_ERR_ACK, CAN_ERR_CRTL_RX_PASSIVE));
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->has(ControllerStatus::kRxPassive));
  EXPECT_FALSE(e->announced_state().has_value());
}

TEST(CanErrorDecode, ShortFrameReadsMissingBytesAsZero) {
  protocol::CanFrame f = kernel_error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_WARNING);
  f.data[6] = 99;  // beyond len: must not be read
  f.len = 2;
  const auto e = decode_error_frame(f);
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->has(ControllerStatus::kRxWarning));
  EXPECT_EQ(e->tx_errors, 0);
}

TEST(CanErrorDecode, EncodeIsTheInverse) {
  CanErrorFrame e;
  e.classes = CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_CNT;
  e.controller = CAN_ERR_CRTL_RX_WARNING;
  e.protocol = CAN_ERR_PROT_BIT;
  e.location = CAN_ERR_PROT_LOC_ACK;
  e.tx_errors = 1;
  e.rx_errors = 97;
  const protocol::CanFrame f = encode_error_frame(e);
  EXPECT_TRUE(f.error);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.id, e.classes);
  const auto back = decode_error_frame(f);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, e);
}

struct StateCase {
  const char* what;
  std::uint32_t classes;
  std::uint8_t controller;
  std::optional<CanErrorState> expected;
};

class AnnouncedState : public ::testing::TestWithParam<StateCase> {};

TEST_P(AnnouncedState, FromClassesAndControllerBits) {
  const StateCase& c = GetParam();
  const auto e = decode_error_frame(kernel_error_frame(c.classes, c.controller));
  ASSERT_TRUE(e);
  EXPECT_EQ(e->announced_state(), c.expected) << c.what;
}

INSTANTIATE_TEST_SUITE_P(
    Kernel, AnnouncedState,
    ::testing::Values(
        StateCase{"bus-off", CAN_ERR_BUSOFF, 0, CanErrorState::kBusOff},
        StateCase{"bus-off wins over controller bits", CAN_ERR_BUSOFF | CAN_ERR_CRTL,
                  CAN_ERR_CRTL_TX_WARNING, CanErrorState::kBusOff},
        StateCase{"rx warning", CAN_ERR_CRTL, CAN_ERR_CRTL_RX_WARNING,
                  CanErrorState::kErrorWarning},
        StateCase{"tx warning", CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING,
                  CanErrorState::kErrorWarning},
        StateCase{"rx passive", CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE,
                  CanErrorState::kErrorPassive},
        StateCase{"tx passive", CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE,
                  CanErrorState::kErrorPassive},
        // can_change_state() sets one bit for TX and one for RX: the worse one is the state.
        StateCase{"tx active + rx warning", CAN_ERR_CRTL,
                  CAN_ERR_CRTL_ACTIVE | CAN_ERR_CRTL_RX_WARNING, CanErrorState::kErrorWarning},
        StateCase{"tx passive + rx warning", CAN_ERR_CRTL,
                  CAN_ERR_CRTL_TX_PASSIVE | CAN_ERR_CRTL_RX_WARNING, CanErrorState::kErrorPassive},
        StateCase{"back to active", CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE, CanErrorState::kErrorActive},
        StateCase{"restarted", CAN_ERR_RESTARTED, 0, CanErrorState::kErrorActive},
        StateCase{"overflow only", CAN_ERR_CRTL, CAN_ERR_CRTL_RX_OVERFLOW, std::nullopt},
        StateCase{"protocol only", CAN_ERR_PROT | CAN_ERR_BUSERROR, 0, std::nullopt},
        StateCase{"no ack", CAN_ERR_ACK, 0, std::nullopt},
        StateCase{"lost arbitration", CAN_ERR_LOSTARB, 0, std::nullopt},
        StateCase{"tx timeout", CAN_ERR_TX_TIMEOUT, 0, std::nullopt},
        StateCase{"counters alone", CAN_ERR_CNT, 0, std::nullopt}));

TEST(CanErrorTracker, FollowsTheLifeOfAController) {
  CanErrorTracker t;
  EXPECT_EQ(t.state(), CanErrorState::kErrorActive);
  const auto feed = [&](std::uint32_t classes, std::uint8_t d1 = 0) {
    return t.update(*decode_error_frame(kernel_error_frame(classes, d1)));
  };
  EXPECT_TRUE(feed(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING));
  EXPECT_EQ(t.state(), CanErrorState::kErrorWarning);
  EXPECT_FALSE(feed(CAN_ERR_PROT | CAN_ERR_BUSERROR)) << "protocol errors do not change state";
  EXPECT_EQ(t.state(), CanErrorState::kErrorWarning);
  EXPECT_TRUE(feed(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE));
  EXPECT_EQ(t.state(), CanErrorState::kErrorPassive);
  EXPECT_TRUE(feed(CAN_ERR_BUSOFF));
  EXPECT_EQ(t.state(), CanErrorState::kBusOff);
  EXPECT_FALSE(feed(CAN_ERR_BUSOFF)) << "repeated bus-off: no change";
  EXPECT_TRUE(feed(CAN_ERR_RESTARTED));
  EXPECT_EQ(t.state(), CanErrorState::kErrorActive);

  const CanErrorCounters& c = t.counters();
  EXPECT_EQ(c.frames, 6u);
  EXPECT_EQ(c.controller, 2u);
  EXPECT_EQ(c.protocol, 1u);
  EXPECT_EQ(c.bus_error, 1u);
  EXPECT_EQ(c.bus_off, 2u);
  EXPECT_EQ(c.restarted, 1u);
  EXPECT_EQ(c.state_changes, 4u);
}

TEST(CanErrorTracker, CountsEveryClassOfOneFrame) {
  CanErrorTracker t;
  t.update(*decode_error_frame(
      kernel_error_frame(CAN_ERR_TX_TIMEOUT | CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_PROT |
                             CAN_ERR_TRX | CAN_ERR_ACK | CAN_ERR_BUSERROR,
                         CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)));
  const CanErrorCounters& c = t.counters();
  EXPECT_EQ(c.frames, 1u);
  EXPECT_EQ(c.tx_timeout, 1u);
  EXPECT_EQ(c.lost_arbitration, 1u);
  EXPECT_EQ(c.controller, 1u);
  EXPECT_EQ(c.controller_rx_overflow, 1u);
  EXPECT_EQ(c.controller_tx_overflow, 1u);
  EXPECT_EQ(c.protocol, 1u);
  EXPECT_EQ(c.transceiver, 1u);
  EXPECT_EQ(c.no_ack, 1u);
  EXPECT_EQ(c.bus_error, 1u);
  EXPECT_EQ(c.bus_off, 0u);
  EXPECT_EQ(c.restarted, 0u);
  EXPECT_EQ(c.state_changes, 0u);
}

TEST(CanErrorTracker, WorstStateSinceLastReportKeepsAShortBusOff) {
  CanErrorTracker t;
  t.update(*decode_error_frame(kernel_error_frame(CAN_ERR_BUSOFF)));
  t.update(*decode_error_frame(kernel_error_frame(CAN_ERR_RESTARTED)));
  EXPECT_EQ(t.state(), CanErrorState::kErrorActive);
  EXPECT_EQ(t.take_worst_state(), CanErrorState::kBusOff) << "bus-off between two reports";
  EXPECT_EQ(t.take_worst_state(), CanErrorState::kErrorActive);
  t.update(*decode_error_frame(kernel_error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE)));
  EXPECT_EQ(t.take_worst_state(), CanErrorState::kErrorPassive);
  EXPECT_EQ(t.take_worst_state(), CanErrorState::kErrorPassive) << "still passive";
}

TEST(CanErrorState, ValuesAreTheDbcs) {
  // VAL_ 401 CanErrorState 0 "ERROR_ACTIVE" 1 "ERROR_WARNING" 2 "ERROR_PASSIVE" 3 "BUS_OFF"
  EXPECT_EQ(static_cast<int>(CanErrorState::kErrorActive), 0);
  EXPECT_EQ(static_cast<int>(CanErrorState::kErrorWarning), 1);
  EXPECT_EQ(static_cast<int>(CanErrorState::kErrorPassive), 2);
  EXPECT_EQ(static_cast<int>(CanErrorState::kBusOff), 3);
  EXPECT_EQ(to_string(CanErrorState::kErrorActive), "ERROR_ACTIVE");
  EXPECT_EQ(to_string(CanErrorState::kErrorWarning), "ERROR_WARNING");
  EXPECT_EQ(to_string(CanErrorState::kErrorPassive), "ERROR_PASSIVE");
  EXPECT_EQ(to_string(CanErrorState::kBusOff), "BUS_OFF");
  EXPECT_EQ(fmt::format("{}", CanErrorState::kBusOff), "BUS_OFF");
}

TEST(CanErrorFormat, OneReadableLine) {
  auto line = [](const protocol::CanFrame& f) { return fmt::format("{}", *decode_error_frame(f)); };
  EXPECT_EQ(line(kernel_error_frame(CAN_ERR_BUSOFF)), "bus-off");
  EXPECT_EQ(line(kernel_error_frame(CAN_ERR_RESTARTED)), "restarted");
  EXPECT_EQ(
      line(kernel_error_frame(CAN_ERR_CRTL | CAN_ERR_CNT,
                              CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 135, 96)),
      "controller: rx-warning tx-passive; tec=135 rec=96");
  EXPECT_EQ(
      line(kernel_error_frame(CAN_ERR_PROT | CAN_ERR_BUSERROR, 0,
                              CAN_ERR_PROT_STUFF | CAN_ERR_PROT_TX, CAN_ERR_PROT_LOC_CRC_SEQ)),
      "bus-error; protocol: stuff tx at crc-sequence");
  EXPECT_EQ(
      line(kernel_error_frame(CAN_ERR_ACK | CAN_ERR_TRX, 0, 0, 0, CAN_ERR_TRX_CANL_SHORT_TO_CANH)),
      "no-ack; transceiver: canl-short-to-canh");
  protocol::CanFrame arb = kernel_error_frame(CAN_ERR_LOSTARB);
  arb.data[0] = 5;
  EXPECT_EQ(line(arb), "lost-arbitration at bit 5");
  EXPECT_EQ(line(kernel_error_frame(CAN_ERR_CRTL, 0)), "controller: unspecified");
  EXPECT_EQ(line(kernel_error_frame(CAN_ERR_PROT, 0, 0x00, 0x1F)), "protocol: unspecified at 0x1f");
  EXPECT_EQ(line(kernel_error_frame(0x400)), "unknown-class 0x400");
  EXPECT_EQ(line(kernel_error_frame(0)), "error frame without class");
}

}  // namespace
}  // namespace agw::gateway::can
