// Signal codec: layout plans, hot-path encode/decode, whole-frame decode/encode.
#include "protocol/codec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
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

using detail::load_le;
using detail::store_le;

std::uint64_t load_be(const std::uint8_t* p) noexcept {
  return std::byteswap(load_le(p));
}
void store_be(std::uint8_t* p, std::uint64_t v) noexcept {
  store_le(p, std::byteswap(v));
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
  codec.count_ = count;
  codec.plans_.resize(count);
  codec.start_raw_.assign(count, 0);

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
    p.extend_mask = p.is_signed ? ~std::uint64_t{0} : p.mask;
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
    p.lsb_pos = static_cast<std::uint16_t>(p.big_endian ? last_pos : first_pos);
    p.first_byte = static_cast<std::uint8_t>(first_pos / 8);
    p.end_byte = static_cast<std::uint8_t>(last_pos / 8 + 1);
    p.nine_bytes = p.end_byte - p.first_byte == 9;
    p.first_word = p.end_byte <= 8;
    if (p.first_word) {
      p.shift0 = static_cast<std::uint8_t>(p.big_endian ? 63 - last_pos : first_pos);
      // Both shifts are < 64: shift0 + length ≤ 64 and length ≥ 1.
      p.ctl = static_cast<std::uint32_t>(64 - p.shift0 - s.length) |
              (static_cast<std::uint32_t>(64 - s.length) << 8);
    }
    if (p.big_endian) p.ctl |= SignalPlan::kCtlMotorola;
    p.identity = s.factor == 1.0 && s.offset == 0.0;
    if (p.nine_bytes)
      p.shift9 = static_cast<std::uint8_t>(p.big_endian ? 7 - last_pos % 8 : first_pos % 8);
    codec.end_byte_ = std::max(codec.end_byte_, p.end_byte);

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
      p.fast_encode = s.length <= 53;  // the limits and every raw value are exact int64s
      if (p.fast_encode) {
        p.int_lo = static_cast<std::int64_t>(lo);
        p.int_hi = static_cast<std::int64_t>(hi);
      }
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
    p.has_choices = p.choices_count != 0;
    std::stable_sort(codec.choices_.begin() + p.choices_begin, codec.choices_.end(),
                     [](const auto& x, const auto& y) { return x.value < y.value; });

    // GenSigStartValue (raw) as the pattern a whole-frame encode writes for a missing signal.
    std::uint64_t start = 0;
    if (const auto* a = find_attribute(s, "GenSigStartValue")) {
      if (const auto* iv = std::get_if<std::int64_t>(a)) start = static_cast<std::uint64_t>(*iv);
      if (const auto* dv = std::get_if<double>(a); dv && std::isfinite(*dv))
        start = integral_to_pattern(p, std::round(*dv));
    }
    if (p.type == dbc::ValueType::kFloat32)
      start = std::bit_cast<std::uint32_t>(static_cast<float>(static_cast<std::int64_t>(start)));
    else if (p.type == dbc::ValueType::kFloat64)
      start = std::bit_cast<std::uint64_t>(static_cast<double>(static_cast<std::int64_t>(start)));
    codec.start_raw_[i] = start;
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
  codec.compile_frame_paths();
  return codec;
}

