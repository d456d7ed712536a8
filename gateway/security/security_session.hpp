// gateway/security/security_session.hpp — the seed/key session that guards the commands which
// change the calibration (UDS service 0x27 style). Protocol, step by step: DESIGN.md.
//
// Contract:
//  - request_seed(): LOCKED → a fresh random non-zero seed, which replaces any earlier one;
//    UNLOCKED or DISABLED → seed 0 ("already unlocked", as in UDS); LOCKED_OUT → refused.
//  - send_key(): valid only for the most recent seed, once: every key, right or wrong, uses
//    the seed up. Right key → UNLOCKED. Wrong key → refused; the kMaxFailedKeys-th wrong key in
//    a row locks out for kLockoutDuration (every seed/key request refused, even with the right
//    key). After a lock-out, kMaxFailedKeys new tries. A key with no seed outstanding
//    (before any seed, a replay, while unlocked) → kNoSeed, not counted as a try.
//  - UNLOCKED lasts until kUnlockTimeout passes without note_activity() (the command state
//    machine calls it for every command it accepts).
//  - DISABLED (bench mode): everything is unlocked, always.
//  - State is evaluated lazily against the clock; nothing needs a timer. Not thread-safe: one
//    thread (the control thread) uses a session.
#pragma once

#include <chrono>
#include <cstdint>
#include <expected>
#include <optional>
#include <string_view>
#include <system_error>

#include "gateway/security/clock.hpp"
#include "gateway/security/secret.hpp"

namespace agw::gateway::security {

inline constexpr int kMaxFailedKeys = 3;
inline constexpr std::chrono::seconds kLockoutDuration{10};
inline constexpr std::chrono::seconds kUnlockTimeout{60};

/// Values are the DBC's CalResponse SecurityState table.
enum class SecurityState : std::uint8_t {
  kLocked = 0,
  kUnlocked = 1,
  kLockedOut = 2,
  kDisabled = 3,
};

[[nodiscard]] std::string_view to_string(SecurityState state) noexcept;

/// Why a seed or key request was refused.
enum class SecurityRefusal : std::uint8_t {
  kLockedOut,    ///< within the lock-out time
  kWrongKey,     ///< key does not match the outstanding seed
  kNoSeed,       ///< no seed outstanding (none requested, already used, or unlocked)
  kRandomError,  ///< the system random source failed (no seed issued)
};

/// Source of seeds. SystemRandom uses getrandom(2), never blocking (EAGAIN while the kernel's
/// pool is not yet initialised is an error: no seed is issued).
class RandomSource {
 public:
  virtual ~RandomSource() = default;
  virtual std::expected<std::uint32_t, std::error_code> next_u32() noexcept = 0;
};

class SystemRandom final : public RandomSource {
 public:
  std::expected<std::uint32_t, std::error_code> next_u32() noexcept override;
};

class SecuritySession {
 public:
  /// Everything a command could change, for "nothing changed" checks in tests.
  struct Snapshot {
    SecurityState state = SecurityState::kLocked;
    std::optional<std::uint32_t> outstanding_seed;
    int failed_keys = 0;
    std::optional<MonotonicTime> locked_out_until;
    std::optional<MonotonicTime> last_activity;  ///< while unlocked
    friend bool operator==(const Snapshot&, const Snapshot&) = default;
  };

  /// Secured session; clock and random must outlive it.
  SecuritySession(Secret secret, const MonotonicClock& clock, RandomSource& random);
  /// Bench mode: DISABLED, every command allowed.
  [[nodiscard]] static SecuritySession disabled(const MonotonicClock& clock, RandomSource& random);

  [[nodiscard]] SecurityState state() const noexcept;
  /// True when commands that change the calibration are allowed (UNLOCKED or DISABLED).
  [[nodiscard]] bool allows_changes() const noexcept;

  [[nodiscard]] std::expected<std::uint32_t, SecurityRefusal> request_seed() noexcept;
  [[nodiscard]] std::expected<void, SecurityRefusal> send_key(std::uint32_t key) noexcept;
  /// A command was accepted: restarts the unlock timeout (no effect unless unlocked).
  void note_activity() noexcept;

  [[nodiscard]] Snapshot snapshot() const noexcept;

 private:
  SecuritySession(bool disabled, Secret secret, const MonotonicClock& clock, RandomSource& random);
  void settle(MonotonicTime now) noexcept;  ///< applies expiries that are due

  bool disabled_ = false;
  Secret secret_;
  const MonotonicClock* clock_;
  RandomSource* random_;
  bool unlocked_ = false;
  MonotonicTime last_activity_{};
  std::optional<std::uint32_t> seed_;
  int failed_keys_ = 0;
  std::optional<MonotonicTime> locked_out_until_;
};

}  // namespace agw::gateway::security
