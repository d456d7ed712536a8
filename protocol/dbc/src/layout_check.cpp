// Phase 3 of the parser: checks over the whole model (duplicates, frame sizes, signal placement,
// multiplexing, overlaps).
#include "protocol/dbc/src/layout_check.hpp"

#include <fmt/format.h>

#include <array>
#include <bitset>
#include <map>
#include <optional>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "protocol/can_frame.hpp"

namespace agw::protocol::dbc::detail {
namespace {

constexpr std::uint32_t kMaxFrameBits = 64 * 8;
/// Per message, at most this many (multiplexor, value) groups are formed for the overlap check:
/// SG_MUL_VAL_ ranges can span 2^64 values. Signals beyond the budget are only checked against
/// the signals that are always present.
constexpr std::size_t kMuxValueBudget = 1024;

using Bits = std::bitset<kMaxFrameBits>;

/// Physical bit (8·byte + bit in byte) of every bit of the signal, or false when some bit lies
/// beyond 64 bytes. `end` receives the number of bytes the signal needs.
bool signal_bits(const Signal& signal, Bits& bits, std::uint32_t& bytes_needed) {
  bits.reset();
  const std::uint64_t start = signal.start_bit;
  const std::uint64_t length = signal.length;
  if (signal.byte_order == ByteOrder::kLittleEndian) {
    if (start + length > kMaxFrameBits) return false;
    for (std::uint64_t i = start; i < start + length; ++i)
      bits.set(i);
    bytes_needed = static_cast<std::uint32_t>((start + length + 7) / 8);
    return true;
  }
  // Motorola: the start bit is the MSB; in "big-endian linear" numbering the signal occupies
  // s' … s'+length-1 with s' = 8·⌊s/8⌋ + 7 − s%8.
  if (start >= kMaxFrameBits) return false;
  const std::uint64_t linear = 8 * (start / 8) + 7 - start % 8;
  if (linear + length > kMaxFrameBits) return false;
  for (std::uint64_t b = linear; b < linear + length; ++b)
    bits.set(8 * (b / 8) + 7 - b % 8);
  bytes_needed = static_cast<std::uint32_t>((linear + length + 7) / 8);
  return true;
}

class LayoutCheck {
 public:
  LayoutCheck(Database& database, DiagnosticSink& sink) : db_(database), sink_(sink) {}

  void run() {
    std::unordered_map<std::uint64_t, const Message*> ids;
    std::unordered_map<std::string_view, const Message*> names;
    for (Message& message : db_.messages) {
      const std::uint64_t key = (static_cast<std::uint64_t>(message.extended) << 32) | message.id;
      if (const auto [it, inserted] = ids.try_emplace(key, &message); !inserted) {
        sink_.quirk(message.location,
                    fmt::format("message '{}' has the same {} id 0x{:X} as message '{}' (line {})",
                                message.name, message.extended ? "extended" : "standard",
                                message.id, it->second->name, it->second->location.line));
      }
      if (const auto [it, inserted] = names.try_emplace(message.name, &message); !inserted) {
        sink_.quirk(message.location, fmt::format("second message named '{}' (first at line {})",
                                                  message.name, it->second->location.line));
      }
      if (message.size > kClassicMaxLen && !is_valid_fd_length(message.size)) {
        sink_.warning(message.location,
                      fmt::format("message '{}' has size {}, which is not a CAN FD length (0-8, "
                                  "12, 16, 20, 24, 32, 48 or 64)",
                                  message.name, message.size));
      }
      check_message(message, false);
    }
    if (db_.independent_signals) check_message(*db_.independent_signals, true);
  }

 private:
  /// Signals that can be present together, with the first owner of every bit (for messages).
  struct Occupancy {
    Bits bits;
    std::array<std::size_t, kMaxFrameBits> owner{};

    /// The owner of the first bit that `b` shares with this set, if any.
    [[nodiscard]] std::optional<std::size_t> owner_of(const Bits& b) const {
      const Bits common = bits & b;
      if (common.none()) return std::nullopt;
      for (std::size_t k = 0; k < kMaxFrameBits; ++k) {
        if (common.test(k)) return owner[k];
      }
      return std::nullopt;
    }

    /// Adds `b` as signal `index`; returns the owner of a bit it shares, if any.
    std::optional<std::size_t> add(const Bits& b, std::size_t index) {
      const std::optional<std::size_t> clash = owner_of(b);
      for (std::size_t k = 0; k < kMaxFrameBits; ++k) {
        if (b.test(k) && !bits.test(k)) owner[k] = index;
      }
      bits |= b;
      return clash;
    }
  };

