// E2E tests (issue 3, acceptance 4): the AUTOSAR CRC test vectors, and the alive-counter checker
// detecting repetition, loss, wrong CRC and wrong sequence.
#include "protocol/e2e.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

namespace agw::protocol {
namespace {

struct Vector {
  std::vector<std::uint8_t> data;
  std::uint8_t j1850;
  std::uint8_t h2f;
};

// AUTOSAR SWS CRC Library, 7.2.1.1 (CRC8) and 7.2.1.2 (CRC8H2F) check values.
const std::vector<Vector> kAutosarVectors = {
    {{0x00, 0x00, 0x00, 0x00}, 0x59, 0x12},
    {{0xF2, 0x01, 0x83}, 0x37, 0xC2},
    {{0x0F, 0xAA, 0x00, 0x55}, 0x79, 0xC6},
    {{0x00, 0xFF, 0x55, 0x11}, 0xB8, 0x77},
    {{0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}, 0xCB, 0x11},
    {{0x92, 0x6B, 0x55}, 0x8C, 0x33},
    {{0xFF, 0xFF, 0xFF, 0xFF}, 0x74, 0x6C},
};

TEST(Crc8, AutosarVectors) {
  for (const Vector& v : kAutosarVectors) {
    EXPECT_EQ(crc8_sae_j1850(v.data), v.j1850) << int(v.data[0]);
    EXPECT_EQ(crc8_h2f(v.data), v.h2f) << int(v.data[0]);
  }
}

TEST(Crc8, CheckStringAndPieces) {
  constexpr std::string_view check = "123456789";
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(check.data()),
                                            check.size());
  EXPECT_EQ(crc8_sae_j1850(bytes), 0x4B);  // CRC catalogue "CRC-8/SAE-J1850" check value
  EXPECT_EQ(crc8_h2f(bytes), 0xDF);        // "CRC-8/AUTOSAR" check value
  // Feeding the data in pieces gives the same CRC.
  std::uint8_t reg = crc8_sae_j1850_update(0xFF, bytes.first(4));
  reg = crc8_sae_j1850_update(reg, bytes.subspan(4));
  EXPECT_EQ(reg ^ 0xFF, 0x4B);
}

constexpr E2EConfig kAngleData{.data_id = 2576};  // AngleData of dbc/angle_gateway.dbc

TEST(E2E, ProtectorWritesTheGatewayScheme) {
  E2EProtector protector(kAngleData);
  std::array<std::uint8_t, 8> frame = {0, 0x50, 1, 2, 3, 4, 5, 6};  // Status bits in byte 1 high
  ASSERT_TRUE(protector.protect(frame));
  EXPECT_EQ(frame[1], 0x50);  // counter 0 in the low nibble, high nibble kept
  // CRC-8 SAE J1850 over data ID low byte, high byte, then bytes 1..7 (computed independently).
  const std::array<std::uint8_t, 9> covered = {2576 & 0xFF, 2576 >> 8, 0x50, 1, 2, 3, 4, 5, 6};
  EXPECT_EQ(frame[0], crc8_sae_j1850(covered));
  for (int i = 1; i <= 20; ++i) {
    ASSERT_TRUE(protector.protect(frame));
    EXPECT_EQ(frame[1] & 0x0F, i % 15);  // 0..14, then wraps
    EXPECT_EQ(frame[1] & 0xF0, 0x50);
  }
  std::array<std::uint8_t, 7> too_short{};
  EXPECT_FALSE(protector.protect(too_short));
}

TEST(E2E, CheckerDetectsRepeatLossCrcAndSequence) {
  E2EProtector tx(kAngleData);
  E2EChecker rx(kAngleData);
  std::vector<std::array<std::uint8_t, 8>> sent;
  for (int i = 0; i < 40; ++i) {
    std::array<std::uint8_t, 8> f = {0, 0, static_cast<std::uint8_t>(i), 0, 0, 0, 0, 0};
    ASSERT_TRUE(tx.protect(f));
    sent.push_back(f);
  }
  EXPECT_EQ(rx.check(sent[0]).status, E2EStatus::kInitial);
  EXPECT_EQ(rx.check(sent[1]).status, E2EStatus::kOk);
  EXPECT_EQ(rx.check(sent[1]).status, E2EStatus::kRepeated);
  const auto lost = rx.check(sent[4]);  // 2 and 3 lost
  EXPECT_EQ(lost.status, E2EStatus::kLost);
  EXPECT_EQ(lost.lost, 2);
  EXPECT_EQ(rx.check(sent[5]).status, E2EStatus::kOk);
  // Across the wrap 14 → 0 (frames 14 and 15 carry counters 14 and 0).
  for (int i = 6; i <= 14; ++i)
    ASSERT_EQ(rx.check(sent[static_cast<std::size_t>(i)]).status, E2EStatus::kOk) << i;
  EXPECT_EQ(rx.check(sent[15]).status, E2EStatus::kOk);
  // A flipped bit → wrong CRC, and the sequence state is not disturbed by it.
  auto corrupt = sent[16];
  corrupt[5] ^= 0x01;
  EXPECT_EQ(rx.check(corrupt).status, E2EStatus::kWrongCrc);
  EXPECT_EQ(rx.check(sent[16]).status, E2EStatus::kOk);
  // A frame protected with another data ID fails the CRC (masquerade).
  E2EProtector other({.data_id = 2577});
  auto foreign = sent[17];
  ASSERT_TRUE(other.protect(foreign));
  EXPECT_EQ(rx.check(foreign).status, E2EStatus::kWrongCrc);
  // Lost 13 frames: counter 1 (frame 16) → 0 (frame 30) is a delta of 14 (≤ max_delta): kLost with
  // 13 missing.
  const auto big = rx.check(sent[30]);
  EXPECT_EQ(big.status, E2EStatus::kLost);
  EXPECT_EQ(big.lost, 13);
  EXPECT_EQ(rx.check(std::span(sent[30]).first(7)).status, E2EStatus::kTooShort);

  const E2ECheckerCounters& n = rx.counters();
  EXPECT_EQ(n.initial, 1u);
  EXPECT_EQ(n.repeated, 1u);
  EXPECT_EQ(n.lost_events, 2u);
  EXPECT_EQ(n.lost_frames, 15u);
  EXPECT_EQ(n.wrong_crc, 2u);
  EXPECT_EQ(n.too_short, 1u);
  EXPECT_EQ(n.ok, 13u);
}

TEST(E2E, WrongSequenceAndInvalidCounter) {
  E2EConfig cfg = kAngleData;
  cfg.max_delta = 3;
  E2EChecker rx(cfg);
  auto frame_with_counter = [&](std::uint8_t counter) {
    std::array<std::uint8_t, 8> f = {0, counter, 0, 0, 0, 0, 0, 0};
    f[0] = e2e_crc(cfg, f);
    return f;
  };
  EXPECT_EQ(rx.check(frame_with_counter(0)).status, E2EStatus::kInitial);
  EXPECT_EQ(rx.check(frame_with_counter(3)).status, E2EStatus::kLost);
  EXPECT_EQ(rx.check(frame_with_counter(10)).status, E2EStatus::kWrongSequence);
  EXPECT_EQ(rx.check(frame_with_counter(11)).status, E2EStatus::kOk);  // resynchronised
  EXPECT_EQ(rx.check(frame_with_counter(15)).status, E2EStatus::kInvalidCounter);
  EXPECT_EQ(rx.check(frame_with_counter(12)).status, E2EStatus::kOk);
  rx.restart();
  EXPECT_EQ(rx.check(frame_with_counter(5)).status, E2EStatus::kInitial);
}

TEST(E2E, PositionsAreParameters) {
  // CRC in the last byte, counter in the high nibble of byte 0, 6-byte frame.
  const E2EConfig cfg{
      .data_id = 0x1234, .length = 6, .crc_byte = 5, .counter_byte = 0, .counter_shift = 4};
  ASSERT_TRUE(cfg.valid());
  E2EProtector tx(cfg);
  E2EChecker rx(cfg);
  std::array<std::uint8_t, 6> f = {0x0A, 1, 2, 3, 4, 0};
  ASSERT_TRUE(tx.protect(f));
  ASSERT_TRUE(tx.protect(f));
  EXPECT_EQ(f[0], 0x1A);
  const std::array<std::uint8_t, 7> covered = {0x34, 0x12, 0x1A, 1, 2, 3, 4};
  EXPECT_EQ(f[5], crc8_sae_j1850(covered));
  EXPECT_EQ(rx.check(f).status, E2EStatus::kInitial);
  EXPECT_FALSE((E2EConfig{.crc_byte = 1, .counter_byte = 1}).valid());
  EXPECT_FALSE((E2EConfig{.counter_shift = 2}).valid());
}

}  // namespace
}  // namespace agw::protocol
