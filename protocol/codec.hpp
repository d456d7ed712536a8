// protocol/codec.hpp — signal codec: DBC message layouts turned into precomputed shift/mask plans,
// and the encode/decode calls the gateway (hot path) and dbc-tool (whole frames) use.
//
// Contract:
//  * MessageCodec::build(message) validates the layout once (lengths, float types, multiplexing)
//    and precomputes one plan per signal; the codec keeps its own copy of the message.
//  * Hot path — find_signal() once at start-up, then decode_raw / decode_physical / encode_raw /
//    encode_physical / is_active with the handle: noexcept, no heap allocation, no I/O, no locks.
//    They read and write only the bytes of the given span; a signal (or its multiplexor switch)
//    that does not fit the span is reported as kSignalOutsidePayload, never read out of bounds.
//  * Raw values are 64-bit patterns: unsigned signals zero-extended, signed signals sign-extended
//    (static_cast<std::int64_t> gives the value), float signals the IEEE bits of the raw float.
//  * physical = raw · factor + offset. Encoding rounds (value − offset) / factor to the nearest
//    integer (halfway cases away from zero). The range is [min, max] of the DBC (none when both
//    are 0) intersected with what the bits can hold; a raw value named by a VAL_ entry is always
//    accepted. Out of range: RangePolicy::kStrict → kOutOfRange, nothing written;
//    RangePolicy::kClamp → the nearest limit is written and EncodeStatus::kClamped returned.
//  * Multiplexing: `mN` signals are switched by the message's single `M` signal; SG_MUL_VAL_
//    (extended multiplexing) names the switch and value ranges explicitly and replaces N; `mNM`
//    switches cascade (an `M` signal that SG_MUL_VAL_ lists as switched counts as `mNM`). A switch
//    value is its raw integer value. A multiplexed signal is read and written only when its
//    switches select it (kInactiveSignal otherwise): encode switches first.
//  * decode() of a whole frame (allocates; for tools) returns the active signals in DBC order;
//    a switch value that selects no signal is reported in unused_mux_values, not decoded as
//    garbage; active signals that share bits make the frame ambiguous (kOverlappingSignals).
#pragma once

#include <array>
#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "protocol/can_frame.hpp"
#include "protocol/codec_plan.hpp"
#include "protocol/dbc/model.hpp"
#include "protocol/errors.hpp"

namespace agw::protocol {

struct CodecError {
  CodecErrc code{};
  std::uint16_t signal = kNoSignal;  ///< index in dbc::Message::signals, kNoSignal if none
  friend bool operator==(const CodecError&, const CodecError&) = default;
};

/// Names one signal of one MessageCodec; cheap to copy. Obtained from find_signal().
class SignalHandle {
 public:
  constexpr SignalHandle() noexcept = default;
  [[nodiscard]] constexpr bool valid() const noexcept { return index_ != kNoSignal; }
  [[nodiscard]] constexpr std::uint16_t index() const noexcept { return index_; }
  friend constexpr bool operator==(SignalHandle, SignalHandle) noexcept = default;

 private:
  friend class MessageCodec;
  constexpr explicit SignalHandle(std::uint16_t index) noexcept : index_(index) {}
  std::uint16_t index_ = kNoSignal;
};

enum class RangePolicy : std::uint8_t {
  kStrict,  ///< out-of-range value → kOutOfRange, buffer unchanged
  kClamp,   ///< out-of-range value → nearest limit written, EncodeStatus::kClamped
};

struct DecodedSignal {
  SignalHandle handle;
  const dbc::Signal* signal = nullptr;  ///< into the codec's message copy
  std::uint64_t raw = 0;
  double physical = 0.0;
  const std::string* choice = nullptr;  ///< VAL_ text of the raw value, nullptr if none
};

/// A multiplexor switch whose value selects no multiplexed signal.
struct UnusedMuxValue {
  SignalHandle switch_signal;
  std::int64_t value = 0;
};

struct DecodedFrame {
  std::vector<DecodedSignal> signals;             ///< active signals, in DBC order
  std::vector<UnusedMuxValue> unused_mux_values;  ///< non-empty: "mux value without signals"
  std::vector<SignalHandle> truncated;  ///< active but beyond the payload (allow_truncated only)
  bool length_mismatch = false;         ///< payload length differs from the DBC message size

  [[nodiscard]] bool has_unused_mux_value() const noexcept { return !unused_mux_values.empty(); }
};

struct DecodeOptions {
  bool allow_truncated = false;  ///< false: an active signal beyond the payload is an error
  bool allow_overlap = false;    ///< false: active signals sharing bits are an error
};

struct SignalValue {
  SignalHandle handle;
  double physical = 0.0;
};

struct EncodeOptions {
  RangePolicy range = RangePolicy::kStrict;
  /// false: every active signal needs a value (kMissingSignal). true: a missing signal takes its
  /// GenSigStartValue attribute (raw, as the DBC defines it), or raw 0 without one.
  bool use_start_values = false;
};

struct EncodeReport {
  std::vector<SignalHandle> clamped;    ///< values clamped to their range (RangePolicy::kClamp)
  std::vector<SignalHandle> defaulted;  ///< signals that took their start value
};

/// The name people and cantools use: the CANdb++ long name (SystemSignalLongSymbol /
/// SystemMessageLongSymbol attribute, for names over 32 characters) when present, else the
/// DBC name. find_signal() and DatabaseCodec::find() accept both.
[[nodiscard]] std::string_view display_name(const dbc::Signal& signal) noexcept;
[[nodiscard]] std::string_view display_name(const dbc::Message& message) noexcept;

class MessageCodec {
 public:
  [[nodiscard]] static std::expected<MessageCodec, CodecError> build(const dbc::Message& message);

