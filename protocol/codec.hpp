// protocol/codec.hpp — signal codec: DBC message layouts compiled into shift/mask plans when the
// codec is built, and the encode/decode calls the gateway (hot path) and dbc-tool (whole frames)
// use.
//
// Contract:
//  * MessageCodec::build(message) validates the layout once (lengths, float types, multiplexing)
//    and compiles one plan per signal plus what a whole frame needs (switch order, the values
//    that select something, start values); the codec keeps its own copy of the message.
//  * Hot path — find_signal() once at start-up, then decode_raw / decode_physical / encode_raw /
//    encode_physical / is_active with the handle: noexcept, no heap allocation, no I/O, no locks.
//    They read and write only the bytes of the given span; a signal (or its multiplexor switch)
//    that does not fit the span is reported as kSignalOutsidePayload, never read out of bounds.
//    An always-present integer signal in bytes 0..7 of a payload of ≥ 8 bytes costs one load,
//    a shift, a mask and a multiply-add (see codec_plan.hpp); everything else a general path.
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
//  * Whole frames: decode() returns the active signals in DBC order, each read from its own bits
//    (signals that share bits — a bug in the DBC, which dbc-tool check reports — are all
//    decoded, as cantools does); a switch value that selects no signal is reported in
//    unused_mux_values, not decoded as garbage. decode(payload, frame) and encode(values, out,
//    report) fill reusable objects and allocate nothing once those have held the message (or
//    after reserve()); the overloads that return a new DecodedFrame / EncodeReport allocate.
#pragma once

#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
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

/// One decoded frame. Reusable: MessageCodec::decode(payload, frame) clears it and allocates
/// nothing once it has held a message of as many signals (reserve() does that up front).
struct DecodedFrame {
  std::vector<DecodedSignal> signals;             ///< active signals, in DBC order
  std::vector<UnusedMuxValue> unused_mux_values;  ///< non-empty: "mux value without signals"
  std::vector<SignalHandle> truncated;  ///< active but beyond the payload (allow_truncated only)
  bool length_mismatch = false;         ///< payload length differs from the DBC message size

  [[nodiscard]] bool has_unused_mux_value() const noexcept { return !unused_mux_values.empty(); }
  /// Room for a message of `signal_count` signals (DatabaseCodec::max_signal_count()).
  void reserve(std::size_t signal_count) {
    signals.reserve(signal_count);
    unused_mux_values.reserve(signal_count);
    truncated.reserve(signal_count);
  }
  void clear() noexcept {
    signals.clear();
    unused_mux_values.clear();
    truncated.clear();
    length_mismatch = false;
  }
};

struct DecodeOptions {
  bool allow_truncated = false;  ///< false: an active signal beyond the payload is an error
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

/// What a whole-frame encode did besides writing exact values. Reusable like DecodedFrame.
struct EncodeReport {
  std::vector<SignalHandle> clamped;    ///< values clamped to their range (RangePolicy::kClamp)
  std::vector<SignalHandle> defaulted;  ///< signals that took their start value

  void reserve(std::size_t signal_count) {
    clamped.reserve(signal_count);
    defaulted.reserve(signal_count);
  }
  void clear() noexcept {
    clamped.clear();
    defaulted.clear();
  }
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

  // ---- whole frames ------------------------------------------------------------------------
  /// Decodes into `frame` (cleared first); no allocation once `frame` has room for this
  /// message. On error `frame` holds what was decoded before it.
  std::expected<void, CodecError> decode(std::span<const std::uint8_t> payload, DecodedFrame& frame,
                                         const DecodeOptions& options = {}) const;
  /// The physical values of the active signals, in DBC order, into caller storage of at least
  /// signal_count() entries (kBufferTooSmall otherwise) — the whole frame at once, like a
  /// generated unpack function, and the counterpart of encode(). Returns how many it wrote.
  /// Never allocates; with allow_truncated, signals beyond the payload are left out.
  std::expected<std::size_t, CodecError> decode(std::span<const std::uint8_t> payload,
                                                std::span<SignalValue> values,
                                                const DecodeOptions& options = {}) const noexcept;
  /// Encodes into out[0, message size) (zeroed first: unused bits are 0); out must hold it.
  /// `report` is cleared first; no allocation once it has room for this message. Signals are
  /// written in DBC order (switches first): where signals share bits, the later one's win.
  std::expected<void, CodecError> encode(std::span<const SignalValue> values,
                                         std::span<std::uint8_t> out, EncodeReport& report,
                                         const EncodeOptions& options = {}) const;
  /// The same, returning new objects (allocate).
  [[nodiscard]] std::expected<DecodedFrame, CodecError> decode(
      std::span<const std::uint8_t> payload, const DecodeOptions& options = {}) const;
  [[nodiscard]] std::expected<EncodeReport, CodecError> encode(
      std::span<const SignalValue> values, std::span<std::uint8_t> out,
      const EncodeOptions& options = {}) const;

