// Signal codec: layout plans, hot-path encode/decode, whole-frame decode/encode.
#include "protocol/codec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

namespace agw::protocol {
namespace {

using detail::integral_to_pattern;
using detail::pattern_less;
using detail::raw_to_number;
using detail::read_bits;
using detail::sign_extend;
using detail::SignalPlan;
using detail::write_bits;

// Range limits are widened by this many raw steps, as cantools does (|scale|·1e-6 physical), so
// that a decimal [min|max] written in the DBC is not missed by float rounding.
constexpr double kRangeTolerance = 1e-6;

std::uint64_t load_le(const std::uint8_t* p) noexcept {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  if constexpr (std::endian::native == std::endian::big) v = std::byteswap(v);
  return v;
}
std::uint64_t load_be(const std::uint8_t* p) noexcept {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  if constexpr (std::endian::native == std::endian::little) v = std::byteswap(v);
  return v;
}
void store_le(std::uint8_t* p, std::uint64_t v) noexcept {
  if constexpr (std::endian::native == std::endian::big) v = std::byteswap(v);
  std::memcpy(p, &v, 8);
}
void store_be(std::uint8_t* p, std::uint64_t v) noexcept {
  if constexpr (std::endian::native == std::endian::little) v = std::byteswap(v);
  std::memcpy(p, &v, 8);
}

// Shift of the LSB inside an 8-byte window starting at byte w.
unsigned window_shift(const SignalPlan& p, unsigned w) noexcept {
  return p.big_endian ? 63u - p.lsb_pos + 8u * w : p.lsb_pos - 8u * w;
}

}  // namespace

namespace detail {

// Any placement: a window of 8 bytes that holds the signal and lies inside the payload (or a
// zero-padded copy of a payload shorter than 8 bytes), or the 9-byte case.
std::uint64_t read_bits_general(const SignalPlan& p,
                                std::span<const std::uint8_t> payload) noexcept {
  const std::uint8_t* d = payload.data();
  const std::size_t n = payload.size();
  if (p.nine_bytes) {
    const unsigned r = p.shift9;  // 1..7
    const std::uint8_t last = d[p.first_byte + 8];
    if (p.big_endian) return ((load_be(d + p.first_byte) << (8 - r)) | (last >> r)) & p.mask;
    return ((load_le(d + p.first_byte) >> r) | (std::uint64_t{last} << (64 - r))) & p.mask;
  }
  std::uint64_t word;
  unsigned w = 0;
  if (n >= 8) {
    w = std::min<unsigned>(p.first_byte, static_cast<unsigned>(n - 8));
    word = p.big_endian ? load_be(d + w) : load_le(d + w);
  } else {
    std::uint8_t tmp[8] = {};
    std::memcpy(tmp, d, n);
    word = p.big_endian ? load_be(tmp) : load_le(tmp);
  }
  return (word >> window_shift(p, w)) & p.mask;
}

void write_bits_general(const SignalPlan& p, std::uint64_t bits,
                        std::span<std::uint8_t> payload) noexcept {
  std::uint8_t* d = payload.data();
  const std::size_t n = payload.size();
  if (p.nine_bytes) {
    const unsigned r = p.shift9;
    std::uint8_t& last = d[p.first_byte + 8];
    if (p.big_endian) {
      std::uint64_t word = load_be(d + p.first_byte);
      const std::uint64_t m = p.mask >> (8 - r);
      word = (word & ~m) | (bits >> (8 - r));
      store_be(d + p.first_byte, word);
      const auto lm = static_cast<std::uint8_t>(0xFFu << r);
      last = static_cast<std::uint8_t>((last & ~lm) | ((bits << r) & lm));
    } else {
      std::uint64_t word = load_le(d + p.first_byte);
      const std::uint64_t m = p.mask << r;
      word = (word & ~m) | (bits << r);
      store_le(d + p.first_byte, word);
      const auto hm = static_cast<std::uint8_t>(p.mask >> (64 - r));
      last = static_cast<std::uint8_t>((last & ~hm) | ((bits >> (64 - r)) & hm));
    }
    return;
  }
  if (n >= 8) {
    const unsigned w = std::min<unsigned>(p.first_byte, static_cast<unsigned>(n - 8));
    const unsigned s = window_shift(p, w);
    std::uint64_t word = p.big_endian ? load_be(d + w) : load_le(d + w);
    word = (word & ~(p.mask << s)) | (bits << s);
    p.big_endian ? store_be(d + w, word) : store_le(d + w, word);
  } else {
    std::uint8_t tmp[8] = {};
    std::memcpy(tmp, d, n);
    const unsigned s = window_shift(p, 0);
    std::uint64_t word = p.big_endian ? load_be(tmp) : load_le(tmp);
    word = (word & ~(p.mask << s)) | (bits << s);
    p.big_endian ? store_be(tmp, word) : store_le(tmp, word);
    std::memcpy(d, tmp, n);
  }
}

}  // namespace detail

namespace {

// VAL_ keys are int64; an unsigned raw value above 2^63 wraps and so matches no key.
std::int64_t pattern_value(std::uint64_t raw) noexcept {
  return static_cast<std::int64_t>(raw);
}

const dbc::AttributeValue* find_attribute(const dbc::Signal& s, std::string_view name) noexcept {
  for (const dbc::Attribute& a : s.attributes)
    if (a.name == name) return &a.value;
  return nullptr;
}

template <typename Object>
std::string_view long_symbol(const Object& object, std::string_view attribute) noexcept {
  for (const dbc::Attribute& a : object.attributes)
    if (a.name == attribute)
      if (const auto* s = std::get_if<std::string>(&a.value); s && !s->empty()) return *s;
  return object.name;
}

}  // namespace

std::string_view display_name(const dbc::Signal& signal) noexcept {
  return long_symbol(signal, "SystemSignalLongSymbol");
}
std::string_view display_name(const dbc::Message& message) noexcept {
  return long_symbol(message, "SystemMessageLongSymbol");
}

// ============================================================================================
// Building
// ============================================================================================

std::expected<MessageCodec, CodecError> MessageCodec::build(const dbc::Message& message) {
  if (message.size > kFdMaxLen) return std::unexpected(CodecError{CodecErrc::kInvalidMessageSize});
  if (message.signals.size() >= kNoSignal)
    return std::unexpected(CodecError{CodecErrc::kTooManySignals});

  MessageCodec codec;
  codec.message_ = message;
  const auto& signals = codec.message_.signals;
  const auto count = static_cast<std::uint16_t>(signals.size());
  codec.plans_.resize(count);
  codec.bit_masks_.assign(count, {});

  // --- placement and scaling ---
  for (std::uint16_t i = 0; i < count; ++i) {
    const dbc::Signal& s = signals[i];
    SignalPlan& p = codec.plans_[i];
    const CodecError here{CodecErrc::kInvalidSignalLength, i};
    if (s.length == 0 || s.length > 64) return std::unexpected(here);
    if ((s.value_type == dbc::ValueType::kFloat32 && s.length != 32) ||
        (s.value_type == dbc::ValueType::kFloat64 && s.length != 64))
      return std::unexpected(CodecError{CodecErrc::kInvalidFloatLength, i});

    p.length = static_cast<std::uint8_t>(s.length);
    p.mask = s.length == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << s.length) - 1;
    p.big_endian = s.byte_order == dbc::ByteOrder::kBigEndian;
    p.is_signed = s.is_signed && s.value_type == dbc::ValueType::kInteger;
    p.type = s.value_type;
    p.factor = s.factor;
    p.offset = s.offset;

    // Stream positions: Intel counts bits LSB-first through the bytes; Motorola in network
    // order (byte 0 MSB first). Both as 64-bit numbers so that huge start bits cannot wrap.
    std::uint64_t first_pos = 0;
    std::uint64_t last_pos = 0;
    if (p.big_endian) {
      const std::uint64_t msb = 8 * (std::uint64_t{s.start_bit} / 8) + 7 - s.start_bit % 8;
      first_pos = msb;
      last_pos = msb + s.length - 1;
    } else {
      first_pos = s.start_bit;
      last_pos = std::uint64_t{s.start_bit} + s.length - 1;
    }
    if (last_pos >= 8u * kFdMaxLen)
      return std::unexpected(CodecError{CodecErrc::kSignalBeyondFdFrame, i});
    p.lsb_pos = static_cast<std::uint32_t>(p.big_endian ? last_pos : first_pos);
    p.first_byte = static_cast<std::uint8_t>(first_pos / 8);
    p.end_byte = static_cast<std::uint8_t>(last_pos / 8 + 1);
    p.nine_bytes = p.end_byte - p.first_byte == 9;
    p.first_word = p.end_byte <= 8;
    if (p.first_word)
      p.shift0 = static_cast<std::uint8_t>(p.big_endian ? 63 - last_pos : first_pos);
    p.identity = s.factor == 1.0 && s.offset == 0.0;
    if (p.nine_bytes)
      p.shift9 = static_cast<std::uint8_t>(p.big_endian ? 7 - last_pos % 8 : first_pos % 8);
    for (std::uint64_t pos = first_pos; pos <= last_pos; ++pos) {
      // Occupancy in DBC bit numbers (8·byte + bit), whatever the byte order.
      const std::uint64_t bit = p.big_endian ? 8 * (pos / 8) + 7 - pos % 8 : pos;
      codec.bit_masks_[i][bit / 64] |= std::uint64_t{1} << (bit % 64);
    }

    // Encode range.
    const bool range_given = !(s.minimum == 0.0 && s.maximum == 0.0) && s.minimum <= s.maximum &&
                             std::isfinite(s.minimum) && std::isfinite(s.maximum);
    if (p.type != dbc::ValueType::kInteger) {
      p.has_range = range_given;
      p.lo = s.minimum;
      p.hi = s.maximum;
    } else {
      double bit_lo = 0.0;
      double bit_hi = 0.0;
      if (p.is_signed) {
        bit_lo = -std::ldexp(1.0, s.length - 1);
        bit_hi = std::ldexp(1.0, s.length - 1) - 1.0;  // exact up to 53 bits; above, saturates
      } else {
        bit_hi = std::ldexp(1.0, s.length) - 1.0;
      }
      double lo = bit_lo;
      double hi = bit_hi;
      if (range_given && s.factor != 0.0 && std::isfinite(s.factor) && std::isfinite(s.offset)) {
        double a = (s.minimum - s.offset) / s.factor;
        double b = (s.maximum - s.offset) / s.factor;
        if (s.factor < 0) std::swap(a, b);
        const double rlo = std::ceil(a - kRangeTolerance);
        const double rhi = std::floor(b + kRangeTolerance);
        const double ilo = std::max(rlo, bit_lo);
        const double ihi = std::min(rhi, bit_hi);
        if (ilo <= ihi) {  // an empty intersection means an unusable DBC range: bits only
          lo = ilo;
          hi = ihi;
        }
      }
      p.lo = lo;
      p.hi = hi;
      if (p.is_signed) {
        const std::uint64_t m = p.mask;
        const std::uint64_t min_pattern = sign_extend((m >> 1) + 1, s.length);
        const std::uint64_t max_pattern = m >> 1;
        p.raw_lo = lo <= bit_lo ? min_pattern : integral_to_pattern(p, lo);
        p.raw_hi = hi >= bit_hi ? max_pattern : integral_to_pattern(p, hi);
      } else {
        p.raw_lo = integral_to_pattern(p, lo);
        p.raw_hi = hi >= bit_hi ? p.mask : integral_to_pattern(p, hi);
      }
    }

    // Choices, sorted by raw value for binary search.
    p.choices_begin = static_cast<std::uint32_t>(codec.choices_.size());
    for (std::uint32_t c = 0; c < s.choices.size(); ++c)
      codec.choices_.push_back({s.choices[c].value, c});
    p.choices_count = static_cast<std::uint32_t>(codec.choices_.size()) - p.choices_begin;
    std::stable_sort(codec.choices_.begin() + p.choices_begin, codec.choices_.end(),
                     [](const auto& x, const auto& y) { return x.value < y.value; });
  }

