// protocol/codec_plan.hpp — codec internals that the hot path inlines: the plan of one signal,
// compiled when the codec is built, and the bit access through it. Not an API of its own:
// include protocol/codec.hpp.
//
// The one-load path: a signal that lies in bytes 0..7, is always present and is an integer that
// fits int64 (all but unsigned 64-bit ones) is read from a payload of at least 8 bytes with one
// 8-byte load, a byte swap for Motorola (which turns its sawtooth numbering into a straight bit
// offset), a shift, a mask and a sign extension by xor/subtract — no branch on the layout. Its
// plan says so with `one_load`; every other signal goes to the general path (codec.cpp), and so
// do payloads shorter than 8 bytes: CAN FD offsets, signals spanning 9 bytes, floats,
// multiplexed signals. The general path never touches bytes beyond the span.
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <span>

#include "protocol/dbc/model.hpp"

namespace agw::protocol {

inline constexpr std::uint16_t kNoSignal = 0xFFFF;

namespace detail {

/// 128 bytes, so that indexing is a shift; the fields of the one-load path come first.
struct alignas(64) SignalPlan {
  // ---- one-load path: decode (the first 32 bytes) ------------------------------------------
  double factor = 1.0;
  double offset = 0.0;
  /// After the arithmetic shift of the field to the bottom: all ones for signed signals (already
  /// sign-extended), `length` low bits for unsigned ones (zero-extends).
  std::uint64_t extend_mask = 0;
  /// What the one-load path needs besides the numbers, in one 32-bit load (one load per signal
  /// instead of four): bits 0–5 the left shift, 64 − (shift0 + length), which drops the bits
  /// above the field; bits 8–13 the right shift, 64 − length, which brings the field to bit 0;
  /// kCtlMotorola; kCtlOneLoad (read with fast_raw() from a payload of ≥ 8 bytes).
  std::uint32_t ctl = 0;
  std::uint8_t shift0 = 0;   ///< LSB offset in the 8-byte word at byte 0 (first_word only)
  bool has_choices = false;  ///< choices_count != 0
  bool identity = false;     ///< factor 1, offset 0
  bool fast_encode = false;  ///< integer of ≤ 53 bits: encode rounds and checks in int64
  // ---- encode --------------------------------------------------------------------------------
  std::int64_t int_lo = 0;  ///< fast_encode: the raw range as integers
  std::int64_t int_hi = 0;
  double lo = 0.0;  ///< encode range: raw limits (integer) or physical (float)
  double hi = 0.0;
  std::uint64_t raw_lo = 0;  ///< integer raw limits as patterns (signed: sign-extended)
  std::uint64_t raw_hi = 0;
  std::uint64_t mask = 0;  ///< `length` low bits set
  // ---- general path --------------------------------------------------------------------------
  std::uint16_t lsb_pos = 0;  ///< Intel: start bit; Motorola: network bit number of the LSB
  bool big_endian = false;    ///< Motorola (also kCtlMotorola in ctl)
  std::uint8_t length = 0;
  std::uint8_t first_byte = 0;  ///< lowest byte the signal touches
  std::uint8_t end_byte = 0;    ///< one past the highest byte: needs a payload of ≥ end_byte
  std::uint8_t shift9 = 0;      ///< nine-byte signals: bit offset of the LSB inside its byte
  bool first_word = false;      ///< within bytes 0..7: one load at byte 0 reaches it
  bool nine_bytes = false;      ///< spans 9 bytes (long unaligned signals)
  bool is_signed = false;
  bool has_range = false;  ///< float: [min, max] given
  dbc::ValueType type = dbc::ValueType::kInteger;
  std::uint16_t switch_index = kNoSignal;  ///< multiplexor switch, kNoSignal if always present
  std::uint32_t ranges_begin = 0;          ///< into MessageCodec::mux_ranges_
  std::uint32_t ranges_count = 0;
  std::uint32_t selects_begin = 0;  ///< switches: values that select a signal, in selects_
  std::uint32_t selects_count = 0;
  std::uint32_t choices_begin = 0;  ///< into MessageCodec::choices_ (sorted by raw value)
  std::uint32_t choices_count = 0;

  static constexpr std::uint32_t kCtlMotorola = 1u << 16;
  static constexpr std::uint32_t kCtlOneLoad = 1u << 17;
  [[nodiscard]] unsigned left_shift() const noexcept { return ctl & 63u; }
  [[nodiscard]] unsigned right_shift() const noexcept { return (ctl >> 8) & 63u; }
  [[nodiscard]] bool one_load() const noexcept { return (ctl & kCtlOneLoad) != 0; }
};
static_assert(sizeof(SignalPlan) == 128);

/// One signal of a message whose signals all take the one-load path, in DBC order: the
/// compiled whole-frame decode is one loop without a branch on the layout over these 32-byte
/// entries (shift, shift, mask, multiply-add; signed and unsigned, Intel and Motorola alike).
struct FastSlot {
  double factor = 1.0;
  double offset = 0.0;
  std::uint64_t extend_mask = 0;  ///< SignalPlan::extend_mask
  /// SignalPlan::ctl plus kSlotChoices, kSlotDense and, for kSlotDense, the signal's length in
  /// bits 24–31.
  std::uint32_t ctl = 0;
  /// kSlotDense: into MessageCodec::dense_choices_, indexed by the field bits.
  std::uint32_t dense_begin = 0;

