#include "gateway/source/hw/scan_format.hpp"

#include <algorithm>
#include <array>
#include <charconv>

#include "gateway/source/hw/hw_status.hpp"

namespace agw::gateway::source::hw {
namespace {

// Reads an unsigned decimal at the front of `s`, advances `s`.
bool take_number(std::string_view& s, unsigned& out) noexcept {
  const auto* first = s.data();
  const auto* last = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(first, last, out);
  if (ec != std::errc{} || ptr == first) return false;
  s.remove_prefix(static_cast<std::size_t>(ptr - first));
  return true;
}

bool take_literal(std::string_view& s, std::string_view lit) noexcept {
  if (!s.starts_with(lit)) return false;
  s.remove_prefix(lit.size());
  return true;
}

// The kernel's ALIGN(x, a) = (x + a − 1) & ~(a − 1), exactly: a true round-up for powers of
// two, and for the odd sizes a repeat count can make (e.g. 3 × 2 bytes) the same bit-mask result
// the kernel computes — the record layout is whatever the kernel produces.
constexpr std::size_t kernel_align(std::size_t x, std::size_t a) noexcept {
  return (x + (a - 1)) & ~(a - 1);
}

}  // namespace

std::expected<ScanType, std::error_code> parse_scan_type(std::string_view text) noexcept {
  const auto bad = std::unexpected(make_error_code(HwErrc::kScanTypeInvalid));
  while (!text.empty() && (text.back() == '\n' || text.back() == ' '))
    text.remove_suffix(1);

  ScanType t;
  if (take_literal(text, "le:")) {
    t.big_endian = false;
  } else if (take_literal(text, "be:")) {
    t.big_endian = true;
  } else {
    return bad;
  }
  if (take_literal(text, "s")) {
    t.is_signed = true;
  } else if (take_literal(text, "u")) {
    t.is_signed = false;
  } else {
    return bad;
  }
  unsigned bits = 0, storage = 0, repeat = 1, shift = 0;
  if (!take_number(text, bits) || !take_literal(text, "/") || !take_number(text, storage)) {
    return bad;
  }
  if (take_literal(text, "X")) {
    if (!take_number(text, repeat)) return bad;
  }
  if (!take_literal(text, ">>") || !take_number(text, shift) || !text.empty()) return bad;

  if (storage != 8 && storage != 16 && storage != 32 && storage != 64) return bad;
  if (bits == 0 || bits + shift > storage) return bad;
  if (repeat == 0 || repeat > 255) return bad;
  t.bits = static_cast<std::uint8_t>(bits);
  t.storage_bits = static_cast<std::uint8_t>(storage);
  t.shift = static_cast<std::uint8_t>(shift);
  t.repeat = static_cast<std::uint8_t>(repeat);
  return t;
}

std::int64_t decode_scan_value(const ScanType& type, const std::byte* p,
                               unsigned element) noexcept {
  const std::size_t n = type.storage_bytes();
  p += n * element;
  std::uint64_t v = 0;
  if (type.big_endian) {
    for (std::size_t i = 0; i < n; ++i)
      v = (v << 8) | std::to_integer<std::uint64_t>(p[i]);
  } else {
    for (std::size_t i = n; i-- > 0;)
      v = (v << 8) | std::to_integer<std::uint64_t>(p[i]);
  }
  v >>= type.shift;
  if (type.bits < 64) {
    const std::uint64_t mask = (std::uint64_t{1} << type.bits) - 1;
    v &= mask;
    if (type.is_signed && (v >> (type.bits - 1)) != 0) v |= ~mask;  // sign-extend
  }
  return static_cast<std::int64_t>(v);
}

std::expected<std::size_t, std::error_code> compute_scan_layout(
    std::span<ScanSlot> slots) noexcept {
  // Visit in index order without reordering the caller's span (the caller keeps roles by
  // position). At most a handful of slots: a selection pass is plenty.
  constexpr std::size_t kMax = 64;
  if (slots.size() > kMax) return std::unexpected(make_error_code(HwErrc::kScanTypeInvalid));
  std::array<std::size_t, kMax> order{};
  for (std::size_t i = 0; i < slots.size(); ++i)
    order[i] = i;
  std::sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(slots.size()),
            [&](std::size_t a, std::size_t b) { return slots[a].index < slots[b].index; });

  std::size_t bytes = 0, largest = 1;
  for (std::size_t k = 0; k < slots.size(); ++k) {
    ScanSlot& s = slots[order[k]];
    if (k > 0 && slots[order[k - 1]].index == s.index) {
      return std::unexpected(make_error_code(HwErrc::kScanTypeInvalid));
    }
    const std::size_t len = s.type.element_bytes();
    if (len == 0) return std::unexpected(make_error_code(HwErrc::kScanTypeInvalid));
    bytes = kernel_align(bytes, len);
    s.offset = bytes;
    bytes += len;
    largest = std::max(largest, len);
  }
  bytes = kernel_align(bytes, largest);
  return bytes;
}

}  // namespace agw::gateway::source::hw