void MessageCodec::compile_frame_paths() {
  const auto& signals = message_.signals;
  const auto count = static_cast<std::uint16_t>(signals.size());
  // Per switch, the values that select one of its signals: sorted and merged, so that a
  // whole-frame decode tells "mux value without signals" with a binary search.
  for (std::uint16_t sw = 0; sw < count; ++sw) {
    const dbc::MuxRole role = signals[sw].mux_role;
    if (role != dbc::MuxRole::kMultiplexor && role != dbc::MuxRole::kMultiplexedMultiplexor)
      continue;
    SignalPlan& sp = plans_[sw];
    sp.selects_begin = static_cast<std::uint32_t>(selects_.size());
    for (std::uint16_t c = 0; c < count; ++c) {
      if (plans_[c].switch_index != sw) continue;
      const auto* r = mux_ranges_.data() + plans_[c].ranges_begin;
      selects_.insert(selects_.end(), r, r + plans_[c].ranges_count);
    }
    const auto first = selects_.begin() + sp.selects_begin;
    std::sort(first, selects_.end(),
              [](const dbc::MuxRange& a, const dbc::MuxRange& b) { return a.low < b.low; });
    auto out = first;
    for (auto in = first; in != selects_.end(); ++in) {
      if (out != first && in->low <= (out - 1)->high + ((out - 1)->high != UINT64_MAX ? 1 : 0)) {
        (out - 1)->high = std::max((out - 1)->high, in->high);
      } else {
        *out++ = *in;
      }
    }
    selects_.erase(out, selects_.end());
    sp.selects_count = static_cast<std::uint32_t>(selects_.size()) - sp.selects_begin;
  }

  // The one-load path: always-present integers in bytes 0..7 that fit int64.
  bool all_fast = true;
  bool has_switch = false;
  std::uint64_t used = 0;
  bool disjoint = true;
  for (std::uint16_t i = 0; i < count; ++i) {
    SignalPlan& p = plans_[i];
    const bool fast = p.first_word && p.type == dbc::ValueType::kInteger &&
                      p.switch_index == kNoSignal && (p.is_signed || p.length < 64);
    if (fast) p.ctl |= SignalPlan::kCtlOneLoad;
    all_fast = all_fast && fast;
    has_switch = has_switch || signals[i].mux_role == dbc::MuxRole::kMultiplexor ||
                 signals[i].mux_role == dbc::MuxRole::kMultiplexedMultiplexor;
    if (fast) {
      // Occupancy in the little-endian word of bytes 0..7 (= DBC bit numbers).
      const std::uint64_t field = p.mask << p.shift0;
      const std::uint64_t bits = p.big_endian ? std::byteswap(field) : field;
      disjoint = disjoint && (used & bits) == 0;
      used |= bits;
    }
  }
  one_load_ = all_fast && !has_switch;
  one_store_ = one_load_ && disjoint;
  if (!one_load_) return;

  // The compiled whole-frame decode: one slot per signal, in DBC order.
  bool any_intel = false;
  bool any_motorola = false;
  for (const SignalPlan& p : plans_)
    (p.big_endian ? any_motorola : any_intel) = true;
  slot_order_ = any_intel && any_motorola ? detail::kOrderMixed
                : any_motorola            ? detail::kOrderMotorola
                                          : detail::kOrderIntel;
  slots_.resize(count);
  for (std::uint16_t i = 0; i < count; ++i) {
    const SignalPlan& p = plans_[i];
    detail::FastSlot& slot = slots_[i];
    slot.factor = p.factor;
    slot.offset = p.offset;
    slot.extend_mask = p.extend_mask;
    slot.ctl = p.ctl;
    if (p.has_choices) slot.ctl |= detail::FastSlot::kSlotChoices;
    if (p.has_choices && p.length <= 8) {
      slot.ctl |= detail::FastSlot::kSlotDense | (std::uint32_t{p.length} << 24);
      slot.dense_begin = static_cast<std::uint32_t>(dense_choices_.size());
      for (std::uint64_t bits = 0; bits < (std::uint64_t{1} << p.length); ++bits)
        dense_choices_.push_back(
            choice_index_unchecked(i, p.is_signed ? sign_extend(bits, p.length) : bits));
    }
  }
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

const std::string* MessageCodec::choice_unchecked(std::uint16_t index,
                                                  std::uint64_t raw) const noexcept {
  const std::uint16_t c = choice_index_unchecked(index, raw);
  return c == kNoChoice ? nullptr : &message_.signals[index].choices[c].text;
}

std::uint16_t MessageCodec::choice_index_unchecked(std::uint16_t index,
                                                   std::uint64_t raw) const noexcept {
  const SignalPlan& plan = plans_[index];
  if (plan.choices_count == 0 || plan.type != dbc::ValueType::kInteger) return kNoChoice;
  const std::int64_t v = pattern_value(raw);
  const auto* b = choices_.data() + plan.choices_begin;
  const auto* e = b + plan.choices_count;
  const detail::ChoiceEntry* it = b;
  if (plan.choices_count <= 8) {  // most VAL_ tables: a short scan beats the binary search
    while (it != e && it->value < v)
      ++it;
  } else {
    it = std::lower_bound(b, e, v,
                          [](const detail::ChoiceEntry& c, std::int64_t x) { return c.value < x; });
  }
  if (it == e || it->value != v) return kNoChoice;
  return static_cast<std::uint16_t>(it->index);
}

const std::string* MessageCodec::choice_text(SignalHandle handle,
                                             std::uint64_t raw) const noexcept {
  if (!valid_handle(handle)) return nullptr;
  return choice_unchecked(handle.index(), raw);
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

std::expected<std::uint64_t, CodecError> MessageCodec::decode_raw_general(
    std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept {
  const SignalPlan& p = plans_[index];
  if (payload.size() < p.end_byte || p.switch_index != kNoSignal)
    if (const auto e = access_error(index, payload)) return std::unexpected(*e);
  const std::uint64_t bits = read_bits(p, payload);
  return p.is_signed ? sign_extend(bits, p.length) : bits;
}

std::expected<double, CodecError> MessageCodec::decode_physical_general(
    std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept {
  const auto raw = decode_raw_general(index, payload);
  if (!raw) return std::unexpected(raw.error());
  const SignalPlan& p = plans_[index];
  return raw_to_number(p, *raw) * p.factor + p.offset;
}

std::expected<EncodeStatus, CodecError> MessageCodec::encode_physical_general(
    std::uint16_t index, double value, std::span<std::uint8_t> payload,
    RangePolicy policy) const noexcept {
  const SignalPlan& p = plans_[index];
  if (payload.size() < p.end_byte || p.switch_index != kNoSignal)
    if (const auto e = access_error(index, payload)) return std::unexpected(*e);
  EncodeStatus status = EncodeStatus::kExact;
  const auto raw = to_raw(SignalHandle(index), value, policy, &status);
  if (!raw) return std::unexpected(raw.error());
  write_bits(p, *raw & p.mask, payload);
  return status;
}

std::expected<std::uint64_t, CodecError> MessageCodec::to_raw_general(
    std::uint16_t index, double value, RangePolicy policy, EncodeStatus* status) const noexcept {
  const SignalPlan& p = plans_[index];
  EncodeStatus st = EncodeStatus::kExact;
  std::expected<std::uint64_t, CodecError> raw;
  if (p.type != dbc::ValueType::kInteger) {
    raw = float_to_raw(index, value, policy, st);
  } else if (value != value) {
    return std::unexpected(CodecError{CodecErrc::kNotANumber, index});
  } else {
    const double r = p.identity ? value : (value - p.offset) / p.factor;  // factor 0: ±inf/NaN
    const double rounded = detail::round_half_away(r);
    if (rounded >= p.lo && rounded <= p.hi) {
      raw = integral_to_pattern(p, rounded);
      // Above 2^53 the limits are not exact doubles: keep the pattern inside them.
      if (p.length > 53) {
        if (pattern_less(p, *raw, p.raw_lo)) raw = p.raw_lo;
        if (pattern_less(p, p.raw_hi, *raw)) raw = p.raw_hi;
      }
    } else {
      raw = integer_out_of_range(index, rounded, policy, st);
    }
  }
  if (raw && status) *status = st;
  return raw;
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
  const auto fitted = fit_to_bits(index, raw, policy);
  if (!fitted) return std::unexpected(fitted.error());
  write_bits(p, fitted->raw & p.mask, payload);
  return fitted->status;
}

std::expected<MessageCodec::FittedRaw, CodecError> MessageCodec::fit_to_bits(
    std::uint16_t index, std::uint64_t raw, RangePolicy policy) const noexcept {
  const SignalPlan& p = plans_[index];
  if (p.type == dbc::ValueType::kInteger) {
    // The raw value must fit the bits (the DBC's [min, max] is about physical values).
    const std::uint64_t lo = p.is_signed ? sign_extend((p.mask >> 1) + 1, p.length) : 0;
    const std::uint64_t hi = p.is_signed ? p.mask >> 1 : p.mask;
    if (pattern_less(p, raw, lo) || pattern_less(p, hi, raw)) {
      if (policy == RangePolicy::kStrict)
        return std::unexpected(CodecError{CodecErrc::kOutOfRange, index});
      return FittedRaw{pattern_less(p, raw, lo) ? lo : hi, EncodeStatus::kClamped};
    }
  } else if (p.type == dbc::ValueType::kFloat32 && raw > 0xFFFFFFFFu) {
    return std::unexpected(CodecError{CodecErrc::kOutOfRange, index});  // not a float32 pattern
  }
  return FittedRaw{raw, EncodeStatus::kExact};
}

bool MessageCodec::selects_something(const SignalPlan& switch_plan,
                                     std::uint64_t raw) const noexcept {
  if (static_cast<std::int64_t>(raw) < 0) return false;  // mux values are non-negative
  const auto* b = selects_.data() + switch_plan.selects_begin;
  const auto* e = b + switch_plan.selects_count;
  const auto* it = std::upper_bound(
      b, e, raw, [](std::uint64_t v, const dbc::MuxRange& r) { return v < r.low; });
  return it != b && raw <= (it - 1)->high;
}

// ============================================================================================
// Whole frames
// ============================================================================================

namespace {

/// The raw pattern of a slot's signal. Order: the byte order of every signal of the message
/// (kOrderIntel, kOrderMotorola), decided at build time, or kOrderMixed (a select per signal).
template <std::uint8_t Order>
[[gnu::always_inline]] inline std::uint64_t slot_raw(const detail::FastSlot& s, std::uint64_t le,
                                                     std::uint64_t be) noexcept {
  std::uint64_t w = le;
  if constexpr (Order == detail::kOrderMotorola) w = be;
  if constexpr (Order == detail::kOrderMixed)
    w = (s.ctl & detail::SignalPlan::kCtlMotorola) ? be : le;
  const auto top = static_cast<std::int64_t>(w << (s.ctl & 63u));
  return static_cast<std::uint64_t>(top >> ((s.ctl >> 8) & 63u)) & s.extend_mask;
}

/// Runs body.template operator()<Order>() for the message's byte order.
template <typename Body>
[[gnu::always_inline]] inline void with_order(std::uint8_t order, Body&& body) {
  switch (order) {
    case detail::kOrderIntel:
      body.template operator()<detail::kOrderIntel>();
      break;
    case detail::kOrderMotorola:
      body.template operator()<detail::kOrderMotorola>();
      break;
    default:
      body.template operator()<detail::kOrderMixed>();
      break;
  }
}

}  // namespace

void MessageCodec::decode_one_load(std::uint64_t le, std::size_t payload_size,
                                   DecodedFrame& frame) const {
  if (frame.signals.size() != count_) [[unlikely]] {
    frame.reserve(count_);  // room for the general path's lists too
    frame.signals.resize(count_);
  }
  frame.length_mismatch = payload_size != message_.size;
  frame.unused_mux_values.clear();
  frame.truncated.clear();
  DecodedSignal* out = frame.signals.data();
  const dbc::Signal* signals = message_.signals.data();
  const detail::FastSlot* slots = slots_.data();
  const std::uint16_t* dense = dense_choices_.data();
  const std::uint64_t be = std::byteswap(le);
  with_order(slot_order_, [&]<std::uint8_t Order>() {
    for (std::uint16_t i = 0; i < count_; ++i) {
      const detail::FastSlot& s = slots[i];
      const std::uint64_t raw = slot_raw<Order>(s, le, be);
      DecodedSignal& d = out[i];
      d.handle = SignalHandle(i);
      d.signal = signals + i;
      d.raw = raw;
      d.physical = static_cast<double>(static_cast<std::int64_t>(raw)) * s.factor + s.offset;
      const std::string* choice = nullptr;
      if (s.ctl & detail::FastSlot::kSlotChoices) {
        std::uint16_t c;
        if (s.ctl & detail::FastSlot::kSlotDense)
          c = dense[s.dense_begin + (raw & ((std::uint64_t{1} << (s.ctl >> 24)) - 1))];
        else
          c = choice_index_unchecked(i, raw);
        if (c != kNoChoice) choice = &signals[i].choices[c].text;
      }
      d.choice = choice;
    }
  });
}

void MessageCodec::decode_one_load(std::uint64_t le, SignalValue* values) const noexcept {
  const detail::FastSlot* slots = slots_.data();
  const std::uint64_t be = std::byteswap(le);
  with_order(slot_order_, [&]<std::uint8_t Order>() {
#pragma GCC unroll 2
    for (std::uint16_t i = 0; i < count_; ++i) {
      const detail::FastSlot& s = slots[i];
      const std::uint64_t raw = slot_raw<Order>(s, le, be);
      values[i] = {SignalHandle(i),
                   static_cast<double>(static_cast<std::int64_t>(raw)) * s.factor + s.offset};
    }
  });
}

template <typename OnSignal, typename OnBeyond>
std::optional<CodecError> MessageCodec::visit_active(std::span<const std::uint8_t> payload,
                                                     const DecodeOptions& options,
                                                     OnSignal&& on_signal,
                                                     OnBeyond&& on_beyond) const {
  // A signal is active when every switch up its chain lies within the payload and selects it.
  auto active = [&](std::uint16_t i) {
    for (std::uint16_t j = i; plans_[j].switch_index != kNoSignal;) {
      const std::uint16_t sw = plans_[j].switch_index;
      const SignalPlan& sp = plans_[sw];
      if (payload.size() < sp.end_byte) return false;
      std::uint64_t raw = read_bits(sp, payload);
      if (sp.is_signed) raw = sign_extend(raw, sp.length);
      if (!in_mux_ranges(plans_[j], static_cast<std::int64_t>(raw))) return false;
      j = sw;
    }
    return true;
  };
  if (!options.allow_truncated && payload.size() < end_byte_) {
    // The first active signal beyond the payload, switches before the signals they switch.
    for (const std::uint16_t i : order_)
      if (payload.size() < plans_[i].end_byte && active(i))
        return CodecError{CodecErrc::kSignalOutsidePayload, i};
  }
  for (std::uint16_t i = 0; i < count_; ++i) {
    const SignalPlan& p = plans_[i];
    if (p.switch_index != kNoSignal && !active(i)) continue;
    if (payload.size() < p.end_byte) {
      on_beyond(i);
      continue;
    }
    std::uint64_t raw = read_bits(p, payload);
    if (p.is_signed) raw = sign_extend(raw, p.length);
    on_signal(i, raw);
  }
  return std::nullopt;
}

std::expected<void, CodecError> MessageCodec::decode_general(std::span<const std::uint8_t> payload,
                                                             DecodedFrame& frame,
                                                             const DecodeOptions& options) const {
  frame.reserve(count_);  // a no-op once the frame has held this message
  frame.clear();
  frame.length_mismatch = payload.size() != message_.size;
  const auto error = visit_active(
      payload, options,
      [&](std::uint16_t i, std::uint64_t raw) {
        const SignalPlan& p = plans_[i];
        const SignalHandle h(i);
        frame.signals.push_back({h, &message_.signals[i], raw,
                                 raw_to_number(p, raw) * p.factor + p.offset,
                                 choice_unchecked(i, raw)});
        const dbc::MuxRole role = message_.signals[i].mux_role;
        if ((role == dbc::MuxRole::kMultiplexor || role == dbc::MuxRole::kMultiplexedMultiplexor) &&
            !selects_something(p, raw))
          frame.unused_mux_values.push_back({h, static_cast<std::int64_t>(raw)});
      },
      [&](std::uint16_t i) { frame.truncated.push_back(SignalHandle(i)); });
  if (error) return std::unexpected(*error);
  return {};
}

std::expected<std::size_t, CodecError> MessageCodec::decode_general(
    std::span<const std::uint8_t> payload, std::span<SignalValue> values,
    const DecodeOptions& options) const noexcept {
  std::size_t n = 0;
  const auto error = visit_active(
      payload, options,
      [&](std::uint16_t i, std::uint64_t raw) {
        const SignalPlan& p = plans_[i];
        values[n++] = {SignalHandle(i), raw_to_number(p, raw) * p.factor + p.offset};
      },
      [](std::uint16_t) {});
  if (error) return std::unexpected(*error);
  return n;
}

std::expected<DecodedFrame, CodecError> MessageCodec::decode(std::span<const std::uint8_t> payload,
                                                             const DecodeOptions& options) const {
  DecodedFrame frame;
  if (auto r = decode(payload, frame, options); !r) return std::unexpected(r.error());
  return frame;
}

std::expected<std::uint64_t, CodecError> MessageCodec::encode_slow_value(
    std::uint16_t index, const SignalValue* given, EncodeReport& report,
    const EncodeOptions& options) const {
  // Out of range, NaN, a wide signal, a missing one: what to_raw and start values do.
  EncodeStatus status = EncodeStatus::kExact;
  std::expected<std::uint64_t, CodecError> raw;
  if (given) {
    raw = to_raw_general(index, given->physical, options.range, &status);
  } else if (options.use_start_values) {
    const auto fitted = fit_to_bits(index, start_raw_[index], options.range);
    if (fitted) {
      raw = fitted->raw;
      status = fitted->status;
    } else {
      raw = std::unexpected(fitted.error());
    }
    report.defaulted.push_back(SignalHandle(index));
  } else {
    return std::unexpected(CodecError{CodecErrc::kMissingSignal, index});
  }
  if (raw && status == EncodeStatus::kClamped) report.clamped.push_back(SignalHandle(index));
  return raw;
}

std::expected<void, CodecError> MessageCodec::encode_general(std::span<const SignalValue> values,
                                                             std::span<std::uint8_t> out,
                                                             EncodeReport& report,
                                                             const EncodeOptions& options) const {
  report.clear();
  if (out.size() < message_.size) return std::unexpected(CodecError{CodecErrc::kBufferTooSmall});
  const auto payload = out.first(message_.size);
  std::fill(payload.begin(), payload.end(), std::uint8_t{0});
  report.reserve(count_);
  // Which value belongs to which signal: a table on the stack for messages of up to 256 signals
  // (all real ones), a scan of the values beyond.
  constexpr std::size_t kTable = 256;
  constexpr std::uint16_t kNone = 0xFFFF;
  const std::size_t count = plans_.size();
  const bool table = count <= kTable && values.size() < kNone;
  std::array<std::uint16_t, kTable> index{};
  if (table) std::fill_n(index.begin(), count, kNone);
  for (std::size_t k = 0; k < values.size(); ++k) {
    const SignalValue& v = values[k];
    if (!valid_handle(v.handle)) return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
    const std::uint16_t i = v.handle.index();
    bool duplicate = false;
    if (table) {
      duplicate = index[i] != kNone;
      index[i] = static_cast<std::uint16_t>(k);
    } else {
      for (std::size_t j = 0; j < k && !duplicate; ++j)
        duplicate = values[j].handle == v.handle;
    }
    if (duplicate) return std::unexpected(CodecError{CodecErrc::kDuplicateSignal, i});
  }
  auto value_of = [&](std::uint16_t i) -> const SignalValue* {
    if (table) return index[i] == kNone ? nullptr : &values[index[i]];
    for (const SignalValue& v : values)
      if (v.handle.index() == i) return &v;
    return nullptr;
  };

  for (const std::uint16_t i : order_) {
    const SignalHandle h(i);
    const SignalValue* given = value_of(i);
    const auto active = active_unchecked(i, payload);
    if (!active) return std::unexpected(active.error());
    if (!*active) {
      if (given) return std::unexpected(CodecError{CodecErrc::kInactiveSignal, i});
      continue;
    }
    std::expected<EncodeStatus, CodecError> status;
    if (given) {
      status = encode_physical(h, given->physical, payload, options.range);
    } else if (options.use_start_values) {
      status = encode_raw(h, start_raw_[i], payload, options.range);
      report.defaulted.push_back(h);
    } else {
      return std::unexpected(CodecError{CodecErrc::kMissingSignal, i});
    }
    if (!status) return std::unexpected(status.error());
    if (*status == EncodeStatus::kClamped) report.clamped.push_back(h);
  }
  return {};
}

std::expected<EncodeReport, CodecError> MessageCodec::encode(std::span<const SignalValue> values,
                                                             std::span<std::uint8_t> out,
                                                             const EncodeOptions& options) const {
  EncodeReport report;
  if (auto r = encode(values, out, report, options); !r) return std::unexpected(r.error());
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

namespace {
std::size_t id_slot(std::uint64_t key, std::size_t mask) noexcept {
  return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 32) & mask;
}
}  // namespace

DatabaseCodec DatabaseCodec::build(const dbc::Database& database) {
  DatabaseCodec db;
  std::size_t capacity = 16;
  while (capacity < 2 * database.messages.size())
    capacity *= 2;
  db.by_id_.assign(capacity, {0, 0});
  for (const dbc::Message& m : database.messages) {
    auto codec = MessageCodec::build(m);
    if (!codec) {
      db.broken_.push_back({m, codec.error()});
      continue;
    }
    // First definition wins for duplicate ids (the parser rejects them in strict mode).
    const std::uint64_t key = id_key(m.id, m.extended);
    for (std::size_t slot = id_slot(key, capacity - 1);; slot = (slot + 1) & (capacity - 1)) {
      auto& entry = db.by_id_[slot];
      if (entry.second == 0) {
        entry = {key, static_cast<std::uint32_t>(db.codecs_.size()) + 1};
        break;
      }
      if (entry.first == key) break;
    }
    db.max_signal_count_ = std::max(db.max_signal_count_, codec->signal_count());
    db.codecs_.push_back(std::move(*codec));
  }
  return db;
}

const MessageCodec* DatabaseCodec::find(std::uint32_t id, bool extended) const noexcept {
  if (by_id_.empty()) return nullptr;  // a default-constructed DatabaseCodec
  const std::uint64_t key = id_key(id, extended);
  const std::size_t mask = by_id_.size() - 1;
  for (std::size_t slot = id_slot(key, mask);; slot = (slot + 1) & mask) {
    const auto& entry = by_id_[slot];
    if (entry.second == 0) return nullptr;
    if (entry.first == key) return &codecs_[entry.second - 1];
  }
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
