// gateway/can/src/can_error.cpp — see can_error.hpp.
#include "gateway/can/can_error.hpp"

#include <linux/can.h>
#include <linux/can/error.h>

#include <algorithm>

namespace agw::gateway::can {
namespace {

constexpr std::uint32_t bit(ErrorClass c) noexcept {
  return static_cast<std::uint32_t>(c);
}
constexpr std::uint8_t bit(ControllerStatus s) noexcept {
  return static_cast<std::uint8_t>(s);
}
constexpr std::uint8_t bit(ProtocolViolation v) noexcept {
  return static_cast<std::uint8_t>(v);
}

// The enums must stay the kernel's values.
static_assert(bit(ErrorClass::kTxTimeout) == CAN_ERR_TX_TIMEOUT);
static_assert(bit(ErrorClass::kLostArbitration) == CAN_ERR_LOSTARB);
static_assert(bit(ErrorClass::kController) == CAN_ERR_CRTL);
static_assert(bit(ErrorClass::kProtocol) == CAN_ERR_PROT);
static_assert(bit(ErrorClass::kTransceiver) == CAN_ERR_TRX);
static_assert(bit(ErrorClass::kNoAck) == CAN_ERR_ACK);
static_assert(bit(ErrorClass::kBusOff) == CAN_ERR_BUSOFF);
static_assert(bit(ErrorClass::kBusError) == CAN_ERR_BUSERROR);
static_assert(bit(ErrorClass::kRestarted) == CAN_ERR_RESTARTED);
static_assert(bit(ErrorClass::kCounters) == CAN_ERR_CNT);
static_assert(kAllErrorClasses == CAN_ERR_MASK);
static_assert(bit(ControllerStatus::kRxOverflow) == CAN_ERR_CRTL_RX_OVERFLOW);
static_assert(bit(ControllerStatus::kTxOverflow) == CAN_ERR_CRTL_TX_OVERFLOW);
static_assert(bit(ControllerStatus::kRxWarning) == CAN_ERR_CRTL_RX_WARNING);
static_assert(bit(ControllerStatus::kTxWarning) == CAN_ERR_CRTL_TX_WARNING);
static_assert(bit(ControllerStatus::kRxPassive) == CAN_ERR_CRTL_RX_PASSIVE);
static_assert(bit(ControllerStatus::kTxPassive) == CAN_ERR_CRTL_TX_PASSIVE);
static_assert(bit(ControllerStatus::kActive) == CAN_ERR_CRTL_ACTIVE);
static_assert(bit(ProtocolViolation::kBit) == CAN_ERR_PROT_BIT);
static_assert(bit(ProtocolViolation::kForm) == CAN_ERR_PROT_FORM);
static_assert(bit(ProtocolViolation::kStuff) == CAN_ERR_PROT_STUFF);
static_assert(bit(ProtocolViolation::kBit0) == CAN_ERR_PROT_BIT0);
static_assert(bit(ProtocolViolation::kBit1) == CAN_ERR_PROT_BIT1);
static_assert(bit(ProtocolViolation::kOverload) == CAN_ERR_PROT_OVERLOAD);
static_assert(bit(ProtocolViolation::kActiveError) == CAN_ERR_PROT_ACTIVE);
static_assert(bit(ProtocolViolation::kOnTransmit) == CAN_ERR_PROT_TX);
static_assert(CAN_ERR_DLC == 8);

struct Named {
  std::uint32_t bit;
  std::string_view name;
};

constexpr Named kClassNames[] = {
    {CAN_ERR_BUSOFF, "bus-off"},        {CAN_ERR_RESTARTED, "restarted"},
    {CAN_ERR_TX_TIMEOUT, "tx-timeout"}, {CAN_ERR_ACK, "no-ack"},
    {CAN_ERR_BUSERROR, "bus-error"},
};

constexpr Named kControllerNames[] = {
    {CAN_ERR_CRTL_RX_OVERFLOW, "rx-overflow"}, {CAN_ERR_CRTL_TX_OVERFLOW, "tx-overflow"},
    {CAN_ERR_CRTL_RX_WARNING, "rx-warning"},   {CAN_ERR_CRTL_TX_WARNING, "tx-warning"},
    {CAN_ERR_CRTL_RX_PASSIVE, "rx-passive"},   {CAN_ERR_CRTL_TX_PASSIVE, "tx-passive"},
    {CAN_ERR_CRTL_ACTIVE, "active"},
};

constexpr Named kProtocolNames[] = {
    {CAN_ERR_PROT_BIT, "bit"},       {CAN_ERR_PROT_FORM, "form"},
    {CAN_ERR_PROT_STUFF, "stuff"},   {CAN_ERR_PROT_BIT0, "bit0"},
    {CAN_ERR_PROT_BIT1, "bit1"},     {CAN_ERR_PROT_OVERLOAD, "overload"},
    {CAN_ERR_PROT_ACTIVE, "active"}, {CAN_ERR_PROT_TX, "tx"},
};

constexpr Named kLocationNames[] = {
    {CAN_ERR_PROT_LOC_SOF, "start-of-frame"},
    {CAN_ERR_PROT_LOC_ID28_21, "id28-21"},
    {CAN_ERR_PROT_LOC_ID20_18, "id20-18"},
    {CAN_ERR_PROT_LOC_SRTR, "srtr"},
    {CAN_ERR_PROT_LOC_IDE, "ide"},
    {CAN_ERR_PROT_LOC_ID17_13, "id17-13"},
    {CAN_ERR_PROT_LOC_ID12_05, "id12-05"},
    {CAN_ERR_PROT_LOC_ID04_00, "id04-00"},
    {CAN_ERR_PROT_LOC_RTR, "rtr"},
    {CAN_ERR_PROT_LOC_RES1, "reserved1"},
    {CAN_ERR_PROT_LOC_RES0, "reserved0"},
    {CAN_ERR_PROT_LOC_DLC, "dlc"},
    {CAN_ERR_PROT_LOC_DATA, "data"},
    {CAN_ERR_PROT_LOC_CRC_SEQ, "crc-sequence"},
    {CAN_ERR_PROT_LOC_CRC_DEL, "crc-delimiter"},
    {CAN_ERR_PROT_LOC_ACK, "ack-slot"},
    {CAN_ERR_PROT_LOC_ACK_DEL, "ack-delimiter"},
    {CAN_ERR_PROT_LOC_EOF, "end-of-frame"},
    {CAN_ERR_PROT_LOC_INTERM, "intermission"},
};

constexpr Named kTransceiverNames[] = {
    {CAN_ERR_TRX_CANH_NO_WIRE, "canh-no-wire"},
    {CAN_ERR_TRX_CANH_SHORT_TO_BAT, "canh-short-to-bat"},
    {CAN_ERR_TRX_CANH_SHORT_TO_VCC, "canh-short-to-vcc"},
    {CAN_ERR_TRX_CANH_SHORT_TO_GND, "canh-short-to-gnd"},
    {CAN_ERR_TRX_CANL_NO_WIRE, "canl-no-wire"},
    {CAN_ERR_TRX_CANL_SHORT_TO_BAT, "canl-short-to-bat"},
    {CAN_ERR_TRX_CANL_SHORT_TO_VCC, "canl-short-to-vcc"},
    {CAN_ERR_TRX_CANL_SHORT_TO_GND, "canl-short-to-gnd"},
    {CAN_ERR_TRX_CANL_SHORT_TO_CANH, "canl-short-to-canh"},
};

template <std::size_t N>
std::string_view name_of(const Named (&table)[N], std::uint32_t value) noexcept {
  for (const Named& n : table) {
    if (n.bit == value) return n.name;
  }
  return {};
}

/// Writes the names of the bits set in `bits`; unnamed bits as hex. Returns the iterator.
template <std::size_t N>
fmt::format_context::iterator put_bits(fmt::format_context::iterator out, const Named (&table)[N],
                                       std::uint32_t bits) {
  bool first = true;
  std::uint32_t named = 0;
  for (const Named& n : table) {
    if ((bits & n.bit) == 0) continue;
    named |= n.bit;
    out = fmt::format_to(out, "{}{}", first ? "" : " ", n.name);
    first = false;
  }
  if (const std::uint32_t rest = bits & ~named; rest != 0) {
    out = fmt::format_to(out, "{}0x{:02x}", first ? "" : " ", rest);
    first = false;
  }
  if (first) out = fmt::format_to(out, "unspecified");
  return out;
}

}  // namespace

std::optional<CanErrorState> CanErrorFrame::announced_state() const noexcept {
  if (has(ErrorClass::kBusOff)) return CanErrorState::kBusOff;
  if (has(ErrorClass::kController)) {
    if (has(ControllerStatus::kRxPassive) || has(ControllerStatus::kTxPassive)) {
      return CanErrorState::kErrorPassive;
    }
    if (has(ControllerStatus::kRxWarning) || has(ControllerStatus::kTxWarning)) {
      return CanErrorState::kErrorWarning;
    }
    if (has(ControllerStatus::kActive)) return CanErrorState::kErrorActive;
  }
  if (has(ErrorClass::kRestarted)) return CanErrorState::kErrorActive;
  return std::nullopt;
}

std::optional<CanErrorFrame> decode_error_frame(const protocol::CanFrame& frame) noexcept {
  if (!frame.error) return std::nullopt;
  const std::size_t n = std::min<std::size_t>(frame.len, CAN_ERR_DLC);
  std::uint8_t d[CAN_ERR_DLC] = {};
  std::copy_n(frame.data.begin(), n, d);
  CanErrorFrame e;
  e.classes = frame.id & CAN_ERR_MASK;
  e.arbitration_bit = d[0];
  e.controller = d[1];
  e.protocol = d[2];
  e.location = d[3];
  e.transceiver = d[4];
  e.tx_errors = d[6];
  e.rx_errors = d[7];
  return e;
}

protocol::CanFrame encode_error_frame(const CanErrorFrame& e) noexcept {
  protocol::CanFrame f;
  f.error = true;
  f.id = e.classes & CAN_ERR_MASK;
  f.len = CAN_ERR_DLC;
  f.data[0] = e.arbitration_bit;
  f.data[1] = e.controller;
  f.data[2] = e.protocol;
  f.data[3] = e.location;
  f.data[4] = e.transceiver;
  f.data[6] = e.tx_errors;
  f.data[7] = e.rx_errors;
  return f;
}

bool CanErrorTracker::update(const CanErrorFrame& e) noexcept {
  ++counters_.frames;
  counters_.tx_timeout += e.has(ErrorClass::kTxTimeout);
  counters_.lost_arbitration += e.has(ErrorClass::kLostArbitration);
  counters_.controller += e.has(ErrorClass::kController);
  counters_.controller_rx_overflow += e.has(ControllerStatus::kRxOverflow);
  counters_.controller_tx_overflow += e.has(ControllerStatus::kTxOverflow);
  counters_.protocol += e.has(ErrorClass::kProtocol);
  counters_.transceiver += e.has(ErrorClass::kTransceiver);
  counters_.no_ack += e.has(ErrorClass::kNoAck);
  counters_.bus_off += e.has(ErrorClass::kBusOff);
  counters_.bus_error += e.has(ErrorClass::kBusError);
  counters_.restarted += e.has(ErrorClass::kRestarted);
  const auto next = e.announced_state();
  if (!next || *next == state_) return false;
  state_ = *next;
  worst_ = std::max(worst_, state_);
  ++counters_.state_changes;
  return true;
}

CanErrorState CanErrorTracker::take_worst_state() noexcept {
  const CanErrorState w = std::max(worst_, state_);
  worst_ = state_;
  return w;
}

std::string_view to_string(CanErrorState s) noexcept {
  switch (s) {
    case CanErrorState::kErrorActive:
      return "ERROR_ACTIVE";
    case CanErrorState::kErrorWarning:
      return "ERROR_WARNING";
    case CanErrorState::kErrorPassive:
      return "ERROR_PASSIVE";
    case CanErrorState::kBusOff:
      return "BUS_OFF";
  }
  return "UNKNOWN";
}

}  // namespace agw::gateway::can

