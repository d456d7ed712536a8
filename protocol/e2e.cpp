// CRC-8 tables (built at compile time) and the E2E protector/checker.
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

std::uint8_t update(const std::array<std::uint8_t, 256>& table, std::uint8_t reg,
                    std::span<const std::uint8_t> data) noexcept {
  for (const std::uint8_t b : data)
    reg = table[reg ^ b];
  return reg;
}

}  // namespace

std::uint8_t crc8_sae_j1850_update(std::uint8_t reg, std::span<const std::uint8_t> data) noexcept {
  return update(kJ1850, reg, data);
}
std::uint8_t crc8_h2f_update(std::uint8_t reg, std::span<const std::uint8_t> data) noexcept {
  return update(kH2F, reg, data);
}
std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> data) noexcept {
  return static_cast<std::uint8_t>(update(kJ1850, 0xFF, data) ^ 0xFF);
}
std::uint8_t crc8_h2f(std::span<const std::uint8_t> data) noexcept {
  return static_cast<std::uint8_t>(update(kH2F, 0xFF, data) ^ 0xFF);
}

bool E2EConfig::valid() const noexcept {
  return length >= 2 && length <= 64 && crc_byte < length && counter_byte < length &&
         crc_byte != counter_byte && (counter_shift == 0 || counter_shift == 4) && max_delta >= 1 &&
         max_delta <= kAliveCounterMax;
}

std::uint8_t e2e_crc(const E2EConfig& config, std::span<const std::uint8_t> frame) noexcept {
  const std::uint8_t id[2] = {static_cast<std::uint8_t>(config.data_id & 0xFF),
                              static_cast<std::uint8_t>(config.data_id >> 8)};
  std::uint8_t reg = crc8_sae_j1850_update(0xFF, id);
  reg = crc8_sae_j1850_update(reg, frame.first(config.crc_byte));
  reg = crc8_sae_j1850_update(
      reg, frame.subspan(config.crc_byte + 1u, config.length - config.crc_byte - 1u));
  return static_cast<std::uint8_t>(reg ^ 0xFF);
}

bool E2EProtector::protect(std::span<std::uint8_t> frame) noexcept {
  if (!config_.valid() || frame.size() < config_.length) return false;
  std::uint8_t& c = frame[config_.counter_byte];
  const auto nibble_mask = static_cast<std::uint8_t>(0x0Fu << config_.counter_shift);
  c = static_cast<std::uint8_t>((c & ~nibble_mask) | (counter_ << config_.counter_shift));
  frame[config_.crc_byte] = e2e_crc(config_, frame);
  counter_ = counter_ >= kAliveCounterMax ? 0 : static_cast<std::uint8_t>(counter_ + 1);
  return true;
}

E2ECheckResult E2EChecker::check(std::span<const std::uint8_t> frame) noexcept {
  E2ECheckResult r;
  if (!config_.valid() || frame.size() < config_.length) {
    ++counters_.too_short;
    r.status = E2EStatus::kTooShort;
    return r;
  }
  r.counter =
      static_cast<std::uint8_t>((frame[config_.counter_byte] >> config_.counter_shift) & 0x0F);
  if (e2e_crc(config_, frame) != frame[config_.crc_byte]) {
    ++counters_.wrong_crc;
    r.status = E2EStatus::kWrongCrc;
    return r;
  }
  if (r.counter > kAliveCounterMax) {
    ++counters_.invalid_counter;
    r.status = E2EStatus::kInvalidCounter;
    return r;
  }
  if (!have_last_) {
    have_last_ = true;
    last_ = r.counter;
    ++counters_.initial;
    r.status = E2EStatus::kInitial;
    return r;
  }
  constexpr unsigned kModulus = kAliveCounterMax + 1u;
  const unsigned delta = (r.counter + kModulus - last_) % kModulus;
  if (delta == 0) {
    ++counters_.repeated;
    r.status = E2EStatus::kRepeated;
    return r;  // a repetition does not advance the sequence
  }
  last_ = r.counter;
  if (delta == 1) {
    ++counters_.ok;
    r.status = E2EStatus::kOk;
  } else if (delta <= config_.max_delta) {
    r.lost = static_cast<std::uint8_t>(delta - 1);
    ++counters_.lost_events;
    counters_.lost_frames += r.lost;
    r.status = E2EStatus::kLost;
  } else {
    ++counters_.wrong_sequence;
    r.status = E2EStatus::kWrongSequence;
  }
  return r;
}

}  // namespace agw::protocol
