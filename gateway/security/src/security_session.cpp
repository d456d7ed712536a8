// SecuritySession: seed/key with lock-out and unlock expiry, evaluated lazily against the clock.
#include "gateway/security/security_session.hpp"

#include <openssl/crypto.h>
#include <sys/random.h>

#include <cerrno>

namespace agw::gateway::security {

std::string_view to_string(SecurityState state) noexcept {
  switch (state) {
    case SecurityState::kLocked:
      return "LOCKED";
    case SecurityState::kUnlocked:
      return "UNLOCKED";
    case SecurityState::kLockedOut:
      return "LOCKED_OUT";
    case SecurityState::kDisabled:
      return "DISABLED";
  }
  return "?";
}

std::expected<std::uint32_t, std::error_code> SystemRandom::next_u32() noexcept {
  std::uint32_t value = 0;
  for (;;) {
    // GRND_NONBLOCK: called on the event loop; before the kernel's pool is initialised (early
    // boot) EAGAIN refuses the seed (NACK_BUSY, try again) instead of stalling every frame.
    const ssize_t n = ::getrandom(&value, sizeof value, GRND_NONBLOCK);
    if (n == static_cast<ssize_t>(sizeof value)) return value;
    if (n < 0 && errno != EINTR)
      return std::unexpected(std::error_code(errno, std::system_category()));
  }
}

SecuritySession::SecuritySession(Secret secret, const MonotonicClock& clock, RandomSource& random)
    : SecuritySession(false, std::move(secret), clock, random) {}

SecuritySession::SecuritySession(bool disabled, Secret secret, const MonotonicClock& clock,
                                 RandomSource& random)
    : disabled_(disabled), secret_(std::move(secret)), clock_(&clock), random_(&random) {}

SecuritySession SecuritySession::disabled(const MonotonicClock& clock, RandomSource& random) {
  return SecuritySession(true, Secret{}, clock, random);
}

SecurityState SecuritySession::state() const noexcept {
  return snapshot().state;
}

bool SecuritySession::allows_changes() const noexcept {
  const SecurityState s = state();
  return s == SecurityState::kUnlocked || s == SecurityState::kDisabled;
}

SecuritySession::Snapshot SecuritySession::snapshot() const noexcept {
  // The same rules as settle(), without changing anything.
  const MonotonicTime now = clock_->now();
  const bool lockout_over = locked_out_until_ && now >= *locked_out_until_;
  const bool unlocked = unlocked_ && now - last_activity_ < kUnlockTimeout;
  Snapshot s;
  s.outstanding_seed = seed_;
  s.failed_keys = lockout_over ? 0 : failed_keys_;
  if (!lockout_over) s.locked_out_until = locked_out_until_;
  if (unlocked) s.last_activity = last_activity_;
  if (disabled_)
    s.state = SecurityState::kDisabled;
  else if (s.locked_out_until)
    s.state = SecurityState::kLockedOut;
  else if (unlocked)
    s.state = SecurityState::kUnlocked;
  else
    s.state = SecurityState::kLocked;
  return s;
}

void SecuritySession::settle(MonotonicTime now) noexcept {
  if (locked_out_until_ && now >= *locked_out_until_) {
    locked_out_until_.reset();
    failed_keys_ = 0;
  }
  if (unlocked_ && now - last_activity_ >= kUnlockTimeout) unlocked_ = false;
}

std::expected<std::uint32_t, SecurityRefusal> SecuritySession::request_seed() noexcept {
  if (disabled_) return 0u;
  settle(clock_->now());
  if (locked_out_until_) return std::unexpected(SecurityRefusal::kLockedOut);
  if (unlocked_) return 0u;
  for (int attempt = 0; attempt < 8; ++attempt) {
    const auto r = random_->next_u32();
    if (!r) return std::unexpected(SecurityRefusal::kRandomError);
    if (*r != 0) {  // 0 means "already unlocked" on the wire
      seed_ = *r;
      return *r;
    }
  }
  return std::unexpected(SecurityRefusal::kRandomError);
}

std::expected<void, SecurityRefusal> SecuritySession::send_key(std::uint32_t key) noexcept {
  if (disabled_) return {};
  const MonotonicTime now = clock_->now();
  settle(now);
  if (locked_out_until_) return std::unexpected(SecurityRefusal::kLockedOut);
  if (unlocked_ || !seed_) return std::unexpected(SecurityRefusal::kNoSeed);
  const std::optional<std::uint32_t> expected = try_compute_key(secret_, *seed_);
  seed_.reset();  // one key per seed, right or wrong
  // No HMAC (libcrypto failure): every key is wrong, never "0 matches 0".
  if (expected && CRYPTO_memcmp(&*expected, &key, sizeof key) == 0) {
    unlocked_ = true;
    last_activity_ = now;
    failed_keys_ = 0;
    return {};
  }
  if (++failed_keys_ >= kMaxFailedKeys) locked_out_until_ = now + kLockoutDuration;
  return std::unexpected(SecurityRefusal::kWrongKey);
}

void SecuritySession::note_activity() noexcept {
  if (disabled_) return;
  const MonotonicTime now = clock_->now();
  settle(now);
  if (unlocked_) last_activity_ = now;
}

}  // namespace agw::gateway::security