  // --- multiplexing ---
  // An `M` signal that SG_MUL_VAL_ lists as switched is a cascaded switch (cantools writes mNM
  // that way); the implicit switch of plain `mN` signals is the one `M` that is not switched.
  std::uint16_t single_switch = kNoSignal;
  int plain_switches = 0;
  for (std::uint16_t i = 0; i < count; ++i) {
    if (signals[i].mux_role == dbc::MuxRole::kMultiplexor && signals[i].extended_mux.empty()) {
      ++plain_switches;
      single_switch = i;
    }
  }
  if (plain_switches != 1) single_switch = kNoSignal;

  auto find_index = [&](std::string_view name) -> std::uint16_t {
    for (std::uint16_t i = 0; i < count; ++i)
      if (signals[i].name == name) return i;
    return kNoSignal;
  };

  for (std::uint16_t i = 0; i < count; ++i) {
    const dbc::Signal& s = signals[i];
    SignalPlan& p = codec.plans_[i];
    const bool muxed = s.mux_role == dbc::MuxRole::kMultiplexed ||
                       s.mux_role == dbc::MuxRole::kMultiplexedMultiplexor ||
                       (s.mux_role == dbc::MuxRole::kMultiplexor && !s.extended_mux.empty());
    if (!muxed) continue;  // SG_MUL_VAL_ on a plain signal is ignored, as cantools does
    p.ranges_begin = static_cast<std::uint32_t>(codec.mux_ranges_.size());
    if (!s.extended_mux.empty()) {
      const std::string& switch_name = s.extended_mux.front().switch_name;
      for (const dbc::ExtendedMux& e : s.extended_mux) {
        if (e.switch_name != switch_name)
          return std::unexpected(CodecError{CodecErrc::kConflictingSwitches, i});
        codec.mux_ranges_.insert(codec.mux_ranges_.end(), e.ranges.begin(), e.ranges.end());
      }
      p.switch_index = find_index(switch_name);
      if (p.switch_index == kNoSignal)
        return std::unexpected(CodecError{CodecErrc::kUnknownSwitch, i});
    } else {
      if (single_switch == kNoSignal)
        return std::unexpected(CodecError{CodecErrc::kMuxWithoutSwitch, i});
      p.switch_index = single_switch;
      codec.mux_ranges_.push_back({s.mux_value, s.mux_value});
    }
    p.ranges_count = static_cast<std::uint32_t>(codec.mux_ranges_.size()) - p.ranges_begin;
    const dbc::Signal& sw = signals[p.switch_index];
    if (sw.mux_role != dbc::MuxRole::kMultiplexor &&
        sw.mux_role != dbc::MuxRole::kMultiplexedMultiplexor)
      return std::unexpected(CodecError{CodecErrc::kSwitchNotMultiplexor, i});
    if (sw.value_type != dbc::ValueType::kInteger)
      return std::unexpected(CodecError{CodecErrc::kFloatSwitch, p.switch_index});
  }

