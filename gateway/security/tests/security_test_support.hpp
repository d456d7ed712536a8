// Test support: a scripted random source and a fixed secret.
#pragma once

#include <cerrno>
#include <cstdint>
#include <deque>
#include <system_error>

#include "gateway/security/secret.hpp"
#include "gateway/security/security_session.hpp"

namespace agw::gateway::test {

/// Returns the queued values in order, then counts up from 0x1000 (never repeats).
class ScriptedRandom final : public security::RandomSource {
 public:
  std::deque<std::uint32_t> queue;
  bool fail = false;
  std::expected<std::uint32_t, std::error_code> next_u32() noexcept override {
    if (fail) return std::unexpected(std::error_code(EIO, std::system_category()));
    if (!queue.empty()) {
      const std::uint32_t v = queue.front();
      queue.pop_front();
      return v;
    }
    return next_++;
  }

 private:
  std::uint32_t next_ = 0x1000;
};

inline security::Secret test_secret() {
  static constexpr std::uint8_t kBytes[] = {0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77,
                                            0x88, 0x99, 0xaa, 0xbb, 0xcc, 0xdd, 0xee, 0xff};
  return security::Secret(kBytes);
}

}  // namespace agw::gateway::test