  /// `independent`: the pseudo-message VECTOR__INDEPENDENT_SIG_MSG, whose signals are not placed
  /// in a frame (CANdb++ writes them all at bit 0, size 0).
  void check_message(Message& message, bool independent) {
    std::unordered_map<std::string_view, const Signal*> names;
    std::vector<Bits> bits(message.signals.size());
    std::vector<bool> placed(message.signals.size(), false);
    const Signal* multiplexor = nullptr;
    bool multiplexed = false;
    for (std::size_t i = 0; i < message.signals.size(); ++i) {
      Signal& signal = message.signals[i];
      if (const auto [it, inserted] = names.try_emplace(signal.name, &signal); !inserted) {
        sink_.quirk(signal.location,
                    fmt::format("second signal named '{}' in message '{}' (first at line {})",
                                signal.name, message.name, it->second->location.line));
      }
      if (signal.mux_role == MuxRole::kMultiplexor && multiplexor == nullptr) {
        multiplexor = &signal;
      }
      if (signal.mux_role == MuxRole::kMultiplexed ||
          signal.mux_role == MuxRole::kMultiplexedMultiplexor) {
        multiplexed = true;
      }
      if (signal.length == 0 || signal.length > 64) {
        sink_.error(signal.location, fmt::format("signal '{}' has length {} (expected 1 to 64 "
                                                 "bits)",
                                                 signal.name, signal.length));
        continue;
      }
      check_value_type(signal);
      if (signal.factor == 0.0) {
        sink_.warning(signal.location, fmt::format("signal '{}' has factor 0: every raw value "
                                                   "decodes to the offset",
                                                   signal.name));
      }
      std::uint32_t bytes_needed = 0;
      if (!signal_bits(signal, bits[i], bytes_needed)) {
        sink_.error(signal.location,
                    fmt::format("signal '{}' ({}|{}@{}) lies beyond 64 bytes, the largest CAN FD "
                                "frame",
                                signal.name, signal.start_bit, signal.length,
                                signal.byte_order == ByteOrder::kLittleEndian ? 1 : 0));
        continue;
      }
      placed[i] = true;
      if (!independent && bytes_needed > message.size) {
        sink_.quirk(signal.location,
                    fmt::format("signal '{}' ({}|{}@{}) does not fit message '{}' of {} bytes "
                                "(it needs {})",
                                signal.name, signal.start_bit, signal.length,
                                signal.byte_order == ByteOrder::kLittleEndian ? 1 : 0, message.name,
                                message.size, bytes_needed));
      }
    }
    if (multiplexed && multiplexor == nullptr) {
      sink_.quirk(message.location, fmt::format("message '{}' has multiplexed signals (mN) but no "
                                                "multiplexor signal (M)",
                                                message.name));
    }
    if (!independent) check_overlaps(message, bits, placed, multiplexor);
  }

  void check_value_type(Signal& signal) {
    const std::uint32_t needed = signal.value_type == ValueType::kFloat32   ? 32
                                 : signal.value_type == ValueType::kFloat64 ? 64
                                                                            : 0;
    if (needed == 0 || signal.length == needed) return;
    sink_.quirk(signal.location,
                fmt::format("signal '{}' is declared float{} by SIG_VALTYPE_ but has {} bits "
                            "(expected {}){}",
                            signal.name, needed, signal.length, needed,
                            sink_.mode() == Mode::kTolerant ? "; read as an integer" : ""));
    if (sink_.mode() == Mode::kTolerant) signal.value_type = ValueType::kInteger;
  }

  /// Not multiplexed. A multiplexor marked "M" that has SG_MUL_VAL_ entries is itself
  /// multiplexed (cantools writes nested multiplexors that way instead of "mNM").
  static bool always_present(const Signal& signal) noexcept {
    return signal.mux_role == MuxRole::kNone ||
           (signal.mux_role == MuxRole::kMultiplexor && signal.extended_mux.empty());
  }

  void report_overlap(const Message& message, const Signal& signal, const Signal& other) {
    sink_.quirk(signal.location, fmt::format("signal '{}' overlaps signal '{}' in message '{}'",
                                             signal.name, other.name, message.name));
  }

  /// Signals that can be in the same frame must not share bits: the always-present ones among
  /// themselves, each multiplexed one with those and with the others of its (multiplexor, value)
  /// group, and each one with its own multiplexor.
  void check_overlaps(const Message& message, const std::vector<Bits>& bits,
                      const std::vector<bool>& placed, const Signal* multiplexor) {
    const auto& signals = message.signals;
    Occupancy always;
    for (std::size_t i = 0; i < signals.size(); ++i) {
      if (!placed[i] || !always_present(signals[i])) continue;
      if (const auto clash = always.add(bits[i], i)) {
        report_overlap(message, signals[i], signals[*clash]);
      }
    }
    std::unordered_map<std::string_view, std::size_t> index;
    for (std::size_t i = 0; i < signals.size(); ++i)
      index.try_emplace(signals[i].name, i);
    std::map<std::pair<std::string_view, std::uint64_t>, Occupancy> groups;
    std::size_t budget = kMuxValueBudget;
    for (std::size_t i = 0; i < signals.size(); ++i) {
      const Signal& signal = signals[i];
      if (!placed[i] || always_present(signal)) continue;
      if (const auto clash = always.owner_of(bits[i])) {
        report_overlap(message, signal, signals[*clash]);
        continue;
      }
      std::string_view switch_name;
      std::vector<MuxRange> ranges;
      if (!signal.extended_mux.empty()) {
        switch_name = signal.extended_mux.front().switch_name;
        ranges = signal.extended_mux.front().ranges;
      } else if (multiplexor != nullptr) {
        switch_name = multiplexor->name;
        ranges.push_back({signal.mux_value, signal.mux_value});
      } else {
        continue;  // reported: no multiplexor
      }
      if (const auto it = index.find(switch_name); it != index.end() && placed[it->second]) {
        if ((bits[it->second] & bits[i]).any()) {
          report_overlap(message, signal, signals[it->second]);
          continue;
        }
      }
      bool reported = false;
      for (const MuxRange& range : ranges) {
        for (std::uint64_t v = range.low; !reported && budget > 0; ++v) {
          --budget;
          if (const auto clash = groups[{switch_name, v}].add(bits[i], i)) {
            report_overlap(message, signal, signals[*clash]);
            reported = true;
          }
          if (v == range.high) break;
        }
        if (reported || budget == 0) break;
      }
    }
  }

  Database& db_;
  DiagnosticSink& sink_;
};

}  // namespace

void check_layout(Database& database, DiagnosticSink& sink) {
  LayoutCheck check(database, sink);
  check.run();
}

}  // namespace agw::protocol::dbc::detail
