// calib/io/src/csv_lines.hpp — the small CSV tokenizer shared by the CSV readers: lines
// with their numbers, fields with their columns, numbers with std::from_chars. Numeric CSV
// only (no quoting). Internal to calib/io.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <system_error>
#include <vector>

namespace agw::calib::io::detail {

struct CsvField {
  std::string_view text;   ///< without surrounding blanks
  std::size_t column = 1;  ///< 1-based column of the field's first character
};

/// Iterates over the lines of a text (LF or CRLF), keeping the 1-based line number.
class CsvLines {
 public:
  explicit CsvLines(std::string_view text) noexcept : text_(text) {
    if (text_.starts_with("\xEF\xBB\xBF")) text_.remove_prefix(3);  // UTF-8 BOM
  }
  /// Next line (may be blank); false at the end of the text.
  bool next(std::string_view& line) noexcept {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = stop + 1;
    ++line_;
    return true;
  }
  [[nodiscard]] std::size_t line_number() const noexcept { return line_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

inline bool is_blank(char c) noexcept {
  return c == ' ' || c == '\t';
}

inline bool blank_line(std::string_view line) noexcept {
  for (char c : line)
    if (!is_blank(c)) return false;
  return true;
}

/// Splits on ','; `out` is reused (no allocation once it has grown).
inline void split_fields(std::string_view line, std::vector<CsvField>& out) {
  out.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::size_t stop = comma == std::string_view::npos ? line.size() : comma;
    std::size_t a = start, b = stop;
    while (a < b && is_blank(line[a]))
      ++a;
    while (b > a && is_blank(line[b - 1]))
      --b;
    out.push_back(CsvField{line.substr(a, b - a), (a < b ? a : start) + 1});
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
}

enum class NumberStatus { kOk, kEmpty, kNotANumber, kNotFinite };

/// One leading '+' is accepted (from_chars does not take it); a second sign is not ("+-1").
inline bool strip_plus(std::string_view& text) noexcept {
  if (text.front() != '+') return true;
  text.remove_prefix(1);
  return text.empty() || (text.front() != '+' && text.front() != '-');
}

/// The whole field must be one number (a leading '+' is accepted).
inline NumberStatus parse_double(std::string_view text, double& value) noexcept {
  if (text.empty()) return NumberStatus::kEmpty;
  if (!strip_plus(text)) return NumberStatus::kNotANumber;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec == std::errc::result_out_of_range) return NumberStatus::kNotFinite;
  if (ec != std::errc() || ptr != text.data() + text.size()) return NumberStatus::kNotANumber;
  return std::isfinite(value) ? NumberStatus::kOk : NumberStatus::kNotFinite;
}

/// The whole field must be one integer (a leading '+' is accepted).
inline NumberStatus parse_int(std::string_view text, std::int64_t& value) noexcept {
  if (text.empty()) return NumberStatus::kEmpty;
  if (!strip_plus(text)) return NumberStatus::kNotANumber;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || ptr != text.data() + text.size()) return NumberStatus::kNotANumber;
  return NumberStatus::kOk;
}

/// Appends the shortest text that reads back to exactly `value`.
inline void append_number(std::string& out, double value) {
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, r.ptr);
}
inline void append_number(std::string& out, std::int64_t value) {
  char buffer[24];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, r.ptr);
}

}  // namespace agw::calib::io::detail
