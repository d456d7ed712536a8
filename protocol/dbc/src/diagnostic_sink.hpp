// protocol/dbc/src/diagnostic_sink.hpp — internal: where every phase of the parser (input checks,
// lexer, statements, resolution, layout) reports its diagnostics.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "protocol/dbc/diagnostic.hpp"
#include "protocol/dbc/parser.hpp"

namespace agw::protocol::dbc::detail {

/// Collects diagnostics, caps their number (ParseLimits::max_diagnostics) and maps quirks to the
/// severity of the mode (strict: error, tolerant: warning).
class DiagnosticSink {
 public:
  explicit DiagnosticSink(const ParseOptions& options)
      : file_(options.file_name),
        mode_(options.mode),
        max_diagnostics_(options.limits.max_diagnostics) {}

  void emit(Severity severity, SourceLocation location, std::string message);
  void error(SourceLocation location, std::string message) {
    emit(Severity::kError, location, std::move(message));
  }
  void warning(SourceLocation location, std::string message) {
    emit(Severity::kWarning, location, std::move(message));
  }
  void note(SourceLocation location, std::string message) {
    emit(Severity::kNote, location, std::move(message));
  }
  /// Something the spec forbids but real files do: error in strict mode, warning in tolerant.
  void quirk(SourceLocation location, std::string message);

  [[nodiscard]] Mode mode() const noexcept { return mode_; }
  [[nodiscard]] bool stopped() const noexcept { return stopped_; }
  [[nodiscard]] std::size_t errors() const noexcept { return errors_; }
  /// The diagnostics in file order, plus a note counting the suppressed warnings.
  std::vector<Diagnostic> take();

 private:
  std::string file_;
  Mode mode_;
  std::size_t max_diagnostics_;
  std::vector<Diagnostic> diagnostics_;
  std::size_t errors_ = 0;
  std::size_t suppressed_ = 0;
  bool stopped_ = false;
};

}  // namespace agw::protocol::dbc::detail