  // Depth of every signal in the switch tree (cycle check), then switches-first order.
  std::vector<std::uint16_t> depth(count, 0);
  for (std::uint16_t i = 0; i < count; ++i) {
    std::uint16_t d = 0;
    for (std::uint16_t j = codec.plans_[i].switch_index; j != kNoSignal;
         j = codec.plans_[j].switch_index) {
      if (++d > count) return std::unexpected(CodecError{CodecErrc::kMuxCycle, i});
    }
    depth[i] = d;
  }
  codec.order_.resize(count);
  for (std::uint16_t i = 0; i < count; ++i)
    codec.order_[i] = i;
  std::stable_sort(codec.order_.begin(), codec.order_.end(),
                   [&](std::uint16_t a, std::uint16_t b) { return depth[a] < depth[b]; });
  return codec;
}

// ============================================================================================
// Look-ups
// ============================================================================================

SignalHandle MessageCodec::handle_at(std::size_t index) const noexcept {
  return index < plans_.size() ? SignalHandle(static_cast<std::uint16_t>(index)) : SignalHandle();
}

std::expected<SignalHandle, CodecError> MessageCodec::find_signal(
    std::string_view name) const noexcept {
  for (std::size_t i = 0; i < message_.signals.size(); ++i)
    if (message_.signals[i].name == name) return SignalHandle(static_cast<std::uint16_t>(i));
  for (std::size_t i = 0; i < message_.signals.size(); ++i)
    if (display_name(message_.signals[i]) == name)
      return SignalHandle(static_cast<std::uint16_t>(i));
  return std::unexpected(CodecError{CodecErrc::kUnknownSignal});
}