  /// DBC bit numbers (8·byte + bit, bit 0 = LSB of the byte) of the signal, MSB first.
  [[nodiscard]] std::vector<std::uint32_t> signal_bits(SignalHandle handle) const;
  /// "signal 'Name': <reason>" (or just the reason), for people.
  [[nodiscard]] std::string describe(const CodecError& error) const;

 private:
  MessageCodec() = default;
  /// After the plans: selects_, SignalPlan::kCtlOneLoad, one_load_, one_store_, slots_.
  void compile_frame_paths();
  [[nodiscard]] bool valid_handle(SignalHandle handle) const noexcept {
    return handle.index() < count_;
  }
  [[nodiscard]] std::expected<std::uint64_t, CodecError> to_raw_general(
      std::uint16_t index, double value, RangePolicy policy, EncodeStatus* status) const noexcept;
  [[nodiscard]] std::expected<bool, CodecError> active_unchecked(
      std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept;
  /// nullopt when the signal may be read/written in this payload (bounds, multiplexing).
  [[nodiscard]] std::optional<CodecError> access_error(
      std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept;
  // The general paths of the hot-path calls (short payloads, CAN FD, floats, multiplexing).
  // The decodes are pure (they read, never write): a caller's loop over handles keeps the
  // codec's and the payload's words in registers across the call on its cold branch.
  [[nodiscard, gnu::pure]] std::expected<std::uint64_t, CodecError> decode_raw_general(
      std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept;
  [[nodiscard, gnu::pure]] std::expected<double, CodecError> decode_physical_general(
      std::uint16_t index, std::span<const std::uint8_t> payload) const noexcept;
  [[nodiscard]] std::expected<EncodeStatus, CodecError> encode_physical_general(
      std::uint16_t index, double value, std::span<std::uint8_t> payload,
      RangePolicy policy) const noexcept;
  /// Whole-frame decodes of a message whose signals all take the one-load path.
  void decode_one_load(std::uint64_t le, std::size_t payload_size, DecodedFrame& frame) const;
  void decode_one_load(std::uint64_t le, SignalValue* values) const noexcept;
  /// Whole-frame decode of a message that needs more than the one-load path.
  std::expected<void, CodecError> decode_general(std::span<const std::uint8_t> payload,
                                                 DecodedFrame& frame,
                                                 const DecodeOptions& options) const;
  std::expected<std::size_t, CodecError> decode_general(
      std::span<const std::uint8_t> payload, std::span<SignalValue> values,
      const DecodeOptions& options) const noexcept;
  /// The general whole-frame walk: on_signal(index, raw) for every active signal within the
  /// payload, on_beyond(index) for active signals beyond it, in DBC order; the error when
  /// !allow_truncated and an active signal lies beyond the payload.
  template <typename OnSignal, typename OnBeyond>
  std::optional<CodecError> visit_active(std::span<const std::uint8_t> payload,
                                         const DecodeOptions& options, OnSignal&& on_signal,
                                         OnBeyond&& on_beyond) const;
  /// Whole-frame encode of a message that needs more than one 8-byte store.
  std::expected<void, CodecError> encode_general(std::span<const SignalValue> values,
                                                 std::span<std::uint8_t> out, EncodeReport& report,
                                                 const EncodeOptions& options) const;
  /// The raw value of one signal of a one-store encode that fast_round() does not give.
  std::expected<std::uint64_t, CodecError> encode_slow_value(std::uint16_t index,
                                                             const SignalValue* given,
                                                             EncodeReport& report,
                                                             const EncodeOptions& options) const;
  struct FittedRaw {
    std::uint64_t raw;
    EncodeStatus status;
  };
  /// A raw value of signal `index` checked against its bits (encode_raw, start values): clamped
  /// or refused by `policy` when the bits cannot hold it.
  [[nodiscard]] std::expected<FittedRaw, CodecError> fit_to_bits(std::uint16_t index,
                                                                 std::uint64_t raw,
                                                                 RangePolicy policy) const noexcept;
  [[nodiscard]] bool selects_something(const detail::SignalPlan& switch_plan,
                                       std::uint64_t raw) const noexcept;
  [[nodiscard]] const std::string* choice_unchecked(std::uint16_t index,
                                                    std::uint64_t raw) const noexcept;
  static constexpr std::uint16_t kNoChoice = 0xFFFF;
  /// The index into the signal's VAL_ table of a raw value, kNoChoice if none.
  [[nodiscard]] std::uint16_t choice_index_unchecked(std::uint16_t index,
                                                     std::uint64_t raw) const noexcept;
  [[nodiscard]] std::expected<std::uint64_t, CodecError> integer_out_of_range(
      std::uint16_t index, double rounded, RangePolicy policy, EncodeStatus& status) const noexcept;
  [[nodiscard]] std::expected<std::uint64_t, CodecError> float_to_raw(
      std::uint16_t index, double value, RangePolicy policy, EncodeStatus& status) const noexcept;
  [[nodiscard]] bool in_mux_ranges(const detail::SignalPlan& plan,
                                   std::int64_t value) const noexcept;
  [[nodiscard]] bool is_choice(const detail::SignalPlan& plan, std::int64_t raw) const noexcept;

  dbc::Message message_;
  std::uint16_t count_ = 0;  ///< signals (= plans_.size())
  std::vector<detail::SignalPlan> plans_;
  std::vector<dbc::MuxRange> mux_ranges_;
  std::vector<dbc::MuxRange> selects_;  ///< per switch: sorted, merged values that select
  std::vector<detail::ChoiceEntry> choices_;
  std::vector<std::uint16_t> order_;      ///< switches before the signals they switch
  std::vector<std::uint64_t> start_raw_;  ///< GenSigStartValue as a raw pattern, per signal
  /// Every signal takes the one-load path: a payload that holds them all (≥ end_byte_) is
  /// decoded from one load (of its first 8 bytes, or of a short payload zero-extended).
  bool one_load_ = false;
  /// one_load_: the compiled whole-frame decode, one slot per signal (codec_plan.hpp).
  std::vector<detail::FastSlot> slots_;
  std::uint8_t slot_order_ = detail::kOrderMixed;  ///< detail::kOrder*: the signals' byte order
  /// Choice indices (into the signal's VAL_ table) of short one-load signals by bit pattern,
  /// kNoChoice where VAL_ names none. Indices, not pointers: a copied codec must not point into
  /// the message of the codec it was copied from.
  std::vector<std::uint16_t> dense_choices_;
  /// one_load_, and no two signals share a bit: a whole-frame encode of an 8-byte frame
  /// assembles the word in registers and stores it once.
  bool one_store_ = false;
  std::uint8_t end_byte_ = 0;  ///< one past the highest byte of any signal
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
  /// The most signals of any message: a DecodedFrame reserved for it never allocates.
  [[nodiscard]] std::size_t max_signal_count() const noexcept { return max_signal_count_; }
  [[nodiscard]] std::span<const BrokenMessage> broken() const noexcept { return broken_; }
  [[nodiscard]] const BrokenMessage* find_broken(std::uint32_t id, bool extended) const noexcept;

 private:
  std::vector<MessageCodec> codecs_;
  std::vector<BrokenMessage> broken_;
  /// Open-addressing hash table of (id key, codec index + 1; 0 = empty), a power of two long.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> by_id_;
  std::size_t max_signal_count_ = 0;
};

// ---- hot path, inline ---------------------------------------------------------------------
// Forced inline: through a call, std::expected results travel via the stack (byte stores, word
// loads: store-forwarding stalls) and cost more than the bit access itself.
#define AGW_CODEC_INLINE [[gnu::always_inline]] inline

AGW_CODEC_INLINE std::expected<std::uint64_t, CodecError> MessageCodec::decode_raw(
    SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept {
  // The loads that do not depend on the handle come first, unconditionally: in a caller's loop
  // over handles they are loop-invariant, and the compiler keeps them in registers.
  const detail::SignalPlan* plans = plans_.data();
  const bool full = payload.size() >= 8;
  const std::uint64_t le = full ? detail::load_le(payload.data()) : 0;
  if (!valid_handle(handle)) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const detail::SignalPlan& p = plans[handle.index()];
  const std::uint32_t ctl = p.ctl;
  if ((ctl & detail::SignalPlan::kCtlOneLoad) && full) [[likely]]
    return detail::fast_raw(ctl, p.extend_mask, le, std::byteswap(le));
  return decode_raw_general(handle.index(), payload);
}

AGW_CODEC_INLINE std::expected<double, CodecError> MessageCodec::decode_physical(
    SignalHandle handle, std::span<const std::uint8_t> payload) const noexcept {
  // The loads that do not depend on the handle come first, unconditionally: in a caller's loop
  // over handles they are loop-invariant, and the compiler keeps them in registers.
  const detail::SignalPlan* plans = plans_.data();
  const bool full = payload.size() >= 8;
  const std::uint64_t le = full ? detail::load_le(payload.data()) : 0;
  if (!valid_handle(handle)) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const detail::SignalPlan& p = plans[handle.index()];
  const std::uint32_t ctl = p.ctl;
  if ((ctl & detail::SignalPlan::kCtlOneLoad) && full) [[likely]]
    return detail::fast_physical(p, detail::fast_raw(ctl, p.extend_mask, le, std::byteswap(le)));
  return decode_physical_general(handle.index(), payload);
}

AGW_CODEC_INLINE std::expected<std::uint64_t, CodecError> MessageCodec::to_raw(
    SignalHandle handle, double value, RangePolicy policy, EncodeStatus* status) const noexcept {
  if (!valid_handle(handle)) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const detail::SignalPlan& p = plans_[handle.index()];
  if (p.fast_encode) [[likely]] {
    if (const auto raw = detail::fast_round(p, value)) [[likely]] {
      if (status) *status = EncodeStatus::kExact;
      return *raw;
    }
  }
  return to_raw_general(handle.index(), value, policy, status);
}

AGW_CODEC_INLINE std::expected<EncodeStatus, CodecError> MessageCodec::encode_physical(
    SignalHandle handle, double value, std::span<std::uint8_t> payload,
    RangePolicy policy) const noexcept {
  if (!valid_handle(handle)) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
  const detail::SignalPlan& p = plans_[handle.index()];
  if (!p.one_load() || payload.size() < 8) [[unlikely]]
    return encode_physical_general(handle.index(), value, payload, policy);
  EncodeStatus status = EncodeStatus::kExact;
  const auto raw = to_raw(handle, value, policy, &status);
  if (!raw) [[unlikely]]
    return std::unexpected(raw.error());
  std::uint64_t w = detail::load_le(payload.data());
  if (p.big_endian) w = std::byteswap(w);
  w = (w & ~(p.mask << p.shift0)) | ((*raw & p.mask) << p.shift0);
  if (p.big_endian) w = std::byteswap(w);
  detail::store_le(payload.data(), w);
  return status;
}

AGW_CODEC_INLINE std::expected<void, CodecError> MessageCodec::decode(
    std::span<const std::uint8_t> payload, DecodedFrame& frame,
    const DecodeOptions& options) const {
  if (one_load_ && payload.size() >= end_byte_) [[likely]] {
    decode_one_load(detail::load_prefix(payload), payload.size(), frame);
    return {};
  }
  return decode_general(payload, frame, options);
}

AGW_CODEC_INLINE std::expected<std::size_t, CodecError> MessageCodec::decode(
    std::span<const std::uint8_t> payload, std::span<SignalValue> values,
    const DecodeOptions& options) const noexcept {
  if (values.size() < count_) [[unlikely]]
    return std::unexpected(CodecError{CodecErrc::kBufferTooSmall});
  if (!one_load_ || payload.size() < end_byte_) [[unlikely]]
    return decode_general(payload, values, options);
  decode_one_load(detail::load_prefix(payload), values.data());
  return count_;
}

AGW_CODEC_INLINE std::expected<void, CodecError> MessageCodec::encode(
    std::span<const SignalValue> values, std::span<std::uint8_t> out, EncodeReport& report,
    const EncodeOptions& options) const {
  if (!one_store_ || message_.size != 8 || out.size() < 8) [[unlikely]]
    return encode_general(values, out, report, options);
  report.clear();
  report.reserve(count_);  // a no-op once the report has held this message
  // At most 64 disjoint signals in bytes 0..7: which are given is a 64-bit mask, and the word is
  // assembled in registers (little-endian and Motorola halves) and stored once.
  std::uint64_t given = 0;
  std::array<const SignalValue*, 64> by_signal;  // read only where `given` has the bit
  for (const SignalValue& v : values) {
    if (!valid_handle(v.handle)) [[unlikely]]
      return std::unexpected(CodecError{CodecErrc::kInvalidHandle});
    const std::uint16_t i = v.handle.index();
    if ((given >> i) & 1u) [[unlikely]]
      return std::unexpected(CodecError{CodecErrc::kDuplicateSignal, i});
    given |= std::uint64_t{1} << i;
    by_signal[i] = &v;
  }
  std::uint64_t le = 0;
  std::uint64_t be = 0;
  const detail::SignalPlan* plans = plans_.data();
  for (std::uint16_t i = 0; i < count_; ++i) {
    const detail::SignalPlan& p = plans[i];
    const bool given_here = (given >> i) & 1u;
    std::optional<std::uint64_t> raw;
    if (given_here && p.fast_encode) [[likely]]
      raw = detail::fast_round(p, by_signal[i]->physical);
    if (!raw) [[unlikely]] {
      const auto slow = encode_slow_value(i, given_here ? by_signal[i] : nullptr, report, options);
      if (!slow) return std::unexpected(slow.error());
      raw = *slow;
    }
    const std::uint64_t bits = (*raw & p.mask) << p.shift0;
    const std::uint64_t motorola = std::uint64_t{0} - static_cast<std::uint64_t>(p.big_endian);
    be |= bits & motorola;
    le |= bits & ~motorola;
  }
  detail::store_le(out.data(), le | std::byteswap(be));
  return {};
}

#undef AGW_CODEC_INLINE

}  // namespace agw::protocol
