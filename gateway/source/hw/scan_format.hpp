// gateway/source/hw/scan_format.hpp — the IIO buffer record format (kernel ABI,
// Documentation/ABI/testing/sysfs-bus-iio, "scan_elements/<chan>_type"):
//
//   [be|le]:[s|u]bits/storagebits[Xrepeat]>>shift        e.g. "le:s12/16>>4", "be:u16/16>>0",
//                                                        "le:s16/16X3>>0", "le:s64/64>>0"
//
// A record holds the enabled elements in scan_index order; each element (storagebits/8·repeat
// bytes) starts at an offset aligned to its own size, and the record is padded to a multiple of
// the largest element (iio_compute_scan_bytes() in drivers/iio/industrialio-buffer.c, whose
// ALIGN() bit-mask arithmetic is reproduced as is for non-power-of-two sizes). The
// soft timestamp (in_timestamp, "le:s64/64>>0") is the element with the highest index, so it
// lands in the last 8 bytes. Decoding: load storagebits in the given byte order, shift right,
// keep `bits` bits, sign-extend when signed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <expected>
#include <span>
#include <string_view>
#include <system_error>

namespace agw::gateway::source::hw {

struct ScanType {
  bool big_endian = false;
  bool is_signed = false;
  std::uint8_t bits = 0;          ///< valid bits (realbits)
  std::uint8_t storage_bits = 0;  ///< 8, 16, 32 or 64
  std::uint8_t shift = 0;
  std::uint8_t repeat = 1;  ///< elements per scan (the "Xn" suffix), ≥ 1

  [[nodiscard]] constexpr std::size_t storage_bytes() const noexcept { return storage_bits / 8u; }
  [[nodiscard]] constexpr std::size_t element_bytes() const noexcept {
    return storage_bytes() * repeat;
  }
  friend constexpr bool operator==(const ScanType&, const ScanType&) = default;
};

/// Parses a *_type attribute (a trailing newline is accepted). Errors: HwErrc::kScanTypeInvalid
/// for anything else, including bits + shift > storage_bits and storage sizes other than
/// 8/16/32/64 (no kernel driver uses others; floats are not part of this ABI).
[[nodiscard]] std::expected<ScanType, std::error_code> parse_scan_type(
    std::string_view text) noexcept;

/// Decodes repetition `element` (0-based, < repeat) of a value that starts at `p`.
/// `p` must point at element_bytes() readable bytes. No alignment requirement on `p`.
[[nodiscard]] std::int64_t decode_scan_value(const ScanType& type, const std::byte* p,
                                             unsigned element = 0) noexcept;

/// One enabled element of a record, in and out of compute_scan_layout().
struct ScanSlot {
  std::uint32_t index = 0;  ///< scan_elements/<chan>_index (in)
  ScanType type{};          ///< in
  std::size_t offset = 0;   ///< byte offset inside the record (out)
};

/// Assigns offsets to `slots` (any order; offsets follow ascending index) and returns the record
/// size in bytes, per the kernel rule above. Duplicate indices → HwErrc::kScanTypeInvalid.
[[nodiscard]] std::expected<std::size_t, std::error_code> compute_scan_layout(
    std::span<ScanSlot> slots) noexcept;

}  // namespace agw::gateway::source::hw