const dbc::Signal& MessageCodec::signal(SignalHandle handle) const noexcept {
  return message_.signals[handle.index()];
}

bool MessageCodec::in_mux_ranges(const SignalPlan& plan, std::int64_t value) const noexcept {
  if (value < 0) return false;  // DBC mux values and SG_MUL_VAL_ ranges are non-negative
  const auto v = static_cast<std::uint64_t>(value);
  for (std::uint32_t k = 0; k < plan.ranges_count; ++k) {
    const dbc::MuxRange& r = mux_ranges_[plan.ranges_begin + k];
    if (v >= r.low && v <= r.high) return true;
  }
  return false;
}

bool MessageCodec::is_choice(const SignalPlan& plan, std::int64_t raw) const noexcept {
  const auto* b = choices_.data() + plan.choices_begin;
  const auto* e = b + plan.choices_count;
  const auto* it = std::lower_bound(
      b, e, raw, [](const detail::ChoiceEntry& c, std::int64_t v) { return c.value < v; });
  return it != e && it->value == raw;
}

const std::string* MessageCodec::choice_text(SignalHandle handle,
                                             std::uint64_t raw) const noexcept {
  if (!valid_handle(handle)) return nullptr;
  const SignalPlan& plan = plans_[handle.index()];
  if (plan.type != dbc::ValueType::kInteger) return nullptr;
  const std::int64_t v = pattern_value(raw);
  const auto* b = choices_.data() + plan.choices_begin;
  const auto* e = b + plan.choices_count;
  const auto* it = std::lower_bound(
      b, e, v, [](const detail::ChoiceEntry& c, std::int64_t x) { return c.value < x; });
  if (it == e || it->value != v) return nullptr;
  return &message_.signals[handle.index()].choices[it->index].text;
}

