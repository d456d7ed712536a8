// The AUTOSAR 8-bit CRCs (tables built at compile time) and E2E Profile 11: see e2e.hpp.
#include "protocol/e2e.hpp"

#include <array>

namespace agw::protocol {
namespace {

constexpr std::array<std::uint8_t, 256> make_table(std::uint8_t poly) {
  std::array<std::uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    auto c = static_cast<std::uint8_t>(i);
    for (int b = 0; b < 8; ++b)
      c = static_cast<std::uint8_t>((c & 0x80u) ? (c << 1) ^ poly : c << 1);
    t[i] = c;
  }
  return t;
}

constexpr auto kJ1850 = make_table(0x1D);
constexpr auto kH2F = make_table(0x2F);
constexpr std::uint8_t kXor = 0xFF;  // the CRC library's initial value and final XOR

std::uint8_t calculate(const std::array<std::uint8_t, 256>& table,
                       std::span<const std::uint8_t> data, std::uint8_t start_value,
                       bool is_first_call) noexcept {
  // Not the first call: start_value is a previous result, which had the final XOR applied.
  std::uint8_t reg = is_first_call ? kXor : static_cast<std::uint8_t>(start_value ^ kXor);
  for (const std::uint8_t b : data)
    reg = table[reg ^ b];
  return static_cast<std::uint8_t>(reg ^ kXor);
}

/// Reads / writes the nibble at a bit offset that is a multiple of 4.
std::uint8_t read_nibble(std::span<const std::uint8_t> data, std::uint16_t offset) noexcept {
  return static_cast<std::uint8_t>((data[offset / 8u] >> (offset % 8u)) & 0x0Fu);
}
void write_nibble(std::span<std::uint8_t> data, std::uint16_t offset, std::uint8_t value) noexcept {
  const unsigned shift = offset % 8u;
  std::uint8_t& byte = data[offset / 8u];
  byte = static_cast<std::uint8_t>((byte & ~(0x0Fu << shift)) | ((value & 0x0Fu) << shift));
}

bool inside(std::uint16_t offset, unsigned width, std::uint16_t length) noexcept {
  return offset + width <= length;
}

}  // namespace

std::uint8_t crc_calculate_crc8(std::span<const std::uint8_t> data, std::uint8_t start_value,
                                bool is_first_call) noexcept {
  return calculate(kJ1850, data, start_value, is_first_call);
}
std::uint8_t crc_calculate_crc8h2f(std::span<const std::uint8_t> data, std::uint8_t start_value,
                                   bool is_first_call) noexcept {
  return calculate(kH2F, data, start_value, is_first_call);
}
std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> data) noexcept {
  return crc_calculate_crc8(data, kXor, true);
}
std::uint8_t crc8_h2f(std::span<const std::uint8_t> data) noexcept {
  return crc_calculate_crc8h2f(data, kXor, true);
}

std::string_view to_string(E2EDataIdMode mode) noexcept {
  return mode == E2EDataIdMode::kNibble ? "NIBBLE" : "BOTH";
}

std::expected<void, std::string_view> E2EConfig::validate() const noexcept {
  if (data_length % 8u != 0 || data_length < 16 || data_length > kP11MaxDataLengthBits)
    return std::unexpected("DataLength must be a multiple of 8 bits in 16..240");
  if (crc_offset % 8u != 0 || !inside(crc_offset, 8, data_length))
    return std::unexpected("CRCOffset must be a whole byte inside the data");
  if (counter_offset % 4u != 0 || !inside(counter_offset, 4, data_length))
    return std::unexpected("CounterOffset must be a nibble inside the data");
  if (counter_offset / 8u == crc_offset / 8u)
    return std::unexpected("the counter must not share the CRC byte");
  if (max_delta_counter < 1 || max_delta_counter > kP11CounterMax)
    return std::unexpected("MaxDeltaCounter must be 1..14");
  if (data_id_mode == E2EDataIdMode::kNibble) {
    if (data_id > 0x0FFF) return std::unexpected("DataIDMode NIBBLE needs a data ID <= 0x0FFF");
    if (data_id_nibble_offset % 4u != 0 || !inside(data_id_nibble_offset, 4, data_length))
      return std::unexpected("DataIDNibbleOffset must be a nibble inside the data");
    if (data_id_nibble_offset / 8u == crc_offset / 8u)
      return std::unexpected("the data-ID nibble must not share the CRC byte");
    if (data_id_nibble_offset == counter_offset)
      return std::unexpected("the data-ID nibble and the counter must not overlap");
  } else if (data_id_mode != E2EDataIdMode::kBoth) {
    return std::unexpected("DataIDMode must be BOTH or NIBBLE");
  }
  return {};
}

// Profile 11's final XOR after the Crc_CalculateCRC8 chain (see e2e.hpp).
constexpr std::uint8_t kP11CrcFinalXor = 0xFF;