  static constexpr std::uint32_t kSlotChoices = 1u << 18;  ///< the signal has VAL_ entries
  static constexpr std::uint32_t kSlotDense = 1u << 19;    ///< ≤ 8 bits: a table of 2^length
};
static_assert(sizeof(FastSlot) == 32);

/// The byte order of all signals of a one-load message: the whole-frame loop for one byte
/// order reads one word, the mixed one selects per signal.
inline constexpr std::uint8_t kOrderIntel = 0;
inline constexpr std::uint8_t kOrderMotorola = 1;
inline constexpr std::uint8_t kOrderMixed = 2;

struct ChoiceEntry {
  std::int64_t value = 0;
  std::uint32_t index = 0;  ///< into dbc::Signal::choices
};

inline std::uint64_t load_le(const std::uint8_t* p) noexcept {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  if constexpr (std::endian::native == std::endian::big) v = std::byteswap(v);
  return v;
}
/// Bytes 0..7 of a payload as a little-endian word; a shorter payload zero-extended.
inline std::uint64_t load_prefix(std::span<const std::uint8_t> payload) noexcept {
  if (payload.size() >= 8) [[likely]]
    return load_le(payload.data());
  std::uint8_t tmp[8] = {};
  if (!payload.empty()) std::memcpy(tmp, payload.data(), payload.size());
  return load_le(tmp);
}
inline void store_le(std::uint8_t* p, std::uint64_t v) noexcept {
  if constexpr (std::endian::native == std::endian::big) v = std::byteswap(v);
  std::memcpy(p, &v, 8);
}

/// The raw pattern of a one-load signal from the little-endian word of bytes 0..7 and its byte
/// swap: shifted up to drop the bits above, arithmetically down (sign-extends), masked
/// (zero-extends unsigned signals). No branch on the layout.
inline std::uint64_t fast_raw(std::uint32_t ctl, std::uint64_t extend_mask, std::uint64_t le,
                              std::uint64_t be) noexcept {
  const std::uint64_t w = (ctl & SignalPlan::kCtlMotorola) ? be : le;
  const auto top = static_cast<std::int64_t>(w << (ctl & 63u));
  return static_cast<std::uint64_t>(top >> ((ctl >> 8) & 63u)) & extend_mask;
}
inline std::uint64_t fast_raw(const SignalPlan& p, std::uint64_t le, std::uint64_t be) noexcept {
  return fast_raw(p.ctl, p.extend_mask, le, be);
}

/// The physical value of a one-load signal's raw pattern: every such raw value fits int64.
inline double fast_physical(const SignalPlan& p, std::uint64_t raw) noexcept {
  return static_cast<double>(static_cast<std::int64_t>(raw)) * p.factor + p.offset;
}

/// The raw pattern of a fast_encode signal for a physical value when it is in range: rounded
/// half away from zero, checked in int64. nullopt for NaN, ±inf, |raw| ≥ 2^52 and values out
/// of range, which the general path handles (errors, clamping, VAL_ values).
inline std::optional<std::uint64_t> fast_round(const SignalPlan& p, double value) noexcept {
  const double r = p.identity ? value : (value - p.offset) / p.factor;
  if (!(std::fabs(r) < 4503599627370496.0)) [[unlikely]]
    return std::nullopt;
  // Half away from zero: add the largest double below 0.5 with r's sign, truncate. Exact for
  // |r| < 2^52 (r + 0.49999999999999994 rounds up to the next integer exactly when r's fraction
  // is ≥ 0.5); the same as round_half_away().
  const auto i = static_cast<std::int64_t>(r + std::copysign(0.49999999999999994, r));
  if (i < p.int_lo || i > p.int_hi) [[unlikely]]
    return std::nullopt;
  return static_cast<std::uint64_t>(i);
}

std::uint64_t read_bits_general(const SignalPlan& p,
                                std::span<const std::uint8_t> payload) noexcept;
void write_bits_general(const SignalPlan& p, std::uint64_t bits,
                        std::span<std::uint8_t> payload) noexcept;

/// The field bits, zero-extended. Precondition: payload.size() >= p.end_byte.
inline std::uint64_t read_bits(const SignalPlan& p,
                               std::span<const std::uint8_t> payload) noexcept {
  if (p.first_word && payload.size() >= 8) [[likely]] {
    std::uint64_t w = load_le(payload.data());
    if (p.big_endian) w = std::byteswap(w);
    return (w >> p.shift0) & p.mask;
  }
  return read_bits_general(p, payload);
}

/// Writes the field bits. Preconditions: payload.size() >= p.end_byte, bits <= p.mask.
inline void write_bits(const SignalPlan& p, std::uint64_t bits,
                       std::span<std::uint8_t> payload) noexcept {
  if (p.first_word && payload.size() >= 8) [[likely]] {
    std::uint64_t w = load_le(payload.data());
    if (p.big_endian) w = std::byteswap(w);
    w = (w & ~(p.mask << p.shift0)) | (bits << p.shift0);
    if (p.big_endian) w = std::byteswap(w);
    store_le(payload.data(), w);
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

/// std::round (halfway cases away from zero) without the libm call, and without a branch on
/// the value for finite |x| < 2^52.
inline double round_half_away(double x) noexcept {
  constexpr double kTwo52 = 4503599627370496.0;  // from here on every double is an integer
  if (!(x < kTwo52 && x > -kTwo52)) [[unlikely]]
    return x;                                                          // also ±inf and NaN
  const double t = static_cast<double>(static_cast<std::int64_t>(x));  // truncation
  const double d = x - t;                                              // exact
  return t + static_cast<double>(static_cast<int>(d >= 0.5) - static_cast<int>(d <= -0.5));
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
