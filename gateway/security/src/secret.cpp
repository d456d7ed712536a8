// Secret, key file loading and the HMAC-SHA256 key function.
#include "gateway/security/secret.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <system_error>

namespace agw::gateway::security {
namespace {

constexpr std::size_t kKeyFileMaxBytes = 4096;

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

Secret::~Secret() {
  wipe();
}

Secret::Secret(Secret&& other) noexcept : bytes_(std::move(other.bytes_)) {
  other.bytes_.clear();
}

Secret& Secret::operator=(Secret&& other) noexcept {
  if (this != &other) {
    wipe();
    bytes_ = std::move(other.bytes_);
    other.bytes_.clear();
  }
  return *this;
}

void Secret::wipe() noexcept {
  if (!bytes_.empty()) OPENSSL_cleanse(bytes_.data(), bytes_.size());
  bytes_.clear();
}

std::expected<Secret, std::string> parse_secret_hex(std::string_view text, std::string_view name) {
  if (text.ends_with("\r\n"))
    text.remove_suffix(2);
  else if (text.ends_with('\n'))
    text.remove_suffix(1);
  if (text.empty()) return std::unexpected(fmt::format("{}: key file is empty", name));
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (hex_value(text[i]) < 0) {
      // Position only: the character itself may be part of the secret.
      return std::unexpected(fmt::format(
          "{}:1:{}: not a hexadecimal digit (the key file holds the secret as one line of hex)",
          name, i + 1));
    }
  }
  if (text.size() % 2 != 0)
    return std::unexpected(fmt::format("{}: odd number of hex digits ({})", name, text.size()));
  const std::size_t n = text.size() / 2;
  if (n < kSecretMinBytes || n > kSecretMaxBytes) {
    return std::unexpected(fmt::format("{}: secret of {} bytes; {}..{} bytes required", name, n,
                                       kSecretMinBytes, kSecretMaxBytes));
  }
  std::array<std::uint8_t, kSecretMaxBytes> bytes{};
  for (std::size_t i = 0; i < n; ++i)
    bytes[i] = static_cast<std::uint8_t>(hex_value(text[2 * i]) << 4 | hex_value(text[2 * i + 1]));
  Secret secret(std::span<const std::uint8_t>(bytes.data(), n));
  OPENSSL_cleanse(bytes.data(), bytes.size());
  return secret;
}

std::expected<Secret, std::string> load_secret_file(const std::string& path) {
  int fd = -1;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    return std::unexpected(
        fmt::format("{}: cannot open the security key file: {}", path, std::strerror(errno)));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};

  // Checked on the open descriptor, so that the file checked is the file read.
  struct stat st {};
  if (::fstat(fd, &st) != 0)
    return std::unexpected(fmt::format("{}: fstat: {}", path, std::strerror(errno)));
  if (!S_ISREG(st.st_mode))
    return std::unexpected(fmt::format("{}: the security key file is not a regular file", path));
  if (st.st_uid != ::geteuid() && st.st_uid != 0) {
    return std::unexpected(fmt::format(
        "{}: the security key file is owned by uid {}, not by the service (uid {}) or root", path,
        st.st_uid, ::geteuid()));
  }
  if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    return std::unexpected(fmt::format(
        "{}: the security key file has mode {:04o}; it must not be accessible by group or others "
        "(chmod 600 {})",
        path, st.st_mode & 07777, path));
  }
  if (st.st_size == 0) return std::unexpected(fmt::format("{}: key file is empty", path));
  if (static_cast<std::size_t>(st.st_size) > kKeyFileMaxBytes)
    return std::unexpected(
        fmt::format("{}: key file larger than {} bytes", path, kKeyFileMaxBytes));

  std::array<char, kKeyFileMaxBytes + 1> buffer{};
  std::size_t used = 0;
  for (;;) {
    const ssize_t n = ::read(fd, buffer.data() + used, buffer.size() - used);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      OPENSSL_cleanse(buffer.data(), buffer.size());
      return std::unexpected(fmt::format("{}: read: {}", path, std::strerror(errno)));
    }
    if (n == 0 || used + static_cast<std::size_t>(n) == buffer.size()) {
      used += static_cast<std::size_t>(n);
      break;
    }
    used += static_cast<std::size_t>(n);
  }
  auto secret = used > kKeyFileMaxBytes
                    ? std::unexpected(fmt::format("{}: key file too large", path))
                    : parse_secret_hex(std::string_view(buffer.data(), used), path);
  OPENSSL_cleanse(buffer.data(), buffer.size());
  return secret;
}

std::optional<std::uint32_t> try_compute_key(const Secret& secret, std::uint32_t seed) noexcept {
  const std::array<unsigned char, 4> message = {
      static_cast<unsigned char>(seed >> 24), static_cast<unsigned char>(seed >> 16),
      static_cast<unsigned char>(seed >> 8), static_cast<unsigned char>(seed)};
  std::array<unsigned char, EVP_MAX_MD_SIZE> mac{};
  unsigned int length = 0;
  const auto key = secret.bytes();
  if (HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), message.data(), message.size(),
           mac.data(), &length) == nullptr ||
      length < 4) {
    return std::nullopt;
  }
  const std::uint32_t k = static_cast<std::uint32_t>(mac[0]) << 24 |
                          static_cast<std::uint32_t>(mac[1]) << 16 |
                          static_cast<std::uint32_t>(mac[2]) << 8 | mac[3];
  OPENSSL_cleanse(mac.data(), mac.size());
  return k;
}

std::uint32_t compute_key(const Secret& secret, std::uint32_t seed) noexcept {
  return try_compute_key(secret, seed).value_or(0);
}

}  // namespace agw::gateway::security