std::expected<std::uint64_t, CodecError> MessageCodec::find_choice(
    SignalHandle handle, std::string_view text) const noexcept {
  if (!valid_handle(handle)) return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  for (const dbc::ValueDescription& c : message_.signals[handle.index()].choices)
    if (c.text == text) return static_cast<std::uint64_t>(c.value);
  return std::unexpected(CodecError{CodecErrc::kUnknownChoice, handle.index()});
}

// ============================================================================================
// Hot path
// ============================================================================================

std::expected<bool, CodecError> MessageCodec::active_unchecked(
    std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept {
  // Walk up the switch chain; the build rejected cycles, so this ends.
  for (std::uint16_t i = index; plans_[i].switch_index != kNoSignal;) {
    const std::uint16_t sw = plans_[i].switch_index;
    const SignalPlan& sp = plans_[sw];
    if (payload.size() < sp.end_byte)
      return std::unexpected(CodecError{CodecErrc::kSignalOutsidePayload, sw});
    std::uint64_t raw = read_bits(sp, payload);
    if (sp.is_signed) raw = sign_extend(raw, sp.length);
    if (!in_mux_ranges(plans_[i], static_cast<std::int64_t>(raw))) return false;
    i = sw;
  }
  return true;
}

std::expected<bool, CodecError> MessageCodec::is_active(
    SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept {
  if (!valid_handle(handle)) return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  return active_unchecked(handle.index(), payload);
}

std::optional<CodecError> MessageCodec::access_error(
    std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept {
  if (payload.size() < plans_[index].end_byte)
    return CodecError{CodecErrc::kSignalOutsidePayload, index};
  const auto active = active_unchecked(index, payload);
  if (!active) return active.error();
  if (!*active) return CodecError{CodecErrc::kInactiveSignal, index};
  return std::nullopt;
}

double MessageCodec::to_physical(SignalHandle handle, std::uint64_t raw) const noexcept {
  if (!valid_handle(handle)) return std::numeric_limits<double>::quiet_NaN();
  const SignalPlan& p = plans_[handle.index()];
  return raw_to_number(p, raw) * p.factor + p.offset;
}

std::expected<std::uint64_t, CodecError> MessageCodec::integer_out_of_range(
    std::uint16_t index, double rounded, RangePolicy policy, EncodeStatus& status) const noexcept {
  const SignalPlan& p = plans_[index];
  if (p.factor == 0.0 || !std::isfinite(p.factor))
    return std::unexpected(CodecError{CodecErrc::kZeroFactor, index});
  // A raw value named by VAL_ (e.g. an SNA code) is accepted outside [min, max].
  const double bit_lo = p.is_signed ? -std::ldexp(1.0, p.length - 1) : 0.0;
  const double bit_hi = p.is_signed ? std::ldexp(1.0, p.length - 1) : std::ldexp(1.0, p.length);
  if (p.choices_count != 0 && rounded >= bit_lo && rounded < bit_hi) {
    const std::uint64_t pattern = integral_to_pattern(p, rounded);
    if (is_choice(p, pattern_value(pattern))) {
      status = EncodeStatus::kExact;
      return pattern;
    }
  }
  if (policy == RangePolicy::kStrict)
    return std::unexpected(CodecError{CodecErrc::kOutOfRange, index});
  status = EncodeStatus::kClamped;
  return rounded < p.lo ? p.raw_lo : p.raw_hi;
}

std::expected<std::uint64_t, CodecError> MessageCodec::float_to_raw(
    std::uint16_t index, double value, RangePolicy policy, EncodeStatus& status) const noexcept {
  const SignalPlan& p = plans_[index];
  status = EncodeStatus::kExact;
  if (std::isnan(value)) {
    if (p.has_range) return std::unexpected(CodecError{CodecErrc::kNotANumber, index});
  } else if (p.has_range) {
    const double tol = std::abs(p.factor) * kRangeTolerance;
    if (value < p.lo - tol || value > p.hi + tol) {
      if (policy == RangePolicy::kStrict)
        return std::unexpected(CodecError{CodecErrc::kOutOfRange, index});
      value = value < p.lo ? p.lo : p.hi;
      status = EncodeStatus::kClamped;
    }
  }
  if (p.factor == 0.0) return std::unexpected(CodecError{CodecErrc::kZeroFactor, index});
  double r = p.identity ? value : (value - p.offset) / p.factor;
  if (p.type == dbc::ValueType::kFloat64) return std::bit_cast<std::uint64_t>(r);
  if (std::isfinite(r) && std::abs(r) > static_cast<double>(FLT_MAX)) {
    if (policy == RangePolicy::kStrict)
      return std::unexpected(CodecError{CodecErrc::kOutOfRange, index});
    r = r < 0 ? -static_cast<double>(FLT_MAX) : static_cast<double>(FLT_MAX);
    status = EncodeStatus::kClamped;
  }
  return std::uint64_t{std::bit_cast<std::uint32_t>(static_cast<float>(r))};
}

std::expected<EncodeStatus, CodecError> MessageCodec::encode_raw(
    SignalHandle handle, std::uint64_t raw, std::span<std::uint8_t> payload,
    RangePolicy policy) const noexcept {
  if (!valid_handle(handle)) return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const std::uint16_t index = handle.index();
  const SignalPlan& p = plans_[index];
  if (payload.size() < p.end_byte || p.switch_index != kNoSignal)
    if (const auto e = access_error(index, payload)) return std::unexpected(*e);
  EncodeStatus status = EncodeStatus::kExact;
  if (p.type == dbc::ValueType::kInteger) {
    // The raw value must fit the bits (the DBC's [min, max] is about physical values).
    std::uint64_t lo = 0;
    std::uint64_t hi = p.mask;
    if (p.is_signed) {
      lo = sign_extend((p.mask >> 1) + 1, p.length);
      hi = p.mask >> 1;
    }
    if (pattern_less(p, raw, lo) || pattern_less(p, hi, raw)) {
      if (policy == RangePolicy::kStrict)
        return std::unexpected(CodecError{CodecErrc::kOutOfRange, index});
      raw = pattern_less(p, raw, lo) ? lo : hi;
      status = EncodeStatus::kClamped;
    }
  } else if (p.type == dbc::ValueType::kFloat32 && raw > 0xFFFFFFFFu) {
    return std::unexpected(CodecError{CodecErrc::kOutOfRange, index});  // not a float32 pattern
  }
  write_bits(p, raw & p.mask, payload);
  return status;
}

// ============================================================================================
// Whole frames
// ============================================================================================

std::expected<DecodedFrame, CodecError> MessageCodec::decode(std::span<const std::uint8_t> payload,
                                                             const DecodeOptions& options) const {
  enum : std::uint8_t { kUnknown, kActive, kInactive };
  const std::size_t count = plans_.size();
  std::vector<std::uint8_t> state(count, kUnknown);
  std::vector<std::uint64_t> raws(count, 0);
  std::vector<std::uint8_t> truncated(count, 0);

  DecodedFrame frame;
  frame.length_mismatch = payload.size() != message_.size;

  // Switches come before the signals they switch, so each switch's state is known in time.
  for (const std::uint16_t i : order_) {
    const SignalPlan& p = plans_[i];
    bool active = true;
    if (p.switch_index != kNoSignal) {
      const std::uint16_t sw = p.switch_index;
      active = state[sw] == kActive && !truncated[sw] &&
               in_mux_ranges(p, static_cast<std::int64_t>(raws[sw]));
    }
    if (!active) {
      state[i] = kInactive;
      continue;
    }
    state[i] = kActive;
    if (payload.size() < p.end_byte) {
      if (!options.allow_truncated)
        return std::unexpected(CodecError{CodecErrc::kSignalOutsidePayload, i});
      truncated[i] = 1;
      continue;
    }
    const std::uint64_t bits = read_bits(p, payload);
    raws[i] = p.is_signed ? sign_extend(bits, p.length) : bits;
  }

  if (!options.allow_overlap) {
    std::array<std::uint64_t, 8> used{};
    for (std::uint16_t i = 0; i < count; ++i) {
      if (state[i] != kActive) continue;
      for (std::size_t w = 0; w < used.size(); ++w) {
        if (used[w] & bit_masks_[i][w])
          return std::unexpected(CodecError{CodecErrc::kOverlappingSignals, i});
        used[w] |= bit_masks_[i][w];
      }
    }
  }

  for (std::uint16_t i = 0; i < count; ++i) {
    if (state[i] != kActive) continue;
    const SignalHandle h(i);
    if (truncated[i]) {
      frame.truncated.push_back(h);
      continue;
    }
    const SignalPlan& p = plans_[i];
    frame.signals.push_back({h, &message_.signals[i], raws[i],
                             raw_to_number(p, raws[i]) * p.factor + p.offset,
                             choice_text(h, raws[i])});
    const dbc::MuxRole role = message_.signals[i].mux_role;
    if (role == dbc::MuxRole::kMultiplexor || role == dbc::MuxRole::kMultiplexedMultiplexor) {
      bool selects = false;
      for (std::uint16_t c = 0; c < count && !selects; ++c)
        selects = plans_[c].switch_index == i &&
                  in_mux_ranges(plans_[c], static_cast<std::int64_t>(raws[i]));
      if (!selects) frame.unused_mux_values.push_back({h, static_cast<std::int64_t>(raws[i])});
    }
  }
  return frame;
}

std::expected<EncodeReport, CodecError> MessageCodec::encode(std::span<const SignalValue> values,
                                                             std::span<std::uint8_t> out,
                                                             const EncodeOptions& options) const {
  if (out.size() < message_.size) return std::unexpected(CodecError{CodecErrc::kBufferTooSmall});
  const auto payload = out.first(message_.size);
  std::fill(payload.begin(), payload.end(), std::uint8_t{0});

  std::vector<const SignalValue*> given(plans_.size(), nullptr);
  for (const SignalValue& v : values) {
    if (!valid_handle(v.handle)) return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
    if (given[v.handle.index()])
      return std::unexpected(CodecError{CodecErrc::kDuplicateSignal, v.handle.index()});
    given[v.handle.index()] = &v;
  }

  EncodeReport report;
  for (const std::uint16_t i : order_) {
    const SignalHandle h(i);
    const auto active = active_unchecked(i, payload);
    if (!active) return std::unexpected(active.error());
    if (!*active) {
      if (given[i]) return std::unexpected(CodecError{CodecErrc::kInactiveSignal, i});
      continue;
    }
    std::expected<EncodeStatus, CodecError> status;
    if (given[i]) {
      status = encode_physical(h, given[i]->physical, payload, options.range);
    } else if (options.use_start_values) {
      std::uint64_t raw = 0;
      if (const auto* a = find_attribute(message_.signals[i], "GenSigStartValue")) {
        if (const auto* iv = std::get_if<std::int64_t>(a)) raw = static_cast<std::uint64_t>(*iv);
        if (const auto* dv = std::get_if<double>(a); dv && std::isfinite(*dv))
          raw = integral_to_pattern(plans_[i], std::round(*dv));
      }
      if (plans_[i].type == dbc::ValueType::kFloat32)
        raw = std::bit_cast<std::uint32_t>(static_cast<float>(static_cast<std::int64_t>(raw)));
      else if (plans_[i].type == dbc::ValueType::kFloat64)
        raw = std::bit_cast<std::uint64_t>(static_cast<double>(static_cast<std::int64_t>(raw)));
      status = encode_raw(h, raw, payload, options.range);
      report.defaulted.push_back(h);
    } else {
      return std::unexpected(CodecError{CodecErrc::kMissingSignal, i});
    }
    if (!status) return std::unexpected(status.error());
    if (*status == EncodeStatus::kClamped) report.clamped.push_back(h);
  }
  return report;
}

std::vector<std::uint32_t> MessageCodec::signal_bits(SignalHandle handle) const {
  std::vector<std::uint32_t> bits;
  if (!valid_handle(handle)) return bits;
  const SignalPlan& p = plans_[handle.index()];
  bits.reserve(p.length);
  for (std::uint32_t k = 0; k < p.length; ++k) {
    if (p.big_endian) {
      const std::uint32_t q = p.lsb_pos - (p.length - 1) + k;  // network order, MSB first
      bits.push_back(8 * (q / 8) + 7 - q % 8);
    } else {
      bits.push_back(p.lsb_pos + p.length - 1 - k);
    }
  }
  return bits;
}

std::string MessageCodec::describe(const CodecError& error) const {
  if (error.signal < message_.signals.size())
    return fmt::format("signal '{}': {}", display_name(message_.signals[error.signal]),
                       to_string(error.code));
  return std::string(to_string(error.code));
}

// ============================================================================================
// Database
// ============================================================================================

namespace {
std::uint64_t id_key(std::uint32_t id, bool extended) noexcept {
  return (std::uint64_t{extended} << 32) | id;
}
}  // namespace

DatabaseCodec DatabaseCodec::build(const dbc::Database& database) {
  DatabaseCodec db;
  for (const dbc::Message& m : database.messages) {
    auto codec = MessageCodec::build(m);
    if (!codec) {
      db.broken_.push_back({m, codec.error()});
      continue;
    }
    db.by_id_.emplace_back(id_key(m.id, m.extended), static_cast<std::uint32_t>(db.codecs_.size()));
    db.codecs_.push_back(std::move(*codec));
  }
  // First definition wins for duplicate ids (the parser rejects them in strict mode).
  std::stable_sort(db.by_id_.begin(), db.by_id_.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  return db;
}

const MessageCodec* DatabaseCodec::find(std::uint32_t id, bool extended) const noexcept {
  const std::uint64_t key = id_key(id, extended);
  const auto it = std::lower_bound(by_id_.begin(), by_id_.end(), key,
                                   [](const auto& e, std::uint64_t k) { return e.first < k; });
  return it != by_id_.end() && it->first == key ? &codecs_[it->second] : nullptr;
}

const MessageCodec* DatabaseCodec::find(std::string_view name) const noexcept {
  for (const MessageCodec& c : codecs_)
    if (c.message().name == name) return &c;
  for (const MessageCodec& c : codecs_)
    if (display_name(c.message()) == name) return &c;
  return nullptr;
}

const DatabaseCodec::BrokenMessage* DatabaseCodec::find_broken(std::uint32_t id,
                                                               bool extended) const noexcept {
  for (const BrokenMessage& b : broken_)
    if (b.message.id == id && b.message.extended == extended) return &b;
  return nullptr;
}

std::expected<const MessageCodec*, CodecError> DatabaseCodec::for_frame(
    const CanFrame& frame) const noexcept {
  if (frame.remote || frame.error) return std::unexpected(CodecError{CodecErrc::kNotADataFrame});
  if (const MessageCodec* c = find(frame.id, frame.extended)) return c;
  if (find_broken(frame.id, frame.extended))
    return std::unexpected(CodecError{CodecErrc::kBrokenMessage});
  return std::unexpected(CodecError{CodecErrc::kUnknownFrame});
}

}  // namespace agw::protocol
