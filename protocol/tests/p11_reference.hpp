// protocol/tests/p11_reference.hpp — the AUTOSAR E2E Profile 11 CRC written from its description,
// bit by bit, sharing no code with protocol/src/e2e.cpp: the tests' independent oracle.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace agw::protocol::reference {

/// MSB-first CRC-8 with polynomial 0x1D (SAE J1850), one bit at a time.
inline std::uint8_t crc8_bitwise(std::span<const std::uint8_t> data, std::uint8_t init,
                                 std::uint8_t xor_out) {
  unsigned reg = init;
  for (const std::uint8_t byte : data) {
    for (int bit = 7; bit >= 0; --bit) {
      const unsigned in = (byte >> bit) & 1u;
      const unsigned top = (reg >> 7) & 1u;
      reg = (reg << 1) & 0xFFu;
      if (top ^ in) reg ^= 0x1Du;
    }
  }
  return static_cast<std::uint8_t>(reg ^ xor_out);
}

/// The P11 CRC of a frame with the CRC in byte 0: Crc_CalculateCRC8 over the data-ID low byte,
/// the high byte (DataIDMode BOTH) or 0x00 (NIBBLE), then bytes 1..n−1, chained with
/// IsFirstCall = FALSE from start value 0xFF, and the chain's result XORed with 0xFF. Each call
/// XORs its start value with 0xFF and its result with 0xFF, so the chain is one CRC whose
/// register starts at 0x00; the profile's final XOR cancels the last call's, leaving none.
inline std::uint8_t p11_crc(std::uint16_t data_id, bool nibble,
                            std::span<const std::uint8_t> frame) {
  std::vector<std::uint8_t> covered = {
      static_cast<std::uint8_t>(data_id & 0xFF),
      nibble ? std::uint8_t{0} : static_cast<std::uint8_t>(data_id >> 8)};
  covered.insert(covered.end(), frame.begin() + 1, frame.end());
  return crc8_bitwise(covered, 0x00, 0x00);
}

}  // namespace agw::protocol::reference
