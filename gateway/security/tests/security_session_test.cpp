// SecuritySession: right/wrong key, lock-out and its end, unlock expiry, replays, key before seed,
// seed while unlocked, bench mode. Time is a ManualClock; boundaries are tested on both sides.
#include "gateway/security/security_session.hpp"

#include <gtest/gtest.h>
#include <openssl/evp.h>

#include <set>

#include "gateway/security/tests/security_test_support.hpp"

namespace agw::gateway::security {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

class Session : public ::testing::Test {
 protected:
  std::uint32_t seed() {
    const auto s = session_.request_seed();
    EXPECT_TRUE(s);
    return s.value_or(0);
  }
  std::uint32_t key_for(std::uint32_t s) const { return compute_key(secret_, s); }
  void unlock() {
    const std::uint32_t s = seed();
    ASSERT_TRUE(session_.send_key(key_for(s)));
    ASSERT_EQ(session_.state(), SecurityState::kUnlocked);
  }
  SecurityRefusal refusal(std::uint32_t key) {
    const auto r = session_.send_key(key);
    EXPECT_FALSE(r);
    return r ? SecurityRefusal::kRandomError : r.error();
  }
  void lock_out() {
    for (int i = 0; i < kMaxFailedKeys; ++i) {
      const std::uint32_t s = seed();
      ASSERT_EQ(refusal(~key_for(s)), SecurityRefusal::kWrongKey);
    }
    ASSERT_EQ(session_.state(), SecurityState::kLockedOut);
  }

  ManualClock clock_;
  test::ScriptedRandom random_;
  Secret secret_ = test::test_secret();
  SecuritySession session_{test::test_secret(), clock_, random_};
};

TEST_F(Session, StartsLocked) {
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
  EXPECT_FALSE(session_.allows_changes());
}

TEST_F(Session, RightKeyUnlocks) {
  random_.queue = {0x12345678u};
  EXPECT_EQ(seed(), 0x12345678u);
  EXPECT_EQ(session_.snapshot().outstanding_seed, 0x12345678u);
  EXPECT_TRUE(session_.send_key(0x8d49e5ceu));  // the openssl CLI value for this seed
  EXPECT_EQ(session_.state(), SecurityState::kUnlocked);
  EXPECT_TRUE(session_.allows_changes());
  EXPECT_FALSE(session_.snapshot().outstanding_seed);
}

TEST_F(Session, WrongKeyRefusedAndUsesTheSeedUp) {
  const std::uint32_t s = seed();
  EXPECT_EQ(refusal(key_for(s) ^ 1u), SecurityRefusal::kWrongKey);
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
  EXPECT_EQ(session_.snapshot().failed_keys, 1);
  // The right key for the same seed is now too late: one key per seed.
  EXPECT_EQ(refusal(key_for(s)), SecurityRefusal::kNoSeed);
  EXPECT_EQ(session_.snapshot().failed_keys, 1) << "a key without seed is not a try";
}

TEST_F(Session, KeyBeforeAnySeed) {
  EXPECT_EQ(refusal(key_for(0x1000u)), SecurityRefusal::kNoSeed);
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
  EXPECT_EQ(session_.snapshot().failed_keys, 0);
}

TEST_F(Session, OnlyTheMostRecentSeedCounts) {
  const std::uint32_t first = seed();
  const std::uint32_t second = seed();
  ASSERT_NE(first, second);
  EXPECT_EQ(refusal(key_for(first)), SecurityRefusal::kWrongKey);
  const std::uint32_t third = seed();
  EXPECT_TRUE(session_.send_key(key_for(third)));
}

TEST_F(Session, ReplayedKeyForAnOldSeedFails) {
  const std::uint32_t old_seed = seed();
  const std::uint32_t old_key = key_for(old_seed);
  ASSERT_TRUE(session_.send_key(old_key));
  EXPECT_EQ(refusal(old_key), SecurityRefusal::kNoSeed) << "replay while unlocked";
  clock_.advance(kUnlockTimeout);
  ASSERT_EQ(session_.state(), SecurityState::kLocked);
  EXPECT_EQ(refusal(old_key), SecurityRefusal::kNoSeed) << "replay without a seed";
  const std::uint32_t new_seed = seed();
  ASSERT_NE(new_seed, old_seed);
  EXPECT_EQ(refusal(old_key), SecurityRefusal::kWrongKey) << "replay against a new seed";
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
}

TEST_F(Session, ThreeWrongKeysLockOutEvenForTheRightKey) {
  std::uint32_t last = 0;
  for (int i = 0; i < kMaxFailedKeys; ++i) {
    EXPECT_EQ(session_.state(), SecurityState::kLocked) << "before wrong key " << i + 1;
    last = seed();
    EXPECT_EQ(refusal(key_for(last) + 1u), SecurityRefusal::kWrongKey);
  }
  EXPECT_EQ(session_.state(), SecurityState::kLockedOut);
  EXPECT_FALSE(session_.allows_changes());
  EXPECT_EQ(session_.request_seed().error(), SecurityRefusal::kLockedOut);
  EXPECT_EQ(refusal(key_for(last)), SecurityRefusal::kLockedOut);
}

TEST_F(Session, LockoutEndsAfterItsDuration) {
  lock_out();
  clock_.advance(kLockoutDuration - milliseconds(1));
  EXPECT_EQ(session_.state(), SecurityState::kLockedOut);
  EXPECT_EQ(session_.request_seed().error(), SecurityRefusal::kLockedOut);
  clock_.advance(milliseconds(1));
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
  EXPECT_EQ(session_.snapshot().failed_keys, 0);
  // Fresh tries: two wrong keys do not lock out again, the right one unlocks.
  for (int i = 0; i < kMaxFailedKeys - 1; ++i)
    EXPECT_EQ(refusal(~key_for(seed())), SecurityRefusal::kWrongKey);
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
  unlock();
}

TEST_F(Session, RightKeyResetsTheFailureCount) {
  EXPECT_EQ(refusal(~key_for(seed())), SecurityRefusal::kWrongKey);
  EXPECT_EQ(refusal(~key_for(seed())), SecurityRefusal::kWrongKey);
  unlock();
  clock_.advance(kUnlockTimeout);
  EXPECT_EQ(refusal(~key_for(seed())), SecurityRefusal::kWrongKey);
  EXPECT_EQ(session_.state(), SecurityState::kLocked) << "count restarted after the unlock";
}

TEST_F(Session, UnlockExpiresWithoutActivity) {
  unlock();
  clock_.advance(kUnlockTimeout - milliseconds(1));
  EXPECT_EQ(session_.state(), SecurityState::kUnlocked);
  session_.note_activity();
  clock_.advance(kUnlockTimeout - milliseconds(1));
  EXPECT_EQ(session_.state(), SecurityState::kUnlocked) << "activity restarts the timeout";
  clock_.advance(milliseconds(1));
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
  EXPECT_FALSE(session_.allows_changes());
  session_.note_activity();  // too late: activity does not revive an expired unlock
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
}

TEST_F(Session, SeedWhileUnlockedIsZeroAndChangesNothing) {
  unlock();
  const auto before = session_.snapshot();
  const auto s = session_.request_seed();
  ASSERT_TRUE(s);
  EXPECT_EQ(*s, 0u);
  EXPECT_EQ(session_.snapshot(), before);
}

TEST_F(Session, SeedIsNeverZero) {
  random_.queue = {0u, 0u, 77u};
  EXPECT_EQ(seed(), 77u);
}

TEST_F(Session, RandomFailureIssuesNoSeed) {
  random_.fail = true;
  EXPECT_EQ(session_.request_seed().error(), SecurityRefusal::kRandomError);
  EXPECT_FALSE(session_.snapshot().outstanding_seed);
}

// A libcrypto that cannot compute the HMAC (here: no provider matches "fips=yes", as with a broken
// OpenSSL configuration) must fail closed: compute_key() then gives 0, and 0 must not unlock.
TEST_F(Session, BrokenLibcryptoNeverUnlocks) {
  const std::uint32_t s = seed();
  ASSERT_EQ(EVP_set_default_properties(nullptr, "fips=yes"), 1);
  const std::uint32_t broken_key = compute_key(secret_, s);
  const auto r = session_.send_key(broken_key);
  ASSERT_EQ(EVP_set_default_properties(nullptr, ""), 1);
  EXPECT_EQ(broken_key, 0u) << "precondition: the HMAC failed";
  ASSERT_FALSE(r) << "unlocked by the key a failed HMAC gives";
  EXPECT_EQ(r.error(), SecurityRefusal::kWrongKey);
  EXPECT_EQ(session_.state(), SecurityState::kLocked);
  unlock();  // libcrypto works again: the right key unlocks
}

TEST_F(Session, SnapshotDoesNotChangeState) {
  lock_out();
  clock_.advance(kLockoutDuration);
  const auto a = session_.snapshot();
  const auto b = session_.snapshot();
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.state, SecurityState::kLocked);
  EXPECT_FALSE(a.locked_out_until);
}

