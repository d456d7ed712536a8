// Test support for the store tests: a temporary directory (common's), sample calibrations, a
// file-system wrapper that fails a chosen step, and re-sealing a payload with a valid checksum.
#pragma once

#include <openssl/evp.h>
#include <stdlib.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <system_error>

#include "calib/types.hpp"
#include "gateway/store/file_system.hpp"

#include "common/tests/temp_dir.hpp"

namespace agw::gateway::test {

using common::test::TempDir;

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

/// A calibration that uses every field (harmonics and a table), values with many digits so that
/// a lossy number format would show.
inline calib::Calibration sample_calibration(double salt = 0.0) {
  calib::Calibration c;
  c.calibrated = true;
  c.electrical = {0.0301234567891 + salt, -0.0201987654321, 1.9812345678, 1.9256789012,
                  0.02617993877991494};
  c.mechanical = calib::MechanicalCorrection::kHarmonic;
  c.harmonics.count = 3;
  c.harmonics.order = {1, 2, 4};
  c.harmonics.cos_coef = {0.3, -0.0123456789, 1e-9};
  c.harmonics.sin_coef = {-0.1, 0.05, 2.5e-7};
  c.table.count = 3;
  c.table.measured_deg = {0.0, 120.5, 359.99};
  c.table.error_deg = {0.1, -0.2, 0.05};
  c.zero_offset_deg = 12.345678901234 + salt;
  c.direction = -1;
  return c;
}

inline std::string sha256_hex(const std::string& bytes) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> d{};
  unsigned int n = 0;
  EVP_Digest(bytes.data(), bytes.size(), d.data(), &n, EVP_sha256(), nullptr);
  std::string hex;
  for (unsigned i = 0; i < n; ++i) {
    char b[3];
    std::snprintf(b, sizeof b, "%02x", d[i]);
    hex += b;
  }
  return hex;
}

/// Payload (everything before the trailer line) of a store file.
inline std::string payload_of(const std::string& file) {
  const auto end = file.rfind('\n', file.size() - 2);
  return file.substr(0, end + 1);
}

/// A payload with a correct trailer, as a deliberate (or buggy) writer would produce it.
inline std::string reseal(const std::string& payload) {
  return payload + "sha256 " + sha256_hex(payload) + "\n";
}

/// Steps a FaultInjectingFileSystem can fail.
enum class FaultStep {
  kNone,
  kCreate,
  kWrite,
  kShortWriteThenEnospc,
  kZeroWrite,
  kFsync,
  kClose,
  kRename,
  kFsyncDirectory
};

/// The real file system, except that one step fails with a chosen errno.
class FaultInjectingFileSystem final : public store::FileSystem {
 public:
  FaultStep fail_step = FaultStep::kNone;
  int fail_errno = EIO;
  int writes = 0;  ///< write() calls seen

  std::expected<int, std::error_code> create_truncate(const std::string& path,
                                                      unsigned mode) noexcept override {
    if (fail_step == FaultStep::kCreate) return std::unexpected(err());
    return real_.create_truncate(path, mode);
  }
  std::expected<std::size_t, std::error_code> write(int fd,
                                                    std::span<const char> bytes) noexcept override {
    ++writes;
    switch (fail_step) {
      case FaultStep::kWrite:
        return std::unexpected(err());
      case FaultStep::kShortWriteThenEnospc:
        // First call writes part of the data (a short write), the next fails like a full disk.
        if (writes == 1) return real_.write(fd, bytes.first(bytes.size() / 3));
        return std::unexpected(std::error_code(ENOSPC, std::system_category()));
      case FaultStep::kZeroWrite:
        return std::size_t{0};
      default:
        // Always short writes of at most 100 bytes: the store must loop.
        return real_.write(fd, bytes.first(std::min<std::size_t>(bytes.size(), 100)));
    }
  }
  std::error_code fsync(int fd) noexcept override {
    if (fail_step == FaultStep::kFsync) return err();
    return real_.fsync(fd);
  }
  std::error_code close(int fd) noexcept override {
    const std::error_code ec = real_.close(fd);
    if (fail_step == FaultStep::kClose) return err();
    return ec;
  }
  std::error_code rename(const std::string& from, const std::string& to) noexcept override {
    if (fail_step == FaultStep::kRename) return err();
    return real_.rename(from, to);
  }
  std::error_code fsync_directory(const std::string& directory) noexcept override {
    if (fail_step == FaultStep::kFsyncDirectory) return err();
    return real_.fsync_directory(directory);
  }
  std::error_code remove(const std::string& path) noexcept override { return real_.remove(path); }
  std::expected<std::string, std::error_code> read_file(const std::string& path,
                                                        std::size_t max_bytes) override {
    return real_.read_file(path, max_bytes);
  }

 private:
  [[nodiscard]] std::error_code err() const { return {fail_errno, std::system_category()}; }
  store::PosixFileSystem real_;
};

}  // namespace agw::gateway::test
