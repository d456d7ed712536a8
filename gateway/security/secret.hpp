// gateway/security/secret.hpp — the shared secret of the seed/key exchange and the key function.
//
// Key file format: the secret as hexadecimal text, 16..64 bytes (32..128 hex digits), on one
// line; upper or lower case; a final newline is allowed, nothing else (e.g.
// `openssl rand -hex 32 > key`). The file must be a regular file, owned by the service user (or
// root), with no group or other permission bits (mode 0600 or 0400).
//
// Key function (the DBC contract): key = first 4 bytes of HMAC-SHA256(secret, seed bytes in frame
// order), where the seed bytes in frame order are the big-endian bytes of the 32-bit seed; the
// 4 key bytes are read big-endian into the 32-bit Key signal.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace agw::gateway::security {

inline constexpr std::size_t kSecretMinBytes = 16;  ///< 128 bit: below that, refused
inline constexpr std::size_t kSecretMaxBytes = 64;  ///< the HMAC-SHA256 block size

/// Secret bytes; wiped (OPENSSL_cleanse) when destroyed. Move-only.
class Secret {
 public:
  Secret() = default;
  explicit Secret(std::span<const std::uint8_t> bytes) : bytes_(bytes.begin(), bytes.end()) {}
  ~Secret();
  Secret(Secret&& other) noexcept;
  Secret& operator=(Secret&& other) noexcept;
  Secret(const Secret&) = delete;
  Secret& operator=(const Secret&) = delete;

  [[nodiscard]] std::span<const std::uint8_t> bytes() const noexcept { return bytes_; }
  [[nodiscard]] bool empty() const noexcept { return bytes_.empty(); }

 private:
  void wipe() noexcept;
  std::vector<std::uint8_t> bytes_;
};

/// Parses the key file's text (see file comment); the error says what is wrong, without the
/// secret. `name` prefixes messages.
[[nodiscard]] std::expected<Secret, std::string> parse_secret_hex(std::string_view text,
                                                                  std::string_view name);

/// Opens, checks (regular file, owner, mode) and parses the key file. Errors are complete log
/// lines ("PATH: …"), meant to stop start-up.
[[nodiscard]] std::expected<Secret, std::string> load_secret_file(const std::string& path);

/// The key that unlocks `seed` (see file comment); nullopt when libcrypto cannot compute the
/// HMAC (a broken OpenSSL installation or configuration). The gateway's check uses this one, so
/// that such a failure refuses every key (fail closed).
[[nodiscard]] std::optional<std::uint32_t> try_compute_key(const Secret& secret,
                                                           std::uint32_t seed) noexcept;
/// try_compute_key(), 0 on failure (for testers' tools and tests).
[[nodiscard]] std::uint32_t compute_key(const Secret& secret, std::uint32_t seed) noexcept;

}  // namespace agw::gateway::security