TEST(InsecureSession, EverythingAllowedAlways) {
  ManualClock clock;
  test::ScriptedRandom random;
  SecuritySession s = SecuritySession::disabled(clock, random);
  EXPECT_EQ(s.state(), SecurityState::kDisabled);
  EXPECT_TRUE(s.allows_changes());
  EXPECT_EQ(s.request_seed().value(), 0u);
  EXPECT_TRUE(s.send_key(0xdeadbeefu));
  for (int i = 0; i < 5; ++i)
    EXPECT_TRUE(s.send_key(i));
  clock.advance(std::chrono::hours(24));
  EXPECT_EQ(s.state(), SecurityState::kDisabled);
  EXPECT_TRUE(s.allows_changes());
}

TEST(SystemRandom, SeedsAreFresh) {
  // 100 draws of 32 bits: a repeat has probability ~1e-6 for a working source.
  SystemRandom random;
  std::set<std::uint32_t> seen;
  for (int i = 0; i < 100; ++i)
    seen.insert(random.next_u32().value());
  EXPECT_GE(seen.size(), 99u);
}

TEST(SecurityStateNames, MatchTheDbc) {
  EXPECT_EQ(static_cast<int>(SecurityState::kLocked), 0);
  EXPECT_EQ(static_cast<int>(SecurityState::kUnlocked), 1);
  EXPECT_EQ(static_cast<int>(SecurityState::kLockedOut), 2);
  EXPECT_EQ(static_cast<int>(SecurityState::kDisabled), 3);
  EXPECT_EQ(to_string(SecurityState::kLockedOut), "LOCKED_OUT");
}

}  // namespace
}  // namespace agw::gateway::security
