// The diagnostic sink of the parser phases: cap, severity of quirks, file order.
#include "protocol/dbc/src/diagnostic_sink.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <utility>

namespace agw::protocol::dbc::detail {

void DiagnosticSink::emit(Severity severity, SourceLocation location, std::string message) {
  if (stopped_) return;
  if (diagnostics_.size() >= max_diagnostics_) {
    if (severity == Severity::kError) {
      diagnostics_.push_back(
          {Severity::kError, file_, location,
           fmt::format("too many diagnostics ({}); parsing stopped here", diagnostics_.size())});
      ++errors_;
      stopped_ = true;
    } else {
      ++suppressed_;
    }
    return;
  }
  if (severity == Severity::kError) ++errors_;
  diagnostics_.push_back({severity, file_, location, std::move(message)});
}

void DiagnosticSink::quirk(SourceLocation location, std::string message) {
  if (mode_ == Mode::kStrict) {
    emit(Severity::kError, location, std::move(message));
  } else {
    emit(Severity::kWarning, location, std::move(message));
  }
}

std::vector<Diagnostic> DiagnosticSink::take() {
  // The phases report in their own order; users read them in file order.
  std::stable_sort(diagnostics_.begin(), diagnostics_.end(),
                   [](const Diagnostic& a, const Diagnostic& b) {
                     const auto key = [](const SourceLocation& l) {
                       return std::pair(l.line == 0 ? UINT32_MAX : l.line, l.column);
                     };
                     return key(a.location) < key(b.location);
                   });
  if (suppressed_ > 0) {
    diagnostics_.push_back(
        {Severity::kNote, file_, {}, fmt::format("{} more warnings not shown", suppressed_)});
    suppressed_ = 0;
  }
  return std::move(diagnostics_);
}

}  // namespace agw::protocol::dbc::detail
