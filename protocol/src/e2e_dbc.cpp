// bind_e2e: the E2E attributes and signals of a DBC message → E2EConfig (see e2e_dbc.hpp).
#include "protocol/e2e_dbc.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace agw::protocol {
namespace {

std::optional<std::int64_t> as_integer(const dbc::AttributeValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return *i;
  if (const auto* d = std::get_if<double>(&v); d && std::isfinite(*d) && std::floor(*d) == *d)
    return static_cast<std::int64_t>(*d);
  return std::nullopt;
}

std::string text_of(const dbc::AttributeValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  if (const auto i = as_integer(v)) return std::to_string(*i);
  return fmt::format("{}", std::get<double>(v));
}

class Binder {
 public:
  Binder(const dbc::Database& db, const MessageCodec& codec) : db_(db), codec_(codec) {}

  std::string error;

  std::optional<dbc::AttributeValue> attribute(std::string_view name) const {
    return dbc::message_attribute(db_, codec_.message(), name);
  }

  /// The first DBC bit (LSB) of a signal of `width` bits that is one aligned byte / nibble.
  std::optional<std::pair<SignalHandle, std::uint16_t>> field(std::string_view name,
                                                              unsigned width) {
    const auto h = codec_.find_signal(name);
    if (!h) {
      fail(fmt::format("has no signal '{}' (E2E {})", name, width == 8 ? "CRC byte" : "nibble"));
      return std::nullopt;
    }
    const dbc::Signal& s = codec_.signal(*h);
    if (s.mux_role != dbc::MuxRole::kNone || !s.extended_mux.empty()) {
      fail(fmt::format("signal '{}' must not be multiplexed (E2E)", name));
      return std::nullopt;
    }
    const std::vector<std::uint32_t> bits = codec_.signal_bits(*h);
    const std::uint32_t first = bits.empty() ? 0 : *std::min_element(bits.begin(), bits.end());
    const bool aligned = bits.size() == width && first % width == 0 &&
                         std::all_of(bits.begin(), bits.end(), [&](std::uint32_t b) {
                           return b >= first && b < first + width;
                         });
    if (!aligned || first / 8u >= codec_.message().size) {
      fail(width == 8 ? fmt::format("signal '{}' must be one whole byte of the frame (E2E)", name)
                      : fmt::format("signal '{}' must be one nibble (4 bits at bit 0 or 4 of a "
                                    "byte) (E2E)",
                                    name));
      return std::nullopt;
    }
    return std::pair{*h, static_cast<std::uint16_t>(first)};
  }

  void fail(std::string what) {
    // "message 'X' has no …" or "message 'X': signal …"
    const char* glue = what.starts_with("has ") || what.starts_with("is ") ? " " : ": ";
    if (error.empty()) error = fmt::format("message '{}'{}{}", codec_.message().name, glue, what);
  }

 private:
  const dbc::Database& db_;
  const MessageCodec& codec_;
};

}  // namespace

std::expected<std::optional<E2EBinding>, std::string> bind_e2e(const dbc::Database& database,
                                                               const MessageCodec& message) {
  Binder b(database, message);
  const auto profile = b.attribute("E2EProfile");
  if (!profile) return std::nullopt;
  const std::string profile_text = text_of(*profile);
  if (profile_text == "None") return std::nullopt;
  if (profile_text != "P11") {
    b.fail(fmt::format("E2EProfile '{}' is not supported (P11 or None)", profile_text));
    return std::unexpected(b.error);
  }

  E2EBinding binding;
  E2EConfig& c = binding.config;
  const auto data_id = b.attribute("E2EDataId");
  const auto id = data_id ? as_integer(*data_id) : std::nullopt;
  if (!id || *id < 0 || *id > 0xFFFF) {
    b.fail("has no E2EDataId attribute (0..65535)");
    return std::unexpected(b.error);
  }
  c.data_id = static_cast<std::uint16_t>(*id);

  if (const auto mode = b.attribute("E2EDataIdMode")) {
    const std::string m = text_of(*mode);
    if (m == "NIBBLE") {
      c.data_id_mode = E2EDataIdMode::kNibble;
    } else if (m != "BOTH") {
      b.fail(fmt::format("E2EDataIdMode '{}' is neither BOTH nor NIBBLE", m));
      return std::unexpected(b.error);
    }
  }
  if (const auto max_delta = b.attribute("E2EMaxDeltaCounter")) {
    const auto v = as_integer(*max_delta);
    if (!v || *v < 1 || *v > kP11CounterMax) {
      b.fail(fmt::format("E2EMaxDeltaCounter {} is outside 1..14", text_of(*max_delta)));
      return std::unexpected(b.error);
    }
    c.max_delta_counter = static_cast<std::uint8_t>(*v);
  }

  const std::size_t size = message.message().size;
  if (size * 8u > kP11MaxDataLengthBits || size < 2) {
    b.fail(fmt::format("is {} bytes long; E2E P11 protects 2..30 bytes", size));
    return std::unexpected(b.error);
  }
  c.data_length = static_cast<std::uint16_t>(size * 8u);

  const auto crc = b.field(kE2ECrcSignal, 8);
  if (!crc) return std::unexpected(b.error);
  const auto counter = b.field(kE2ECounterSignal, 4);
  if (!counter) return std::unexpected(b.error);
  binding.crc = crc->first;
  binding.counter = counter->first;
  c.crc_offset = crc->second;
  c.counter_offset = counter->second;
  if (c.data_id_mode == E2EDataIdMode::kNibble) {
    const auto nibble = b.field(kE2EDataIdNibbleSignal, 4);
    if (!nibble) return std::unexpected(b.error);
    binding.data_id_nibble = nibble->first;
    c.data_id_nibble_offset = nibble->second;
  }
  if (const auto valid = c.validate(); !valid) {
    b.fail(fmt::format("E2E P11: {}", valid.error()));
    return std::unexpected(b.error);
  }
  return binding;
}

}  // namespace agw::protocol