std::uint8_t e2e_p11_crc(const E2EConfig& config, std::span<const std::uint8_t> data) noexcept {
  const std::uint8_t low = static_cast<std::uint8_t>(config.data_id & 0xFFu);
  const std::uint8_t high = config.data_id_mode == E2EDataIdMode::kNibble
                                ? std::uint8_t{0}
                                : static_cast<std::uint8_t>(config.data_id >> 8);
  const std::size_t length = config.length_bytes();
  const std::size_t crc_byte = config.crc_offset / 8u;
  std::uint8_t crc = crc_calculate_crc8(std::span(&low, 1), 0xFF, false);
  crc = crc_calculate_crc8(std::span(&high, 1), crc, false);
  if (crc_byte > 0) crc = crc_calculate_crc8(data.first(crc_byte), crc, false);
  if (crc_byte + 1 < length)
    crc = crc_calculate_crc8(data.subspan(crc_byte + 1, length - crc_byte - 1), crc, false);
  return static_cast<std::uint8_t>(crc ^ kP11CrcFinalXor);
}

std::expected<void, E2EErrc> e2e_p11_protect(const E2EConfig& config, std::uint8_t counter,
                                             std::span<std::uint8_t> data) noexcept {
  if (!config.validate()) return std::unexpected(E2EErrc::kInvalidConfig);
  if (data.size() != config.length_bytes()) return std::unexpected(E2EErrc::kWrongLength);
  if (counter > kP11CounterMax) return std::unexpected(E2EErrc::kInvalidCounter);
  if (config.data_id_mode == E2EDataIdMode::kNibble)
    write_nibble(data, config.data_id_nibble_offset,
                 static_cast<std::uint8_t>((config.data_id >> 8) & 0x0Fu));
  write_nibble(data, config.counter_offset, counter);
  data[config.crc_offset / 8u] = e2e_p11_crc(config, data);
  return {};
}

std::expected<std::uint8_t, E2EErrc> E2EProtector::protect(std::span<std::uint8_t> data) noexcept {
  const std::uint8_t counter = counter_;
  if (auto done = e2e_p11_protect(config_, counter, data); !done)
    return std::unexpected(done.error());
  counter_ = counter >= kP11CounterMax ? std::uint8_t{0} : static_cast<std::uint8_t>(counter + 1);
  return counter;
}

E2ECheckResult E2EChecker::error(E2EErrc why, E2ECheckResult r) noexcept {
  switch (why) {
    case E2EErrc::kWrongCrc:
      ++counters_.wrong_crc;
      break;
    case E2EErrc::kWrongDataIdNibble:
      ++counters_.wrong_data_id_nibble;
      break;
    case E2EErrc::kWrongLength:
      ++counters_.wrong_length;
      break;
    case E2EErrc::kInvalidCounter:
      ++counters_.invalid_counter;
      break;
    case E2EErrc::kInvalidConfig:
    case E2EErrc::kNone:
      ++counters_.invalid_config;
      break;
  }
  r.status = E2EStatus::kError;
  r.error = why;
  status_ = r.status;  // an invalid frame does not move the last counter
  return r;
}

E2ECheckResult E2EChecker::no_new_data() noexcept {
  ++counters_.no_new_data;
  status_ = E2EStatus::kNoNewData;
  return E2ECheckResult{.status = E2EStatus::kNoNewData};
}

E2ECheckResult E2EChecker::check(std::span<const std::uint8_t> data) noexcept {
  E2ECheckResult r;
  if (!config_.validate()) return error(E2EErrc::kInvalidConfig, r);
  if (data.size() != config_.length_bytes()) return error(E2EErrc::kWrongLength, r);
  r.counter = read_nibble(data, config_.counter_offset);
  r.received_crc = data[config_.crc_offset / 8u];
  r.computed_crc = e2e_p11_crc(config_, data);
  if (r.received_crc != r.computed_crc) return error(E2EErrc::kWrongCrc, r);
  if (config_.data_id_mode == E2EDataIdMode::kNibble &&
      read_nibble(data, config_.data_id_nibble_offset) != ((config_.data_id >> 8) & 0x0Fu))
    return error(E2EErrc::kWrongDataIdNibble, r);
  if (r.counter > kP11CounterMax) return error(E2EErrc::kInvalidCounter, r);

  // DeltaCounter modulo 15 (the counter runs 0..14).
  constexpr unsigned kModulus = kP11CounterMax + 1u;
  r.delta =
      static_cast<std::uint8_t>(r.counter >= last_counter_ ? r.counter - last_counter_
                                                           : kModulus + r.counter - last_counter_);
  if (r.delta > config_.max_delta_counter) {
    r.status = E2EStatus::kWrongSequence;
    ++counters_.wrong_sequence;
  } else if (r.delta > 1) {
    r.status = E2EStatus::kOkSomeLost;
    ++counters_.ok_some_lost;
    counters_.lost_frames += r.delta - 1u;
  } else if (r.delta == 1) {
    r.status = E2EStatus::kOk;
    ++counters_.ok;
  } else {
    r.status = E2EStatus::kRepeated;
    ++counters_.repeated;
  }
  last_counter_ = r.counter;  // every valid frame, also REPEATED and WRONGSEQUENCE
  status_ = r.status;
  return r;
}

}  // namespace agw::protocol