auto fmt::formatter<agw::gateway::can::CanErrorFrame>::format(
    const agw::gateway::can::CanErrorFrame& e, format_context& ctx) const
    -> format_context::iterator {
  using namespace agw::gateway::can;  // the name tables of this file
  auto out = ctx.out();
  bool first = true;
  const auto sep = [&] {
    if (!first) out = fmt::format_to(out, "; ");
    first = false;
  };
  for (const auto& n : kClassNames) {
    if ((e.classes & n.bit) != 0) {
      sep();
      out = fmt::format_to(out, "{}", n.name);
    }
  }
  if (e.has(ErrorClass::kLostArbitration)) {
    sep();
    if (e.arbitration_bit != 0) {
      out = fmt::format_to(out, "lost-arbitration at bit {}", e.arbitration_bit);
    } else {
      out = fmt::format_to(out, "lost-arbitration");
    }
  }
  if (e.has(ErrorClass::kController)) {
    sep();
    out = fmt::format_to(out, "controller: ");
    out = put_bits(out, kControllerNames, e.controller);
  }
  if (e.has(ErrorClass::kProtocol)) {
    sep();
    out = fmt::format_to(out, "protocol: ");
    out = put_bits(out, kProtocolNames, e.protocol);
    if (e.location != CAN_ERR_PROT_LOC_UNSPEC) {
      const std::string_view loc = name_of(kLocationNames, e.location);
      if (loc.empty()) {
        out = fmt::format_to(out, " at 0x{:02x}", e.location);
      } else {
        out = fmt::format_to(out, " at {}", loc);
      }
    }
  }
  if (e.has(ErrorClass::kTransceiver)) {
    sep();
    const std::string_view trx = name_of(kTransceiverNames, e.transceiver);
    if (!trx.empty()) {
      out = fmt::format_to(out, "transceiver: {}", trx);
    } else if (e.transceiver == CAN_ERR_TRX_UNSPEC) {
      out = fmt::format_to(out, "transceiver: unspecified");
    } else {
      out = fmt::format_to(out, "transceiver: 0x{:02x}", e.transceiver);
    }
  }
  if (e.has(ErrorClass::kCounters)) {
    sep();
    out = fmt::format_to(out, "tec={} rec={}", e.tx_errors, e.rx_errors);
  }
  if (const std::uint32_t unknown = e.classes & ~0x3FFu; unknown != 0) {
    sep();
    out = fmt::format_to(out, "unknown-class 0x{:x}", unknown);
  }
  if (first) out = fmt::format_to(out, "error frame without class");
  return out;
}