  [[nodiscard]] const dbc::Message& message() const noexcept { return message_; }
  [[nodiscard]] std::size_t signal_count() const noexcept { return plans_.size(); }
  [[nodiscard]] SignalHandle handle_at(std::size_t index) const noexcept;
  [[nodiscard]] std::expected<SignalHandle, CodecError> find_signal(
      std::string_view name) const noexcept;
  /// Precondition: handle.valid() and from this codec.
  [[nodiscard]] const dbc::Signal& signal(SignalHandle handle) const noexcept;

  // ---- hot path: noexcept, no allocation -------------------------------------------------
  [[nodiscard]] std::expected<std::uint64_t, CodecError> decode_raw(
      SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept;
  [[nodiscard]] std::expected<double, CodecError> decode_physical(
      SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept;
  [[nodiscard]] std::expected<EncodeStatus, CodecError> encode_raw(
      SignalHandle handle, std::uint64_t raw, std::span<std::uint8_t> payload,
      RangePolicy policy = RangePolicy::kStrict) const noexcept;
  [[nodiscard]] std::expected<EncodeStatus, CodecError> encode_physical(
      SignalHandle handle, double value, std::span<std::uint8_t> payload,
      RangePolicy policy = RangePolicy::kStrict) const noexcept;
  /// Whether the signal's switches select it in this payload (always true without multiplexing).
  [[nodiscard]] std::expected<bool, CodecError> is_active(
      SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept;

  // ---- conversions and look-ups (no allocation) ------------------------------------------
  [[nodiscard]] double to_physical(SignalHandle handle, std::uint64_t raw) const noexcept;
  /// Raw value for a physical one under the policy, without writing anything.
  [[nodiscard]] std::expected<std::uint64_t, CodecError> to_raw(
      SignalHandle handle, double value, RangePolicy policy,
      EncodeStatus* status = nullptr) const noexcept;
  /// VAL_ text for a raw value, nullptr if none.
  [[nodiscard]] const std::string* choice_text(SignalHandle handle,
                                               std::uint64_t raw) const noexcept;
  /// Raw value (pattern) of a VAL_ text.
  [[nodiscard]] std::expected<std::uint64_t, CodecError> find_choice(
      SignalHandle handle, std::string_view text) const noexcept;

  // ---- whole frames (allocate; for tools) ------------------------------------------------
  [[nodiscard]] std::expected<DecodedFrame, CodecError> decode(
      std::span<const std::uint8_t> payload, const DecodeOptions& options = {}) const;
  /// Encodes into out[0, message size) (zeroed first: unused bits are 0); out must hold it.
  [[nodiscard]] std::expected<EncodeReport, CodecError> encode(
      std::span<const SignalValue> values, std::span<std::uint8_t> out,
      const EncodeOptions& options = {}) const;

  /// DBC bit numbers (8·byte + bit, bit 0 = LSB of the byte) of the signal, MSB first.
  [[nodiscard]] std::vector<std::uint32_t> signal_bits(SignalHandle handle) const;
  /// "signal 'Name': <reason>" (or just the reason), for people.
  [[nodiscard]] std::string describe(const CodecError& error) const;

 private:
  MessageCodec() = default;
  [[nodiscard]] bool valid_handle(SignalHandle handle) const noexcept {
    return handle.index() < plans_.size();
  }
  [[nodiscard]] std::expected<bool, CodecError> active_unchecked(
      std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept;
  /// nullopt when the signal may be read/written in this payload (bounds, multiplexing).
  [[nodiscard]] std::optional<CodecError> access_error(
      std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept;
  [[nodiscard]] std::expected<std::uint64_t, CodecError> integer_out_of_range(
      std::uint16_t index, double rounded, RangePolicy policy, EncodeStatus& status) const noexcept;
  [[nodiscard]] std::expected<std::uint64_t, CodecError> float_to_raw(
      std::uint16_t index, double value, RangePolicy policy, EncodeStatus& status) const noexcept;
  [[nodiscard]] bool in_mux_ranges(const detail::SignalPlan& plan,
                                   std::int64_t value) const noexcept;
  [[nodiscard]] bool is_choice(const detail::SignalPlan& plan, std::int64_t raw) const noexcept;

  dbc::Message message_;
  std::vector<detail::SignalPlan> plans_;
  std::vector<dbc::MuxRange> mux_ranges_;
  std::vector<detail::ChoiceEntry> choices_;
  std::vector<std::uint16_t> order_;  ///< switches before the signals they switch
  std::vector<std::array<std::uint64_t, 8>> bit_masks_;  ///< 512-bit occupancy per signal
};

/// All messages of a database, looked up by frame id. Messages whose codec cannot be built are
/// kept aside with the reason, so that one bad message does not hide the others.
class DatabaseCodec {
 public:
  struct BrokenMessage {
    dbc::Message message;
    CodecError error;
  };

  [[nodiscard]] static DatabaseCodec build(const dbc::Database& database);

  [[nodiscard]] const MessageCodec* find(std::uint32_t id, bool extended) const noexcept;
  [[nodiscard]] const MessageCodec* find(std::string_view name) const noexcept;
  /// The codec for a received frame: kNotADataFrame, kUnknownFrame or kBrokenMessage otherwise.
  [[nodiscard]] std::expected<const MessageCodec*, CodecError> for_frame(
      const CanFrame& frame) const noexcept;

  [[nodiscard]] std::span<const MessageCodec> messages() const noexcept { return codecs_; }
  [[nodiscard]] std::span<const BrokenMessage> broken() const noexcept { return broken_; }
  [[nodiscard]] const BrokenMessage* find_broken(std::uint32_t id, bool extended) const noexcept;

 private:
  std::vector<MessageCodec> codecs_;
  std::vector<BrokenMessage> broken_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> by_id_;  ///< sorted (key, codec index)
};

// ---- hot path, inline ---------------------------------------------------------------------
// Forced inline: through a call, std::expected results travel via the stack (byte stores, word
// loads: store-forwarding stalls) and cost more than the bit access itself.
#define AGW_CODEC_INLINE [[gnu::always_inline]] inline

AGW_CODEC_INLINE std::expected<std::uint64_t, CodecError> MessageCodec::decode_raw(
    SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept {
  if (!valid_handle(handle)) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const detail::SignalPlan& p = plans_[handle.index()];
  if (payload.size() < p.end_byte || p.switch_index != kNoSignal) [[unlikely]]
    if (const auto e = access_error(handle.index(), payload)) return std::unexpected(*e);
  const std::uint64_t bits = detail::read_bits(p, payload);
  return p.is_signed ? detail::sign_extend(bits, p.length) : bits;
}

AGW_CODEC_INLINE std::expected<double, CodecError> MessageCodec::decode_physical(
    SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept {
  const auto raw = decode_raw(handle, payload);
  if (!raw) [[unlikely]]
    return std::unexpected(raw.error());
  const detail::SignalPlan& p = plans_[handle.index()];
  return detail::raw_to_number(p, *raw) * p.factor + p.offset;
}

AGW_CODEC_INLINE std::expected<std::uint64_t, CodecError> MessageCodec::to_raw(
    SignalHandle handle, double value, RangePolicy policy, EncodeStatus* status) const noexcept {
  if (!valid_handle(handle)) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const std::uint16_t index = handle.index();
  const detail::SignalPlan& p = plans_[index];
  EncodeStatus st = EncodeStatus::kExact;
  std::expected<std::uint64_t, CodecError> raw;
  if (p.type != dbc::ValueType::kInteger) [[unlikely]] {
    raw = float_to_raw(index, value, policy, st);
  } else if (value != value) [[unlikely]] {
    return std::unexpected(CodecError{CodecErrc::kNotANumber, index});
  } else {
    const double r = p.identity ? value : (value - p.offset) / p.factor;  // factor 0: ±inf/NaN
    const double rounded = detail::round_half_away(r);
    if (rounded >= p.lo && rounded <= p.hi) [[likely]] {
      raw = detail::integral_to_pattern(p, rounded);
      // Above 2^53 the limits are not exact doubles: keep the pattern inside them.
      if (p.length > 53) [[unlikely]] {
        if (detail::pattern_less(p, *raw, p.raw_lo)) raw = p.raw_lo;
        if (detail::pattern_less(p, p.raw_hi, *raw)) raw = p.raw_hi;
      }
    } else {
      raw = integer_out_of_range(index, rounded, policy, st);
    }
  }
  if (raw && status) *status = st;
  return raw;
}

AGW_CODEC_INLINE std::expected<EncodeStatus, CodecError> MessageCodec::encode_physical(
    SignalHandle handle, double value, std::span<std::uint8_t> payload,
    RangePolicy policy) const noexcept {
  if (!valid_handle(handle)) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const detail::SignalPlan& p = plans_[handle.index()];
  if (payload.size() < p.end_byte || p.switch_index != kNoSignal) [[unlikely]]
    if (const auto e = access_error(handle.index(), payload)) return std::unexpected(*e);
  EncodeStatus status = EncodeStatus::kExact;
  const auto raw = to_raw(handle, value, policy, &status);
  if (!raw) [[unlikely]]
    return std::unexpected(raw.error());
  detail::write_bits(p, *raw & p.mask, payload);
  return status;
}

#undef AGW_CODEC_INLINE

}  // namespace agw::protocol
