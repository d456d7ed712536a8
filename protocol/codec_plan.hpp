// protocol/codec_plan.hpp — codec internals that the hot path inlines: the precomputed plan of one
// signal and the bit access through it. Not an API of its own: include protocol/codec.hpp.
//
// A plan reads a signal with one 8-byte load, a shift and a mask: Intel loads little-endian,
// Motorola big-endian (so that Motorola's sawtooth numbering becomes a straight bit offset).
// Signals inside the first 8 bytes of a payload of at least 8 bytes take that fast path;
// shorter payloads, signals further into a CAN FD frame and signals that span 9 bytes take
// read_bits_general / write_bits_general (codec.cpp), which never touch bytes beyond the span.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>

#include "protocol/dbc/model.hpp"

namespace agw::protocol {

inline constexpr std::uint16_t kNoSignal = 0xFFFF;

namespace detail {

struct SignalPlan {
  std::uint64_t mask = 0;  ///< `length` low bits set
  double factor = 1.0;
  double offset = 0.0;
  double lo = 0.0;  ///< encode range: raw limits (integer) or physical (float)
  double hi = 0.0;
  std::uint64_t raw_lo = 0;  ///< integer raw limits as patterns (signed: sign-extended)
  std::uint64_t raw_hi = 0;
  std::uint32_t lsb_pos = 0;  ///< Intel: start bit; Motorola: network bit number of the LSB
  std::uint8_t length = 0;
  std::uint8_t first_byte = 0;  ///< lowest byte the signal touches
  std::uint8_t end_byte = 0;    ///< one past the highest byte: needs a payload of ≥ end_byte
  std::uint8_t shift0 = 0;      ///< LSB offset in the 8-byte word at byte 0 (first_word only)
  std::uint8_t shift9 = 0;      ///< nine-byte signals: bit offset of the LSB inside its byte
  bool first_word = false;      ///< within bytes 0..7: one load at byte 0 reaches it
  bool big_endian = false;
  bool is_signed = false;
  bool nine_bytes = false;  ///< spans 9 bytes (long unaligned signals)
  bool identity = false;    ///< factor 1, offset 0
  bool has_range = false;   ///< float: [min, max] given
  dbc::ValueType type = dbc::ValueType::kInteger;
  std::uint16_t switch_index = kNoSignal;  ///< multiplexor switch, kNoSignal if always present
  std::uint32_t ranges_begin = 0;          ///< into MessageCodec::mux_ranges_
  std::uint32_t ranges_count = 0;
  std::uint32_t choices_begin = 0;  ///< into MessageCodec::choices_ (sorted by raw value)
  std::uint32_t choices_count = 0;
};

struct ChoiceEntry {
  std::int64_t value = 0;
  std::uint32_t index = 0;  ///< into dbc::Signal::choices
};

inline std::uint64_t load_word(const std::uint8_t* p, bool big_endian) noexcept {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  if ((std::endian::native == std::endian::little) == big_endian) v = std::byteswap(v);
  return v;
}
inline void store_word(std::uint8_t* p, std::uint64_t v, bool big_endian) noexcept {
  if ((std::endian::native == std::endian::little) == big_endian) v = std::byteswap(v);
  std::memcpy(p, &v, 8);
}

std::uint64_t read_bits_general(const SignalPlan& p,
                                std::span<const std::uint8_t> payload) noexcept;
void write_bits_general(const SignalPlan& p, std::uint64_t bits,
                        std::span<std::uint8_t> payload) noexcept;

/// The field bits, zero-extended. Precondition: payload.size() >= p.end_byte.
inline std::uint64_t read_bits(const SignalPlan& p,
                               std::span<const std::uint8_t> payload) noexcept {
  if (p.first_word && payload.size() >= 8) [[likely]]
    return (load_word(payload.data(), p.big_endian) >> p.shift0) & p.mask;
  return read_bits_general(p, payload);
}

/// Writes the field bits. Preconditions: payload.size() >= p.end_byte, bits <= p.mask.
inline void write_bits(const SignalPlan& p, std::uint64_t bits,
                       std::span<std::uint8_t> payload) noexcept {
  if (p.first_word && payload.size() >= 8) [[likely]] {
    std::uint64_t w = load_word(payload.data(), p.big_endian);
    w = (w & ~(p.mask << p.shift0)) | (bits << p.shift0);
    store_word(payload.data(), w, p.big_endian);
    return;
  }
  write_bits_general(p, bits, payload);
}

inline std::uint64_t sign_extend(std::uint64_t bits, unsigned length) noexcept {
  if (length >= 64) return bits;
  const std::uint64_t m = std::uint64_t{1} << (length - 1);
  return (bits ^ m) - m;
}

/// The raw value as a number (before factor and offset).
inline double raw_to_number(const SignalPlan& p, std::uint64_t raw) noexcept {
  if (p.type == dbc::ValueType::kInteger) [[likely]] {
    // Below 64 bits both signed and unsigned values fit int64: one cvtsi2sd.
    if (p.is_signed || p.length < 64) return static_cast<double>(static_cast<std::int64_t>(raw));
    return static_cast<double>(raw);
  }
  if (p.type == dbc::ValueType::kFloat32)
    return static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(raw)));
  return std::bit_cast<double>(raw);
}

/// std::round (halfway cases away from zero) without the libm call.
inline double round_half_away(double x) noexcept {
  constexpr double kTwo52 = 4503599627370496.0;  // from here on every double is an integer
  if (!(x < kTwo52 && x > -kTwo52)) return x;    // also ±inf and NaN
  const double t = static_cast<double>(static_cast<std::int64_t>(x));  // truncation
  const double d = x - t;                                              // exact
  if (d >= 0.5) return t + 1.0;
  if (d <= -0.5) return t - 1.0;
  return t;
}

/// Saturating conversion of an integral double to the signal's raw pattern.
inline std::uint64_t integral_to_pattern(const SignalPlan& p, double v) noexcept {
  constexpr double kTwo63 = 9223372036854775808.0;
  constexpr double kTwo64 = 18446744073709551616.0;
  if (v < kTwo63 && v >= -kTwo63) [[likely]] {
    if (!p.is_signed && v < 0) return 0;
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(v));
  }
  if (p.is_signed)
    return static_cast<std::uint64_t>(v > 0 ? std::numeric_limits<std::int64_t>::max()
                                            : std::numeric_limits<std::int64_t>::min());
  if (v >= kTwo64 || v != v) return std::numeric_limits<std::uint64_t>::max();
  if (v < 0) return 0;
  return static_cast<std::uint64_t>(v - kTwo63) + (std::uint64_t{1} << 63);
}

inline bool pattern_less(const SignalPlan& p, std::uint64_t a, std::uint64_t b) noexcept {
  return p.is_signed ? static_cast<std::int64_t>(a) < static_cast<std::int64_t>(b) : a < b;
}

}  // namespace detail
}  // namespace agw::protocol
