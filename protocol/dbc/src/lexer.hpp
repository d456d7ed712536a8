// protocol/dbc/src/lexer.hpp — internal: the scanner of the DBC parser (phase 1, syntax). It owns
// the position in the text (line and column of every diagnostic), reads tokens (names, numbers,
// strings, punctuation, the ';' that ends a statement), knows the keywords that start a statement
// and skips a broken statement. What it cannot read it reports to the DiagnosticSink as
// "expected …, found …"; which token comes next is decided by the statement parsers
// (statement_parser.hpp).
//
// The character-level functions are defined here, so that the statement parsers' loops inline
// them; the token readers are in lexer.cpp.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "protocol/dbc/model.hpp"
#include "protocol/dbc/src/diagnostic_sink.hpp"

namespace agw::protocol::dbc::detail {

enum class Keyword : std::uint8_t {
  kNone,
  kVersion,
  kNs,
  kBs,
  kBu,
  kBo,
  kSg,
  kBoTxBu,
  kValTable,
  kVal,
  kCm,
  kBaDef,
  kBaDefDef,
  kBa,
  kBaDefRel,
  kBaDefDefRel,
  kBaRel,
  kSigValtype,
  kSigGroup,
  kSgMulVal,
  kEv,
  kSkipped,  ///< known in the wild, not modelled: skipped with a warning
};

struct KeywordEntry {
  std::string_view text;
  Keyword keyword;
};

inline constexpr std::array kKeywords = {
    KeywordEntry{"VERSION", Keyword::kVersion},
    KeywordEntry{"NS_", Keyword::kNs},
    KeywordEntry{"BS_", Keyword::kBs},
    KeywordEntry{"BU_", Keyword::kBu},
    KeywordEntry{"BO_", Keyword::kBo},
    KeywordEntry{"SG_", Keyword::kSg},
    KeywordEntry{"BO_TX_BU_", Keyword::kBoTxBu},
    KeywordEntry{"VAL_TABLE_", Keyword::kValTable},
    KeywordEntry{"VAL_", Keyword::kVal},
    KeywordEntry{"CM_", Keyword::kCm},
    KeywordEntry{"BA_DEF_", Keyword::kBaDef},
    KeywordEntry{"BA_DEF_DEF_", Keyword::kBaDefDef},
    KeywordEntry{"BA_", Keyword::kBa},
    KeywordEntry{"BA_DEF_REL_", Keyword::kBaDefRel},
    KeywordEntry{"BA_DEF_DEF_REL_", Keyword::kBaDefDefRel},
    KeywordEntry{"BA_REL_", Keyword::kBaRel},
    KeywordEntry{"SIG_VALTYPE_", Keyword::kSigValtype},
    KeywordEntry{"SIG_GROUP_", Keyword::kSigGroup},
    KeywordEntry{"SG_MUL_VAL_", Keyword::kSgMulVal},
    KeywordEntry{"EV_", Keyword::kEv},
    // Known statements that the model does not hold.
    KeywordEntry{"CAT_DEF_", Keyword::kSkipped},
    KeywordEntry{"CAT_", Keyword::kSkipped},
    KeywordEntry{"FILTER", Keyword::kSkipped},
    KeywordEntry{"SGTYPE_", Keyword::kSkipped},
    KeywordEntry{"SGTYPE_VAL_", Keyword::kSkipped},
    KeywordEntry{"BA_DEF_SGTYPE_", Keyword::kSkipped},
    KeywordEntry{"BA_SGTYPE_", Keyword::kSkipped},
    KeywordEntry{"SIG_TYPE_REF_", Keyword::kSkipped},
    KeywordEntry{"SIGTYPE_VALTYPE_", Keyword::kSkipped},
    KeywordEntry{"EV_DATA_", Keyword::kSkipped},
    KeywordEntry{"ENVVAR_DATA_", Keyword::kSkipped},
    KeywordEntry{"NS_DESC_", Keyword::kSkipped},
    KeywordEntry{"BU_SG_REL_", Keyword::kSkipped},
    KeywordEntry{"BU_EV_REL_", Keyword::kSkipped},
    KeywordEntry{"BU_BO_REL_", Keyword::kSkipped},
};

inline Keyword keyword_of(std::string_view word) noexcept {
  // Every keyword but two ends with '_': most names are rejected without a comparison.
  if (word.empty() || (word.back() != '_' && word != "VERSION" && word != "FILTER")) {
    return Keyword::kNone;
  }
  for (const KeywordEntry& entry : kKeywords) {
    if (entry.text == word) return entry.keyword;
  }
  return Keyword::kNone;
}

constexpr bool is_digit(char c) noexcept {
  return c >= '0' && c <= '9';
}
constexpr bool is_word_char(char c) noexcept {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || is_digit(c) || c == '_';
}
constexpr bool is_blank(char c) noexcept {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/// How a number was written (decides int vs float attribute values and the `.25` quirk).
struct NumberToken {
  std::string_view text;  ///< without a leading '+'
  bool integer = true;    ///< no '.', no exponent
  bool leading_dot = false;
  SourceLocation location;
};

class Lexer {
 public:
  /// `cp1252`: strings are Windows-1252 and are converted to UTF-8 (the encoding is decided once
  /// per file, before parsing).
  Lexer(std::string_view text, bool cp1252, DiagnosticSink& sink) noexcept
      : text_(text), cp1252_(cp1252), sink_(sink) {}

  /// A position to come back to (look-ahead over more than one character).
  struct Mark {
    std::size_t pos;
    std::uint32_t line;
    std::size_t line_start;
  };

  // ---- characters and positions -----------------------------------------------------------

  [[nodiscard]] bool eof() const noexcept { return pos_ >= text_.size(); }
  [[nodiscard]] char peek(std::size_t ahead = 0) const noexcept {
    return pos_ + ahead < text_.size() ? text_[pos_ + ahead] : '\0';
  }
  /// Offset in the text (to tell whether a statement has moved at all).
  [[nodiscard]] std::size_t position() const noexcept { return pos_; }
  [[nodiscard]] SourceLocation here() const noexcept {
    return {line_, static_cast<std::uint32_t>(pos_ - line_start_ + 1)};
  }
  [[nodiscard]] bool at_line_start() const noexcept { return pos_ == line_start_; }
  [[nodiscard]] Mark mark() const noexcept { return {pos_, line_, line_start_}; }
  void restore(const Mark& m) noexcept {
    pos_ = m.pos;
    line_ = m.line;
    line_start_ = m.line_start;
  }
  void advance() noexcept {
    if (text_[pos_] == '\n') {
      ++line_;
      line_start_ = pos_ + 1;
    }
    ++pos_;
  }
  /// Moves back over a word just read, so that "found …" names it.
  void unread(std::size_t length) noexcept { pos_ -= length; }
  /// Spaces, tabs, CR and `//` comments; stops at LF.
  void skip_blanks() noexcept {
    while (!eof()) {
      const char c = peek();
      if (is_blank(c)) {
        ++pos_;
      } else if (c == '/' && peek(1) == '/') {
        skip_line_comment();
      } else {
        return;
      }
    }
  }
  /// All white space including line breaks, and `//` comments.
  void skip_space() noexcept {
    while (true) {
      skip_blanks();
      if (eof() || peek() != '\n') return;
      advance();
    }
  }
  [[nodiscard]] bool at_line_end() const noexcept { return eof() || peek() == '\n'; }
  /// True when only blanks precede the current position on its line.
  [[nodiscard]] bool first_on_line() const noexcept {
    // Backwards: stops at the previous token, so repeated calls along a line stay linear.
    for (std::size_t i = pos_; i > line_start_; --i) {
      if (!is_blank(text_[i - 1])) return false;
    }
    return true;
  }
  [[nodiscard]] std::string_view word_here() const noexcept {
    std::size_t end = pos_;
    while (end < text_.size() && is_word_char(text_[end]))
      ++end;
    return text_.substr(pos_, end - pos_);
  }
  std::string_view read_word() noexcept {
    const std::string_view word = word_here();
    pos_ += word.size();
    return word;
  }
  /// A statement keyword stands at the current position.
  [[nodiscard]] bool keyword_here() const noexcept {
    return keyword_of(word_here()) != Keyword::kNone;
  }

  // ---- diagnostics about the current position ---------------------------------------------

  /// What stands at the current position, for "expected …, found …" messages.
  [[nodiscard]] std::string found() const;
  /// "expected <what>, found <found()>" at the current position.
  void error_expected(std::string_view what);

  // ---- tokens -----------------------------------------------------------------------------

  bool accept_char(char c) noexcept {
    skip_space();
    if (peek() != c || eof()) return false;
    advance();
    return true;
  }
  bool expect_char(char c, std::string_view what) {
    if (accept_char(c)) return true;
    error_expected_char(c, what);
    return false;
  }
  /// A name ([A-Za-z_][A-Za-z0-9_]*); one starting with a digit is a quirk.
  std::optional<std::string> expect_name(std::string_view what);
  /// Digits only, followed by something that is not part of a word or a decimal number.
  std::optional<std::uint64_t> expect_uint(std::string_view what, std::uint64_t max = UINT64_MAX);
  /// Scans a number: [+-] digits [. digits] [e [+-] digits]; `.5` is a quirk.
  std::optional<NumberToken> scan_number(std::string_view what);
  std::optional<double> to_double(const NumberToken& token, std::string_view what);
  std::optional<double> expect_double(std::string_view what);
  std::optional<std::int64_t> expect_int(std::string_view what);
  /// A quoted string with `\"` and `\\`; CRLF and lone CR become LF, Windows-1252 becomes UTF-8.
  std::optional<std::string> expect_string(std::string_view what);
  /// A string, an integer (int64) or a double (any other number).
  std::optional<AttributeValue> expect_attribute_value(std::string_view what);
  /// The ';' that ends a statement. A missing one before a new line with a keyword (or the end
  /// of the file) is a quirk; `statement` names the keyword in the message.
  bool expect_semicolon(std::string_view statement);

  // ---- recovery ---------------------------------------------------------------------------

  /// Skips to the end of a statement: after its ';' or before the next line that starts with a
  /// keyword. Quoted strings are skipped whole. Always moves past `statement_start`.
  void skip_statement(std::size_t statement_start);

 private:
  void skip_line_comment() noexcept {
    while (!eof() && peek() != '\n')
      ++pos_;
  }
  void error_expected_char(char c, std::string_view what);

  std::string_view text_;
  std::size_t pos_ = 0;
  std::uint32_t line_ = 1;
  std::size_t line_start_ = 0;
  bool cp1252_;
  DiagnosticSink& sink_;
};

}  // namespace agw::protocol::dbc::detail
