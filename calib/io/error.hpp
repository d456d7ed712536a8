// calib/io/error.hpp — the errors of every file format in calib/io, named once. An IoError
// carries a std::error_code (category "agw.calib.io", or the system category for open/read/
// write failures) and the place: file, line and column (1-based; 0 = unknown).
#pragma once

#include <cstddef>
#include <string>
#include <system_error>
#include <type_traits>

#include "common/text_file.hpp"

namespace agw::calib::io {

enum class IoErrc {
  kOk = 0,
  kEmptyFile,          ///< no header, or no data rows
  kMissingColumn,      ///< a required column is not in the header
  kDuplicateColumn,    ///< two columns of the same name
  kFieldCount,         ///< a row has more or fewer fields than the header
  kNotANumber,         ///< a field that must be a number is not one
  kNotFinite,          ///< NaN or infinity
  kTimeNotIncreasing,  ///< t_s not strictly increasing
  kNotABit,            ///< q0/q1 not 0 or 1
  kBadQuadrantCount,   ///< quadrant_count not an integer in [−1024, 1023]
  kSyntax,             ///< TOML / JSON syntax error
  kUnknownKey,         ///< a key the format does not define
  kMissingKey,         ///< a required key is absent
  kWrongType,          ///< a value of the wrong type
  kOutOfRange,         ///< a value outside its allowed range
  kInvalidValue,       ///< a value not allowed for other reasons (enum name, order…)
  kUnknownScenario,    ///< `base` / `--scenario` names no built-in scenario and no file
  kUnsupportedFormat,  ///< wrong "format" or "version"
};

[[nodiscard]] const std::error_category& io_category() noexcept;

[[nodiscard]] inline std::error_code make_error_code(IoErrc e) noexcept {
  return {static_cast<int>(e), io_category()};
}

struct IoError {
  std::error_code code;
  std::string file;
  std::size_t line = 0;    ///< 1-based, 0 when the error is about the whole file
  std::size_t column = 0;  ///< 1-based, 0 when unknown
  std::string message;

  /// "file:line:col: message" (line/col left out when unknown).
  [[nodiscard]] std::string to_string() const;
};

/// A file-system failure of common/text_file.hpp (open, read, write, rename; system category)
/// as an IoError without a position.
[[nodiscard]] inline IoError to_io_error(common::FileError e) {
  return IoError{e.code, std::move(e.file), 0, 0, std::move(e.message)};
}

}  // namespace agw::calib::io

template <>
struct std::is_error_code_enum<agw::calib::io::IoErrc> : std::true_type {};
