// The statement loop of phase 1: dispatch on the keyword, recovery after a broken statement, and
// the field lists that several statements share (see statement_parser.hpp).
#include "protocol/dbc/src/statement_parser.hpp"

#include <fmt/format.h>

namespace agw::protocol::dbc::detail {

void StatementParser::parse_all() {
  while (!sink_.stopped()) {
    lex_.skip_space();
    if (lex_.eof()) return;
    const std::size_t start = lex_.position();
    const SourceLocation at = lex_.here();
    if (!is_word_char(lex_.peek())) {
      lex_.error_expected("a keyword (VERSION, BU_, BO_, SG_, CM_, BA_DEF_, BA_, VAL_, …)");
      lex_.skip_statement(start);
      continue;
    }
    const std::string_view word = lex_.read_word();
    const Keyword keyword = keyword_of(word);
    if (keyword != Keyword::kSg) {
      current_message_ = nullptr;
      skip_signals_ = false;
    }
    bool ok = true;
    switch (keyword) {
      case Keyword::kVersion:
        ok = parse_version();
        break;
      case Keyword::kNs:
        ok = parse_new_symbols();
        break;
      case Keyword::kBs:
        ok = parse_bit_timing();
        break;
      case Keyword::kBu:
        ok = parse_nodes();
        break;
      case Keyword::kBo:
        ok = parse_message(at);
        if (!ok) skip_signals_ = true;
        break;
      case Keyword::kSg:
        ok = parse_signal(at);
        break;
      case Keyword::kBoTxBu:
        ok = parse_transmitters(at);
        break;
      case Keyword::kValTable:
        ok = parse_value_table();
        break;
      case Keyword::kVal:
        ok = parse_choices(at);
        break;
      case Keyword::kCm:
        ok = parse_comment(at);
        break;
      case Keyword::kBaDef:
        ok = parse_attribute_definition(at, false);
        break;
      case Keyword::kBaDefRel:
        ok = parse_attribute_definition(at, true);
        break;
      case Keyword::kBaDefDef:
        ok = parse_attribute_default(at, false);
        break;
      case Keyword::kBaDefDefRel:
        ok = parse_attribute_default(at, true);
        break;
      case Keyword::kBa:
        ok = parse_attribute(at);
        break;
      case Keyword::kBaRel:
        ok = parse_relation_attribute(at);
        break;
      case Keyword::kSigValtype:
        ok = parse_value_type(at);
        break;
      case Keyword::kSigGroup:
        ok = parse_signal_group(at);
        break;
      case Keyword::kSgMulVal:
        ok = parse_extended_mux(at);
        break;
      case Keyword::kEv:
        ok = parse_environment_variable();
        break;
      case Keyword::kSkipped:
        sink_.warning(at, fmt::format("'{}' is not supported; statement skipped", word));
        lex_.skip_statement(start);
        continue;
      case Keyword::kNone:
        if (sink_.mode() == Mode::kStrict) {
          sink_.error(at, fmt::format("unknown keyword '{}' (expected VERSION, NS_, BS_, BU_, "
                                      "BO_, SG_, CM_, BA_DEF_, BA_, VAL_, …)",
                                      word));
        } else {
          sink_.warning(at, fmt::format("unknown keyword '{}'; statement skipped", word));
        }
        lex_.skip_statement(start);
        continue;
    }
    if (!ok) lex_.skip_statement(start);
  }
}

bool StatementParser::parse_name_list(std::vector<std::string>& names, std::string_view what) {
  while (true) {
    lex_.skip_space();
    if (lex_.eof() || lex_.peek() == ';') return true;
    if (lex_.peek() == ',') {
      lex_.advance();
      continue;
    }
    if (!is_word_char(lex_.peek()) || (lex_.first_on_line() && lex_.keyword_here())) return true;
    auto name = lex_.expect_name(what);
    if (!name) return false;
    names.push_back(std::move(*name));
  }
}

bool StatementParser::parse_value_descriptions(std::vector<ValueDescription>& entries) {
  while (true) {
    lex_.skip_space();
    if (lex_.eof() || lex_.peek() == ';' || (lex_.first_on_line() && lex_.keyword_here())) {
      return true;
    }
    const auto value = lex_.expect_int("a raw value or ';'");
    if (!value) return false;
    auto text = lex_.expect_string("the description of the value (a string)");
    if (!text) return false;
    entries.push_back(ValueDescription{*value, std::move(*text)});
  }
}

std::optional<StatementParser::RangeAndUnit> StatementParser::parse_range_and_unit() {
  RangeAndUnit r;
  if (!lex_.expect_char('[', "before the minimum")) return std::nullopt;
  const auto minimum = lex_.expect_double("the minimum");
  if (!minimum || !lex_.expect_char('|', "between minimum and maximum")) return std::nullopt;
  const auto maximum = lex_.expect_double("the maximum");
  if (!maximum || !lex_.expect_char(']', "after the maximum")) return std::nullopt;
  auto unit = lex_.expect_string("the unit string");
  if (!unit) return std::nullopt;
  r.minimum = *minimum;
  r.maximum = *maximum;
  r.unit = std::move(*unit);
  return r;
}

std::optional<std::uint32_t> StatementParser::expect_message_id(std::string_view what) {
  const auto raw = lex_.expect_uint(what, UINT32_MAX);
  if (!raw) return std::nullopt;
  return static_cast<std::uint32_t>(*raw);
}

}  // namespace agw::protocol::dbc::detail
