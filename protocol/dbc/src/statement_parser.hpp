// protocol/dbc/src/statement_parser.hpp — internal: the statement parsers of phase 1 (syntax).
// One function per statement, reading its tokens through the Lexer: the object statements
// (object_statements.cpp) build the objects of the Database directly, the reference statements
// (reference_statements.cpp) are kept as records (statements.hpp) for phase 2, resolution
// (resolve.cpp). The dispatch on the keyword and the field lists that several statements share
// are in statement_parser.cpp.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_set>
#include <utility>
#include <vector>

#include "protocol/dbc/model.hpp"
#include "protocol/dbc/src/diagnostic_sink.hpp"
#include "protocol/dbc/src/lexer.hpp"
#include "protocol/dbc/src/statements.hpp"

namespace agw::protocol::dbc::detail {

class StatementParser {
 public:
  StatementParser(std::string_view text, bool cp1252, DiagnosticSink& sink, Database& database,
                  Statements& statements) noexcept
      : lex_(text, cp1252, sink), sink_(sink), database_(database), statements_(statements) {}

  /// Reads every statement of the text (until the sink stops). A broken statement is reported
  /// and skipped (Lexer::skip_statement), so one run reports many errors.
  void parse_all();

 private:
  /// The shape of every statement that ends with ';': `fields(record)` reads what stands between
  /// the keyword and the ';' into a new `Record`; when it and the ';' (Lexer::expect_semicolon)
  /// are read, the record is appended to `into`. Returns false when the statement is broken
  /// (already reported): nothing is kept and parse_all skips the rest of the statement.
  template <typename Record, typename Fields>
  bool terminated(std::string_view keyword, std::vector<Record>& into, Fields&& fields) {
    Record record;
    if (!fields(record) || !lex_.expect_semicolon(keyword)) return false;
    into.push_back(std::move(record));
    return true;
  }

  // ---- field lists shared by several statements (statement_parser.cpp) ---------------------

  /// Node names separated by ',' or white space, up to (not including) the ';'.
  bool parse_name_list(std::vector<std::string>& names, std::string_view what);
  /// `value "text"` pairs up to (not including) the ';'.
  bool parse_value_descriptions(std::vector<ValueDescription>& entries);
  std::optional<std::uint32_t> expect_message_id(std::string_view what);
  struct RangeAndUnit {
    double minimum = 0.0;
    double maximum = 0.0;
    std::string unit;
  };
  /// `[minimum|maximum] "unit"` of SG_ and EV_.
  std::optional<RangeAndUnit> parse_range_and_unit();

  // ---- object statements (object_statements.cpp) ------------------------------------------

  bool parse_version();
  bool parse_new_symbols();
  bool parse_bit_timing();
  bool parse_nodes();
  bool parse_message(SourceLocation at);
  bool message_id_from_raw(std::uint32_t raw, SourceLocation at, Message& message);
  bool parse_signal(SourceLocation at);
  static bool parse_mux_indicator(std::string_view mux, Signal& signal);
  /// The name of a `keyword` object that should be unique (`what`: what expect_name() reports
  /// missing); a second one of the name is a quirk ("second <kind> named '…'"), read all the same.
  std::optional<std::string> expect_unique_name(std::string_view keyword, std::string_view what,
                                                std::string_view kind);
  bool parse_value_table();
  bool parse_environment_variable();

  // ---- reference statements (reference_statements.cpp) ------------------------------------

  bool parse_transmitters(SourceLocation at);
  bool parse_choices(SourceLocation at);
  bool parse_comment(SourceLocation at);
  bool parse_attribute_definition(SourceLocation at, bool relation);
  bool parse_attribute_default(SourceLocation at, bool relation);
  bool parse_attribute(SourceLocation at);
  bool parse_relation_attribute(SourceLocation at);
  bool parse_value_type(SourceLocation at);
  bool parse_signal_group(SourceLocation at);
  bool parse_extended_mux(SourceLocation at);

  Lexer lex_;
  DiagnosticSink& sink_;
  Database& database_;
  Statements& statements_;
  Message* current_message_ = nullptr;  ///< the BO_ that SG_ lines belong to
  bool skip_signals_ = false;           ///< the last BO_ failed: its SG_ lines are skipped
  std::unordered_set<std::string> defined_names_;  ///< "BU_ name", "EV_ name", … for duplicates
};

}  // namespace agw::protocol::dbc::detail
