// protocol/dbc/src/text_encoding.hpp — internal: UTF-8 validation and Windows-1252 → UTF-8.
// DBC files written by CANdb++ are Windows-1252; newer tools write UTF-8. The parser decides once
// per file (valid UTF-8 or not) and converts strings of a non-UTF-8 file with these helpers.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace agw::protocol::dbc::detail {

/// Offset of the first byte that is not part of a well-formed UTF-8 sequence (RFC 3629: no
/// overlong forms, no surrogates, nothing above U+10FFFF), or `text.size()` when all is valid.
[[nodiscard]] std::size_t find_invalid_utf8(std::string_view text) noexcept;

/// Appends `text`, read as Windows-1252, to `out` as UTF-8. The five bytes Windows-1252 leaves
/// undefined (0x81, 0x8D, 0x8F, 0x90, 0x9D) map to the C1 controls of the same value, as
/// Windows' MultiByteToWideChar does, so that no byte is lost.
void append_cp1252_as_utf8(std::string& out, std::string_view text);

}  // namespace agw::protocol::dbc::detail
