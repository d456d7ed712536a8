// The token readers of the DBC lexer (see lexer.hpp).
#include "protocol/dbc/src/lexer.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <system_error>
#include <utility>
#include <variant>

#include "protocol/dbc/src/text_encoding.hpp"

namespace agw::protocol::dbc::detail {

std::string Lexer::found() const {
  if (eof()) return "end of file";
  const char c = peek();
  if (c == '\n' || c == '\r') return "end of line";
  if (is_word_char(c)) {
    const std::string_view w = word_here();
    return w.size() > 40 ? fmt::format("'{}…'", w.substr(0, 40)) : fmt::format("'{}'", w);
  }
  if (c == '"') return "a string";
  const auto u = static_cast<unsigned char>(c);
  if (u >= 0x20 && u < 0x7F) return fmt::format("'{}'", c);
  return fmt::format("byte 0x{:02X}", u);
}

void Lexer::error_expected(std::string_view what) {
  sink_.error(here(), fmt::format("expected {}, found {}", what, found()));
}

void Lexer::error_expected_char(char c, std::string_view what) {
  error_expected(fmt::format("'{}' {}", c, what));
}

std::optional<std::string> Lexer::expect_name(std::string_view what) {
  skip_space();
  if (eof() || !is_word_char(peek())) {
    error_expected(what);
    return std::nullopt;
  }
  const SourceLocation at = here();
  const std::string_view word = read_word();
  if (is_digit(word.front())) {
    sink_.quirk(at, fmt::format("{} '{}' starts with a digit (DBC names start with a letter or "
                                "'_')",
                                what, word));
  }
  return std::string(word);
}

std::optional<std::uint64_t> Lexer::expect_uint(std::string_view what, std::uint64_t max) {
  skip_space();
  const SourceLocation at = here();
  std::size_t end = pos_;
  while (end < text_.size() && is_digit(text_[end]))
    ++end;
  if (end == pos_ || (end < text_.size() && (is_word_char(text_[end]) || text_[end] == '.'))) {
    error_expected(what);
    return std::nullopt;
  }
  const std::string_view digits = text_.substr(pos_, end - pos_);
  std::uint64_t value = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  (void)ptr;
  pos_ = end;
  if (ec != std::errc{} || value > max) {
    sink_.error(at, fmt::format("{} {} is out of range (at most {})", what, digits, max));
    return std::nullopt;
  }
  return value;
}

std::optional<NumberToken> Lexer::scan_number(std::string_view what) {
  skip_space();
  NumberToken token;
  token.location = here();
  std::size_t i = pos_;
  const std::size_t n = text_.size();
  const bool plus = i < n && text_[i] == '+';
  if (i < n && (text_[i] == '+' || text_[i] == '-')) ++i;
  std::size_t digits = 0;
  while (i < n && is_digit(text_[i]))
    ++i, ++digits;
  if (i < n && text_[i] == '.') {
    token.integer = false;
    token.leading_dot = digits == 0;
    ++i;
    while (i < n && is_digit(text_[i]))
      ++i, ++digits;
  }
  if (digits == 0) {
    error_expected(what);
    return std::nullopt;
  }
  if (i < n && (text_[i] == 'e' || text_[i] == 'E')) {
    std::size_t j = i + 1;
    if (j < n && (text_[j] == '+' || text_[j] == '-')) ++j;
    if (j < n && is_digit(text_[j])) {
      while (j < n && is_digit(text_[j]))
        ++j;
      token.integer = false;
      i = j;
    }
  }
  if (i < n && (is_word_char(text_[i]) || text_[i] == '.')) {
    error_expected(what);
    return std::nullopt;
  }
  token.text = text_.substr(plus ? pos_ + 1 : pos_, i - (plus ? pos_ + 1 : pos_));
  pos_ = i;
  if (token.leading_dot) {
    sink_.quirk(token.location,
                fmt::format("number '{}' has no digit before the decimal point", token.text));
  }
  return token;
}

std::optional<double> Lexer::to_double(const NumberToken& token, std::string_view what) {
  // from_chars does not take "-.5": split the sign off.
  std::string_view t = token.text;
  const bool negative = !t.empty() && t.front() == '-';
  if (negative) t.remove_prefix(1);
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  if (ec != std::errc{} || ptr != t.data() + t.size() || !std::isfinite(value)) {
    sink_.error(token.location, fmt::format("{} '{}' is out of range", what, token.text));
    return std::nullopt;
  }
  return negative ? -value : value;
}

std::optional<double> Lexer::expect_double(std::string_view what) {
  const auto token = scan_number(what);
  if (!token) return std::nullopt;
  return to_double(*token, what);
}

std::optional<std::int64_t> Lexer::expect_int(std::string_view what) {
  const auto token = scan_number(what);
  if (!token) return std::nullopt;
  if (!token->integer) {
    sink_.error(token->location,
                fmt::format("expected {} (an integer), found '{}'", what, token->text));
    return std::nullopt;
  }
  std::int64_t value = 0;
  const auto [ptr, ec] =
      std::from_chars(token->text.data(), token->text.data() + token->text.size(), value);
  (void)ptr;
  if (ec != std::errc{}) {
    sink_.error(token->location,
                fmt::format("{} '{}' is out of range (64-bit signed)", what, token->text));
    return std::nullopt;
  }
  return value;
}

std::optional<std::string> Lexer::expect_string(std::string_view what) {
  skip_space();
  if (eof() || peek() != '"') {
    error_expected(what);
    return std::nullopt;
  }
  const SourceLocation start = here();
  advance();
  std::string raw;
  while (true) {
    // The characters up to the next quote, backslash or CR are taken at once (most strings are a
    // single such run), converted from Windows-1252 when the file is; line breaks inside the run
    // are counted on the way. What the escapes and CRs add is ASCII, the same in both encodings.
    std::size_t end = pos_;
    while (end < text_.size()) {
      const char c = text_[end];
      if (c == '"' || c == '\\' || c == '\r') break;
      if (c == '\n') {
        ++line_;
        line_start_ = end + 1;
      }
      ++end;
    }
    const std::string_view run = text_.substr(pos_, end - pos_);
    if (cp1252_)
      append_cp1252_as_utf8(raw, run);
    else
      raw.append(run);
    pos_ = end;
    if (eof()) {
      sink_.error(start, fmt::format("unterminated string ({}): expected '\"' before the end "
                                     "of the file",
                                     what));
      return std::nullopt;
    }
    const char c = peek();
    if (c == '\\' && (peek(1) == '"' || peek(1) == '\\')) {
      raw.push_back(peek(1));
      pos_ += 2;
      continue;
    }
    if (c == '"') {
      advance();
      break;
    }
    if (c == '\r') {  // CRLF or a lone CR inside a string → LF: the model holds LF only
      ++pos_;
      if (peek() != '\n' || eof()) raw.push_back('\n');
      continue;
    }
    raw.push_back(c);
    advance();
  }
  return raw;
}

std::optional<AttributeValue> Lexer::expect_attribute_value(std::string_view what) {
  // The value is built in place, in its alternative, inside the optional: returning a variant
  // temporary instead moves it, and g++ 12 with -fsanitize=address then reports the string
  // alternative of that move as maybe uninitialized (-Wmaybe-uninitialized, a false positive).
  using Result = std::optional<AttributeValue>;
  skip_space();
  if (peek() == '"' && !eof()) {
    auto s = expect_string(what);
    if (!s) return std::nullopt;
    return Result(std::in_place, std::in_place_type<std::string>, std::move(*s));
  }
  const auto token = scan_number(what);
  if (!token) return std::nullopt;
  if (token->integer) {
    std::int64_t value = 0;
    const auto [ptr, ec] =
        std::from_chars(token->text.data(), token->text.data() + token->text.size(), value);
    (void)ptr;
    if (ec == std::errc{}) return Result(std::in_place, std::in_place_type<std::int64_t>, value);
    // Too large for int64: kept as a double (e.g. 18446744073709551615).
  }
  const auto d = to_double(*token, what);
  if (!d) return std::nullopt;
  return Result(std::in_place, std::in_place_type<double>, *d);
}

bool Lexer::expect_semicolon(std::string_view statement) {
  skip_space();
  if (!eof() && peek() == ';') {
    advance();
    return true;
  }
  // A keyword first on its line is on a later line than the statement's own tokens.
  if (eof() || (first_on_line() && keyword_here())) {
    sink_.quirk(here(), fmt::format("expected ';' at the end of {}, found {}", statement, found()));
    return sink_.mode() == Mode::kTolerant;
  }
  error_expected(fmt::format("';' at the end of {}", statement));
  return false;
}

void Lexer::skip_statement(std::size_t statement_start) {
  if (pos_ > statement_start && first_on_line() && keyword_here()) return;
  bool in_string = false;
  while (!eof()) {
    const char c = peek();
    if (in_string) {
      if (c == '\\' && peek(1) == '"') {
        pos_ += 2;
        continue;
      }
      if (c == '"') in_string = false;
      advance();
      continue;
    }
    if (c == '"') {
      in_string = true;
      ++pos_;
      continue;
    }
    if (c == ';') {
      ++pos_;
      return;
    }
    if (c == '/' && peek(1) == '/') {
      skip_line_comment();
      continue;
    }
    advance();
    if (c == '\n') {
      skip_blanks();
      if (keyword_here()) return;
    }
  }
}

}  // namespace agw::protocol::dbc::detail
