// protocol/dbc/src/layout_check.hpp — internal: phase 3 of the parser, the checks that need the
// whole model: duplicates, ids, signal sizes and placement, multiplexing consistency, overlaps.
#pragma once

#include "protocol/dbc/model.hpp"
#include "protocol/dbc/src/diagnostic_sink.hpp"

namespace agw::protocol::dbc::detail {

/// Reports problems of `database` to `sink`. May repair the model in tolerant mode (a float
/// SIG_VALTYPE_ on a signal of the wrong length is dropped), as the warning says.
void check_layout(Database& database, DiagnosticSink& sink);

}  // namespace agw::protocol::dbc::detail
