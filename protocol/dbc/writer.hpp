// protocol/dbc/writer.hpp — Database → DBC text.
//
// Contract: for every Database produced by dbc::parse, parse(write(db)) succeeds in the same mode
// and gives a model equal to db (same_content(); locations differ) — in tolerant mode provided the
// file had no duplicate message ids or names (references then go to the first). The output is UTF-8
// with LF line breaks, in the section order CANdb++ uses, numbers in their shortest exact form; ids
// of extended frames carry bit 31. Names are written as they are: a model built by hand must hold
// valid DBC names for the output to parse.
#pragma once

#include <string>

#include "protocol/dbc/model.hpp"

namespace agw::protocol::dbc {

[[nodiscard]] std::string write(const Database& database);

}  // namespace agw::protocol::dbc
