// protocol/tests/bit_loop_reference.hpp — the naive signal access every DBC tutorial shows: one
// bit at a time, Motorola by walking the sawtooth (k → k−1 inside a byte, 8i → 8(i+1)+7). It
// shares no code or formula with protocol/src/codec.cpp, so the tests use it as an independent
// oracle and the benchmarks as the baseline. Preconditions (not checked): the bits fit `data`.
#pragma once

#include <cstdint>
#include <span>

namespace agw::protocol::reference {

inline std::uint64_t read_bits(std::span<const std::uint8_t> data, std::uint32_t start_bit,
                               std::uint32_t length, bool big_endian) {
  std::uint64_t v = 0;
  std::uint32_t pos = start_bit;
  for (std::uint32_t k = 0; k < length; ++k) {
    if (big_endian) {
      const std::uint64_t bit = (data[pos / 8] >> (pos % 8)) & 1u;
      v |= bit << (length - 1 - k);  // MSB first
      pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
    } else {
      const std::uint32_t p = start_bit + k;
      v |= std::uint64_t{(data[p / 8] >> (p % 8)) & 1u} << k;
    }
  }
  return v;
}

inline void write_bits(std::span<std::uint8_t> data, std::uint32_t start_bit, std::uint32_t length,
                       bool big_endian, std::uint64_t value) {
  std::uint32_t pos = start_bit;
  for (std::uint32_t k = 0; k < length; ++k) {
    const std::uint32_t p = big_endian ? pos : start_bit + k;
    const std::uint32_t value_bit = big_endian ? length - 1 - k : k;
    const auto mask = static_cast<std::uint8_t>(1u << (p % 8));
    if ((value >> value_bit) & 1u)
      data[p / 8] = static_cast<std::uint8_t>(data[p / 8] | mask);
    else
      data[p / 8] = static_cast<std::uint8_t>(data[p / 8] & ~mask);
    if (big_endian) pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
  }
}

/// One past the highest byte the signal touches (for sizing frames in tests).
inline std::uint32_t end_byte(std::uint32_t start_bit, std::uint32_t length, bool big_endian) {
  std::uint32_t pos = start_bit;
  std::uint32_t hi = 0;
  for (std::uint32_t k = 0; k < length; ++k) {
    const std::uint32_t p = big_endian ? pos : start_bit + k;
    hi = p / 8 > hi ? p / 8 : hi;
    if (big_endian) pos = (pos % 8 == 0) ? pos + 15 : pos - 1;
  }
  return hi + 1;
}

inline std::uint64_t sign_extend(std::uint64_t v, std::uint32_t length) {
  if (length == 64 || !((v >> (length - 1)) & 1u)) return v;
  return v | (~std::uint64_t{0} << length);
}

}  // namespace agw::protocol::reference
